"""Stale streams, stuck channels and stale commands against idle channels (dataengine/episode/stale.py), each on a
small canonical episode with a known pattern: what real recordings look like when a part holds still by
design (an unused arm, a finger, a wrist), and what a stale driver or a stuck encoder looks like."""

import numpy as np

from dataengine.contract.model import Contract
from dataengine.core.layout import canonical_layout
from dataengine.episode.canonicalize import CanonicalEpisode
from dataengine.episode.stale import frozen_actions, frozen_findings, resolution

LAY = canonical_layout()
HZ = 50.0
T = 500
R, L = LAY.slice("right.joints"), LAY.slice("left.joints")
COUNT = 2 * np.pi / 4096  # a 12-bit encoder's step


def _contract(streams=("/right", "/left"), action_source="stream", velocity=False) -> Contract:
    fields = []
    for stream, target in zip(streams, ("right.joints", "left.joints"), strict=False):
        side = target.split(".")[0]
        names = [f"{side}_j{i}" for i in range(3)]
        f = {
            "name": f"{side}_q",
            "kind": "joints",
            "role": "state",
            "stream": stream,
            "select": {"names": names},
            "unit": "rad",
            "target": target,
        }
        if velocity:
            f["velocity"] = {"unit": "rad/s"}
        fields.append(f)
        if action_source == "stream":
            fields.append(
                {
                    "name": f"{side}_q_cmd",
                    "kind": "joints",
                    "role": "action",
                    "stream": stream + "_cmd",
                    "select": {"names": names},
                    "unit": "rad",
                    "target": target,
                    "action": {"type": "joint_target"},
                }
            )
    return Contract.model_validate(
        {
            "name": "pattern",
            "source": {
                "format": "hdf5",
                "files": ["x.hdf5"],
                "revision": "synthetic",
                "control_hz": HZ,
                "robot": {"name": "r", "embodiment": "r", "arms": 2},
            },
            "language": {"source": "constant", "value": "x"},
            "control": {"supervision": "joint", "action_source": action_source},
            "fields": fields,
        }
    )


def _episode(state: np.ndarray, action: np.ndarray | None = None, velocity=None) -> CanonicalEpisode:
    """state/action: (T, 6) for right joints 0..2 and left joints 0..2."""
    st, ac = np.zeros((T, 80)), np.zeros((T, 80))
    cols = [*range(R.start, R.start + 3), *range(L.start, L.start + 3)]
    st[:, cols] = state
    mask = np.zeros(80, dtype=bool)
    mask[cols] = True
    amask = np.zeros(80, dtype=bool)
    if action is not None:
        ac[:, cols] = action
        amask[cols] = True
    ce = CanonicalEpisode("e", np.arange(T) * int(1e9 / HZ), st, ac, mask, amask, np.zeros(T, dtype=bool))
    if velocity is not None:
        ce.joint_velocity = velocity
    return ce


def _moving(t=np.arange(T) / HZ):
    return np.c_[0.8 * np.sin(t), 0.5 * np.cos(0.7 * t), 0.3 * np.sin(1.3 * t)]


def test_the_resolution_of_counts_and_of_continuous_values():
    rng = np.random.default_rng(0)
    counts = np.round(rng.normal(0, 20, 400)) * COUNT
    assert abs(resolution(counts) - COUNT) < 1e-9
    assert resolution(rng.normal(0, 1, 400)) == 0.0
    assert resolution(np.zeros(10)) == 0.0


def test_an_idle_arm_and_a_still_wrist_beside_a_moving_arm_are_not_frozen():
    """The dual-arm case (left arm unused, its commands constant) and the WidowX wrist (holds for 16 s)."""
    right = _moving()
    right[100:450, 2] = right[100, 2]  # a joint that holds by design, no command says otherwise
    left = (
        np.full((T, 3), [0.1, -0.4, 0.2]) + np.round(np.random.default_rng(1).normal(0, 0.3, (T, 3))) * COUNT
    )
    cmd = np.c_[_moving(), np.full((T, 3), [0.1, -0.4, 0.2])]
    cmd[:, 2] = right[:, 2]
    ce = _episode(np.c_[right, left], cmd)
    c = _contract()
    assert frozen_findings(c, ce, c.tiers, LAY) == []
    assert frozen_actions(c, ce, c.tiers, LAY) == []  # constant commands over joints that do not move


