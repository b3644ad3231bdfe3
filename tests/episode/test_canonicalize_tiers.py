"""Canonical values and quality decisions against the synthetic ground truth, and each detector alone."""

import json

import numpy as np
import pytest

from dataengine.contract import load_contract
from dataengine.contract.thresholds import TierThresholds
from dataengine.core.layout import canonical_layout
from dataengine.episode import sources
from dataengine.episode.canonicalize import CanonicalEpisode, canonicalize, frame_to_canonical, rebase
from dataengine.episode.episode_sync import sync_episode
from dataengine.episode.tiers import (
    chatter_mask,
    decide,
    longest_segment,
    mask_intervals,
    stationary_trim,
    tier1,
)
from dataengine.synth import FORMATS, SynthConfig, write_synthetic

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

LAY = canonical_layout()
# which detector codes must cover each planted defect, exactly
DEFECT_CODES = {
    "nan_burst": {"t1_non_finite"},
    "timestamp_jump_back": {"t2_non_monotonic", "t2_gap"},
    "gap": {"t2_gap"},
    "frozen_joint": {"t1_frozen"},
    "gripper_chatter": {"t1_gripper_chatter"},
    "stationary_prefix": {"t3_trim_prefix"},
    "stationary_suffix": {"t3_trim_suffix"},
}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Nine episodes per format: each frame-level defect alone in one episode, then the three
    episode-level ones; decided end to end."""
    root = tmp_path_factory.mktemp("tiers")
    out = {}
    for fmt in FORMATS:
        write_synthetic(root / fmt, SynthConfig(fmt=fmt, episodes=9, seed=21, defects=True))
        lc = load_contract(root / fmt / "contract.yaml")
        truth = json.loads((root / fmt / "truth.json").read_text())
        eps = []
        for ref in sources.list_episodes(lc).refs:
            raw = sources.read_episode(lc, ref)
            se = sync_episode(lc, raw)
            ce = canonicalize(lc, se) if len(se.grid_ns) else None
            eps.append((raw, se, ce, decide(lc.contract, raw, se, ce)))
        out[fmt] = (lc, truth, eps)
    return out


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_decision_matches_the_truth(runs, fmt):
    _, truth, eps = runs[fmt]
    assert len(eps) == 9
    for (_, _, _, d), e in zip(eps, truth["episodes"], strict=True):
        x = e["expected"]
        assert (d.status, d.reason) == (x["status"], x["reason"]), (e["index"], d.findings)
        if x["retained"] is not None:
            assert list(d.segment) == x["segment"] and list(d.retained) == x["retained"]


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_planted_defect_is_found_at_its_exact_frames(runs, fmt):
    _, truth, eps = runs[fmt]
    seen = set()
    for d in truth["defects"]:
        if d["frames"] is None:
            continue
        dec = eps[d["episode"]][3]
        codes = DEFECT_CODES[d["kind"]]
        mask = np.zeros(len(truth["episodes"][d["episode"]]["valid"]), dtype=bool)
        for f in dec.findings:
            if f.code in codes and f.frames is not None:
                mask |= f.frames
        assert mask_intervals(mask) == [d["frames"]], (
            d["kind"],
            [(f.code, f.intervals()) for f in dec.findings],
        )
        seen.add(d["kind"])
    assert seen == set(DEFECT_CODES)
    # and nothing is flagged in a clean stretch: every Tier 1-2 flag lies inside a planted defect
    for i, (_, _, ce, dec) in enumerate(eps):
        if ce is None:
            continue
        planted = np.zeros(ce.num_frames, dtype=bool)
        for d in truth["defects"]:
            if d["episode"] == i and d["frames"]:
                planted[d["frames"][0] : d["frames"][1]] = True
        for f in dec.findings:
            if f.frames is not None and f.tier in (1, 2):
                assert not (f.frames & ~planted).any(), (i, f.code, f.intervals())


@pytest.mark.parametrize("fmt", FORMATS)
def test_canonical_values_equal_the_truth(runs, fmt):
    _, truth, eps = runs[fmt]
    for (_, _, ce, _), e in zip(eps, truth["episodes"], strict=True):
        if ce is None or e["expected"]["reason"] == "t0_unreadable":
            continue
        ok = np.array(e["valid"])
        st = np.array([[np.nan if v is None else v for v in r] for r in e["state"]])
        ac = np.array([[np.nan if v is None else v for v in r] for r in e["action"]])
        np.testing.assert_array_equal(ce.state_mask, truth["state_mask"])
        np.testing.assert_array_equal(ce.action_mask, truth["action_mask"])
        np.testing.assert_array_equal(~ce.defect, ok)
        got = rebase(ce.state, 0)
        np.testing.assert_allclose(got[ok], st[ok], atol=1e-6)  # EEF through the TCP, gripper, base pose
        np.testing.assert_allclose(ce.action[ok], ac[ok], atol=1e-6)
        assert np.isnan(ce.state[~ok][:, ce.state_mask]).all()  # never filled
        assert (ce.state[:, ~ce.state_mask] == 0).all() and (ce.action[:, ~ce.action_mask] == 0).all()


def test_fk_disagreement_catches_the_frozen_encoder(runs):
    _, truth, eps = runs["ros1"]
    frozen = next(d for d in truth["defects"] if d["kind"] == "frozen_joint")
    dec = eps[frozen["episode"]][3]
    fk = next(f for f in dec.findings if f.code == "t1_fk_disagreement")
    a, b = frozen["frames"]
    assert fk.frames[a:b].any() and not fk.frames[:a].any() and not fk.frames[b:].any()
    assert fk.value > 0.01
    # on clean episodes FK of the joints reproduces the recorded TCP to numerical precision
    ce = eps[0][2]
    ok = ~ce.defect
    np.testing.assert_allclose(ce.fk_eef["left"][ok], ce.recorded_eef["left"][ok], atol=1e-9)


def test_rebase_is_relative_to_the_first_retained_frame(runs):
    _, truth, eps = runs["ros2-mcap"]
    ce = eps[1][2]
    start = eps[1][3].retained[0]
    r = rebase(ce.state, start)
    sl = LAY.slice("body.base_pose")
    np.testing.assert_allclose(r[start, sl], 0.0, atol=1e-12)
    st = np.array([[np.nan if v is None else v for v in row] for row in truth["episodes"][1]["state"]])
    # truth is relative to frame 0: re-basing it on `start` must give the same numbers
    np.testing.assert_allclose(
        r[start + 5 : start + 50, sl], rebase(st, start)[start + 5 : start + 50, sl], atol=1e-9
    )


def test_frame_chain_to_canonical(runs):
    lc = runs["ros1"][0]
    t = frame_to_canonical(lc.contract, "left_arm_base")
    np.testing.assert_allclose(t[:3, 3], [0.05, 0.22, 0.75])
    np.testing.assert_allclose(np.arctan2(t[1, 0], t[0, 0]), 0.2)
    np.testing.assert_allclose(frame_to_canonical(lc.contract, "base_link"), np.eye(4))


def test_next_state_action_source(runs, tmp_path):
    import yaml

    src = runs["hdf5"][0].path.parent
    doc = yaml.safe_load((src / "contract.yaml").read_text())
    doc["fields"] = [f for f in doc["fields"] if f["role"] == "state"]
    doc["control"]["action_source"] = "next_state"
    p = src / "contract_next_state.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    lc = load_contract(p)
    ref = sources.list_episodes(lc).refs[0]
    ce = canonicalize(lc, sync_episode(lc, sources.read_episode(lc, ref)))
    js = LAY.slice("left.joints")
    np.testing.assert_allclose(ce.action[:-2, js][:, :6], ce.state[1:-1, js][:, :6])
    assert ce.defect[-1] and not ce.action_mask[LAY.slice("left.eef_pos")].any()
    assert ce.action_mask[js][:6].all() and ce.action_mask[LAY.slice("body.base_vel")].all()


# --- detectors alone -----------------------------------------------------------------------------------


def test_chatter_needs_a_fast_burst():
    g = np.r_[np.zeros(50), np.tile([1.0, 1.0, 0.0, 0.0], 5), np.zeros(50)]
    m, rate = chatter_mask(g, 25.0, 2.0, 2.0)
    assert mask_intervals(m) == [[50, 69]] and rate > 10  # first to last switch
    slow = np.r_[np.zeros(50), np.ones(50), np.zeros(50), np.ones(50)]  # a switch every 2 s is normal use
    assert not chatter_mask(slow, 25.0, 2.0, 2.0)[0].any()
    hyst = np.r_[
        np.zeros(10), np.tile([0.45, 0.55], 20), np.zeros(10)
    ]  # dithering inside the hysteresis band
    assert not chatter_mask(hyst, 25.0, 2.0, 2.0)[0].any()


def test_longest_segment_and_stationary_trim():
    bad = np.zeros(100, dtype=bool)
    bad[[10, 40, 41, 70]] = True
    assert longest_segment(bad) == (11, 40)  # ties go to the earliest run
    assert longest_segment(np.ones(5, dtype=bool)) == (0, 0)
    x = np.r_[np.zeros(20), np.linspace(0, 1, 50), np.ones(30)][:, None]
    pre, suf = stationary_trim(x, np.array([1e-3]))
    assert (pre, suf) == (20, 30)  # keep the pose the motion leaves from and the one it arrives at
    assert stationary_trim(np.zeros((30, 2)), np.array([1e-3, 1e-3])) == (30, 0)


def _ce(state, mask):
    T = len(state)
    return CanonicalEpisode(
        "x",
        np.arange(T, dtype=np.int64) * 40_000_000,
        state,
        np.zeros_like(state),
        mask,
        np.zeros(80, dtype=bool),
        np.zeros(T, dtype=bool),
    )


class _C:  # the few contract attributes tier1 reads
    class source:
        control_hz = 25.0

    class control:
        action_source = "next_state"

    @staticmethod
    def fields_by_role(role):
        return []


def test_speed_workspace_and_rotation_detectors():
    T = 100
    st = np.zeros((T, 80))
    mask = np.zeros(80, dtype=bool)
    mask[LAY.slice("right.eef_pos")] = True
    st[:, LAY.slice("right.eef_pos")] = np.c_[np.linspace(0, 0.5, T), np.zeros(T), np.full(T, 0.5)]
    st[50, 36] = 0.4 + 1.0  # a 1 m jump in one step: 25 m/s
    st[80:, 38] = 5.0  # above the workspace
    ce = _ce(st, mask)
    ce.rotation_error["eef"] = np.where(np.arange(T) == 30, 0.5, 0.0)
    found = {f.code: f for f in tier1(_C, ce, TierThresholds(), LAY)}
    assert mask_intervals(found["t1_eef_speed"].frames) == [[50, 52], [80, 81]]
    assert found["t1_eef_speed"].value > 20 and found["t1_eef_speed"].threshold == 2.0
    assert mask_intervals(found["t1_workspace"].frames) == [[80, 100]]  # the jump stays inside the box
    assert mask_intervals(found["t1_rotation_invalid"].frames) == [[30, 31]]


def test_timing_masks_gap_and_jitter():
    from dataengine.episode.sync import control_grid
    from dataengine.episode.tiers import timing_masks

    ms = 1_000_000
    s = np.arange(0, 2000, 20, dtype=np.int64) * ms  # 50 Hz
    s = np.r_[s[:50], s[50:] + 500 * ms]  # a 0.52 s gap after 0.98 s
    s[20] += 15 * ms  # one late sample: intervals of 35 ms and 5 ms around it, isolated
    s[71:81:2] += 15 * ms  # five late samples in a row of ten: sustained jitter
    grid = control_grid(0, int(s[-1]), 25.0)
    gap, jit, max_dt, dev = timing_masks(s, grid, 3.0, 0.5)
    g = grid / ms
    assert mask_intervals(gap) == [[int(np.searchsorted(g, 980, "right")), int(np.searchsorted(g, 1500))]]
    assert max_dt == pytest.approx(0.52)
    assert jit.any() and (g[jit] > 1880).all() and (g[jit] < 2100).all() and dev == pytest.approx(0.75)
    assert not (jit & (g > 380) & (g < 420)).any()  # one late message is not jitter
    _, jit1, _, _ = timing_masks(s, grid, 3.0, 0.5, jitter_window=1, jitter_min_count=1)
    assert (jit1 & (g > 380) & (g < 420)).any()  # unless asked to flag every jittered interval
    back = np.r_[s[:30], s[25:]]  # a backward step is not jitter
    _, jit2, _, _ = timing_masks(back, grid, 3.0, 0.5)
    assert not (jit2 & (g > 500) & (g < 700)).any()


def test_timing_of_a_stream_shorter_than_the_jitter_window():
    """A 10-step episode (RLDS fixtures cut to 10 steps) has 9 intervals, fewer than the 10-interval window."""
    from dataengine.episode.tiers import timing_masks

    stamps = (np.arange(10) * 2e8).astype(np.int64)
    stamps[5] += int(1.5e8)  # one late sample
    grid = np.arange(0, 18e8, 1e8).astype(np.int64)  # grid points inside the sample intervals
    gap, jit, max_dt, dev = timing_masks(stamps, grid, 3.0, 0.5, jitter_window=10, jitter_min_count=1)
    assert gap.shape == jit.shape == (18,) and not gap.any()
    assert jit.any() and dev == pytest.approx(0.75)