def test_a_continuous_joint_held_while_its_command_moves_is_a_stuck_encoder():
    state = np.c_[_moving(), _moving()]
    cmd = state.copy()
    state[200:320, 1] = state[200, 1]  # the synthetic source's frozen_joint: the reading holds
    c = _contract()
    (f,) = frozen_findings(c, _episode(state, cmd), c.tiers, LAY)
    assert f.code == "t1_frozen" and "right_q[right_j1]" in f.message and "stuck encoder" in f.message
    assert f.frames[200:320].all() and not f.frames[:199].any() and not f.frames[321:].any()
    assert "tiers.disable: [t1_frozen]" in f.message and "tiers.frozen_max_s" in f.message


def test_an_encoder_held_at_one_count_while_commanded_is_blocked_not_stuck():
    """A finger closed on an object: the command keeps closing, the counts stay."""
    state = np.round(np.c_[_moving(), _moving()] / COUNT) * COUNT
    cmd = np.c_[_moving(), _moving()]
    state[200:400, 4] = state[200, 4]
    c = _contract()
    assert frozen_findings(c, _episode(state, cmd), c.tiers, LAY) == []


def test_counts_held_while_their_velocity_moves_are_stuck_and_masked_when_most_of_the_episode():
    state = np.round(np.c_[_moving(), _moving()] / COUNT) * COUNT
    held = state.copy()
    held[20:, 0] = held[20, 0]  # stuck from frame 20 on
    vel = {
        "right_q": np.gradient(state[:, :3], axis=0) * HZ,
        "left_q": np.gradient(state[:, 3:], axis=0) * HZ,
    }
    c = _contract(velocity=True, action_source="next_state")
    (f,) = frozen_findings(c, _episode(held, velocity=vel), c.tiers, LAY)
    assert f.masked == (("state", R.start),) and not f.frames.any(), f
    assert "masked in the state" in f.message and "velocity integrates" in f.message


def test_a_whole_stream_held_while_the_other_arm_moves_is_stale():
    state = np.c_[_moving(), _moving()]
    state[150:300, 3:] = state[150, 3:]  # the left arm's driver repeats its last message for 3 s
    c = _contract(action_source="next_state")
    (f,) = frozen_findings(c, _episode(state), c.tiers, LAY)
    assert "every channel of /left holds one value" in f.message and "stale stream" in f.message
    assert f.frames[150:300].all() and not f.frames[:149].any()


def test_a_stream_of_counts_held_while_the_other_arm_moves_is_an_idle_arm():
    """A mobile manipulator drives with its arm stowed: encoder counts hold exactly."""
    state = np.round(np.c_[_moving(), _moving()] / COUNT) * COUNT
    state[150:400, 3:] = state[150, 3:]
    c = _contract(action_source="next_state")
    assert frozen_findings(c, _episode(state), c.tiers, LAY) == []


def test_one_command_channel_constant_while_its_joint_moves_is_masked_the_whole_stream_rejects():
    state = np.c_[_moving(), _moving()]
    cmd = state.copy()
    cmd[:, 4] = 0.25  # one channel of left_q_cmd never changes while left_j1 moves
    c = _contract()
    (f,) = frozen_actions(c, _episode(state, cmd), c.tiers, LAY)
    assert f.masked == (("action", L.start + 1),) and not f.verdict and "left_q_cmd[left_j1]" in f.message
    cmd[:, 3:] = [0.1, 0.25, 0.3]  # the whole left command stream is stale
    (f,) = frozen_actions(c, _episode(state, cmd), c.tiers, LAY)
    assert f.verdict and "no channel of left_q_cmd ever changes" in f.message
