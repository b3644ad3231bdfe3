"""Ground-truth motion of one synthetic episode, the streams a robot would record of it, and the planted
defects.

All motion is analytic in a warped time s(t) (constant during stationary prefix/suffix), so every value
the engine should recover on the control grid is known exactly: joint angles, TCP poses from the robot's
own NumPy FK, gripper opening, base pose and body-frame twist.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from dataengine.core import rotations as rot
from dataengine.core.layout import Layout
from dataengine.synth import robot

CONTROL_HZ = 25.0
JOINT_HZ = 100.0
BASE_HZ = 50.0
CAMERA_HZ = 15.0
VIEWS = ("primary", "wrist_left", "wrist_right")
GRIP_CLOSED_RAW, GRIP_OPEN_RAW = 1000.0, 0.0  # inverted on purpose: the device counts up as it closes
STALE_S = 0.2
T0_NS = 1_700_000_000_000_000_000  # a realistic epoch origin, spaced per episode

# Where each frame-level defect sits in an episode (seconds from its start); disjoint by design.
DEFECT_WINDOWS = {
    "nan_burst": (2.0, 2.3),
    "frozen_joint": (2.5, 5.0),
    "timestamp_jump_back": (5.3, 5.6),
    "gap": (6.0, 6.6),
    "gripper_chatter": (7.0, 7.8),
}
JUMP_BACK_S = 0.3
STATIONARY_PREFIX_S = 1.5
STATIONARY_SUFFIX_S = 1.5
FRAME_DEFECTS = (
    "stationary_prefix_suffix",
    "nan_burst",
    "timestamp_jump_back",
    "gap",
    "frozen_joint",
    "gripper_chatter",
)
EPISODE_DEFECTS = ("all_stationary", "no_language", "truncated_file")
TASKS = (
    "pick up the red cube and place it in the bin",
    "open the drawer and put the cup inside",
    "hand the bottle from the left gripper to the right",
    "push the cart to the table and wipe it",
    "fold the towel on the counter",
    "stack the two bowls by the sink",
)


@dataclass
class Stream:
    """One recorded stream: header stamps, receive stamps and values in source units."""

    header_ns: np.ndarray
    recv_ns: np.ndarray
    values: dict[str, np.ndarray]


@dataclass
class Episode:
    index: int
    duration_s: float
    t0_ns: int
    language: str | None
    defects: list[dict]
    streams: dict[str, Stream]
    grid_ns: np.ndarray
    truth_state: np.ndarray
    truth_action: np.ndarray
    valid: np.ndarray
    camera_frame: dict[str, np.ndarray]
    episode_defects: set[str] = field(default_factory=set)


class Motion:
    """Smooth, seeded motion of both arms, both grippers and the base as functions of time."""

    def __init__(
        self, rng: np.random.Generator, duration_s: float, prefix_s: float, suffix_s: float, frozen: bool
    ):
        self.dur, self.pre, self.move = duration_s, prefix_s, max(duration_s - prefix_s - suffix_s, 0.0)
        self.frozen = frozen
        self.q0 = {a: rng.uniform(-0.4, 0.4, robot.N_ARM_JOINTS) for a in robot.ARMS}
        self.qa = {a: rng.uniform(0.25, 0.6, robot.N_ARM_JOINTS) for a in robot.ARMS}
        # q stays within q0 +- 2 qa: keep that inside 95 % of the URDF limits (the validator checks them)
        reach = np.array([min(-j.lower, j.upper) for j in robot.ARM_CHAIN]) * 0.95
        self.qa = {a: np.minimum(self.qa[a], (reach - np.abs(self.q0[a])) / 2) for a in robot.ARMS}
        self.qf = {a: rng.uniform(0.12, 0.3, robot.N_ARM_JOINTS) for a in robot.ARMS}
        self.qp = {a: rng.uniform(0, 2 * np.pi, robot.N_ARM_JOINTS) for a in robot.ARMS}
        self.gp = {a: rng.uniform(0, 2 * np.pi) for a in robot.ARMS}
        self.base0 = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3)])
        self.yaw0 = rng.uniform(2.6, 3.0)  # near +pi so yaw wraps: unwrapping gets exercised
        self.bx, self.by, self.byaw = rng.uniform(0.2, 0.5), rng.uniform(0.1, 0.3), rng.uniform(0.4, 0.8)
        self.fx, self.fy, self.fyaw = rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.12), rng.uniform(0.05, 0.1)

    def s(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Warped time and its derivative: still during prefix and suffix (and for all-stationary)."""
        if self.frozen:
            return np.zeros_like(t), np.zeros_like(t)
        s = np.clip(t - self.pre, 0.0, self.move)
        ds = ((t > self.pre) & (t < self.pre + self.move)).astype(np.float64)
        return s, ds

    def q(self, arm: str, t: np.ndarray) -> np.ndarray:
        s, _ = self.s(t)
        phase = 2 * np.pi * self.qf[arm][None] * s[:, None] + self.qp[arm][None]
        return self.q0[arm][None] + self.qa[arm][None] * (np.sin(phase) - np.sin(self.qp[arm][None]))

    def grip(self, arm: str, t: np.ndarray) -> np.ndarray:
        s, _ = self.s(t)
        return 0.5 + 0.5 * np.tanh(3.0 * np.sin(2 * np.pi * 0.15 * s + self.gp[arm]))

    def base(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(xy (N,2) in odom, yaw (N,) wrapped to (-pi, pi], body twist (N,3) vx, vy, wz)."""
        s, ds = self.s(t)
        wx, wy, wyaw = 2 * np.pi * self.fx, 2 * np.pi * self.fy, 2 * np.pi * self.fyaw
        x = self.base0[0] + self.bx * (1 - np.cos(wx * s))
        y = self.base0[1] + self.by * np.sin(wy * s)
        yaw = self.yaw0 + self.byaw * np.sin(wyaw * s)
        xd, yd = self.bx * wx * np.sin(wx * s) * ds, self.by * wy * np.cos(wy * s) * ds
        yawd = self.byaw * wyaw * np.cos(wyaw * s) * ds
        c, sn = np.cos(yaw), np.sin(yaw)
        twist = np.stack([c * xd + sn * yd, -sn * xd + c * yd, yawd], axis=-1)
        return np.stack([x, y], -1), np.angle(np.exp(1j * yaw)), twist

    def unwrapped_yaw(self, t: np.ndarray) -> np.ndarray:
        s, _ = self.s(t)
        return self.yaw0 + self.byaw * np.sin(2 * np.pi * self.fyaw * s)


def tcp_in_base(arm: str, q: np.ndarray) -> np.ndarray:
    return robot.mount_transform(arm) @ robot.flange_in_arm_base(q) @ robot.tcp_transform()


def _times(rate: float, duration_s: float) -> np.ndarray:
    """Sample times in seconds and exact integer nanoseconds (rates divide 1e9 evenly or nearly)."""
    n = int(np.floor(duration_s * rate + 1e-9))
    return np.arange(n) / rate


def _ns(t: np.ndarray, t0_ns: int) -> np.ndarray:
    return t0_ns + np.round(t * 1e9).astype(np.int64)


def _in(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    return (t >= window[0] - 1e-9) & (t < window[1] - 1e-9)


@dataclass
class _Recording:
    """What one episode's streams are recorded from: the motion, the seeded generator (receive latencies,
    quaternion sign flips), the time origin, and the defect windows that alter the readings."""

    rng: np.random.Generator
    motion: Motion
    t0_ns: int
    frozen_w: tuple[float, float] | None
    chatter_w: tuple[float, float] | None

    def stream(self, t: np.ndarray, values: dict[str, np.ndarray]) -> Stream:
        """A stamped stream received 1-4 ms after its header time (one draw per message)."""
        return Stream(
            _ns(t, self.t0_ns), _ns(t, self.t0_ns) + self.rng.integers(1_000_000, 4_000_000, len(t)), values
        )

    def q(self, arm: str, t: np.ndarray) -> np.ndarray:
        """The joint angles as recorded (a frozen joint holds), not as the arm moves."""
        q = self.motion.q(arm, t)
        if self.frozen_w and arm == "left":  # a stuck encoder: the reading holds while the arm moves
            m = _in(t, self.frozen_w)
            q[m, 2] = self.motion.q(arm, np.array([self.frozen_w[0]]))[0, 2]
        return q

    def grip(self, arm: str, t: np.ndarray) -> np.ndarray:
        """The gripper opening as recorded (chatter included)."""
        g = self.motion.grip(arm, t)
        if self.chatter_w and arm == "left":
            m = _in(t, self.chatter_w)
            g[m] = (np.floor((t[m] - self.chatter_w[0]) / 0.08 + 1e-9) % 2 == 0).astype(np.float64)
        return g


def _grip_raw(frac):
    return GRIP_CLOSED_RAW + frac * (GRIP_OPEN_RAW - GRIP_CLOSED_RAW)


def _record_arms(rec: _Recording, tj: np.ndarray, dt: float, nan_burst: bool, streams: dict[str, Stream]):
    """Joint states (deg, raw gripper), joint commands and flange poses of both arms."""
    for arm in robot.ARMS:
        q = rec.q(arm, tj)
        g = rec.grip(arm, tj)
        pos = np.concatenate([np.degrees(q), _grip_raw(g)[:, None]], axis=1)
        if nan_burst and arm == "left":
            pos[_in(tj, DEFECT_WINDOWS["nan_burst"])] = np.nan
        streams[f"/{arm}_arm/joint_states"] = rec.stream(tj, {"position": pos})
        # command: the joint target for the next control step, and a binary gripper command
        qc = rec.motion.q(arm, tj + dt)
        gc = np.where(rec.motion.grip(arm, tj + dt) > 0.5, 1.0, 0.0)
        streams[f"/{arm}_arm/joint_cmd"] = rec.stream(
            tj, {"position": np.concatenate([np.degrees(qc), _grip_raw(gc)[:, None]], axis=1)}
        )
        # flange pose in the arm's mount frame, mm and xyzw with random (valid) sign flips
        fl = robot.flange_in_arm_base(rec.motion.q(arm, tj))
        quat = Rotation.from_matrix(fl[:, :3, :3]).as_quat()
        quat *= np.where(rec.rng.random(len(quat)) < 0.3, -1.0, 1.0)[:, None]  # drawn before its latencies
        streams[f"/{arm}_arm/flange_pose"] = rec.stream(
            tj, {"position": fl[:, :3, 3] * 1000.0, "orientation": quat}
        )


def _record_base(rec: _Recording, tb: np.ndarray, dt: float, streams: dict[str, Stream]):
    """Odometry (pose and body twist) and the velocity command."""
    xy, yaw, tw = rec.motion.base(tb)
    yaw_q = Rotation.from_euler("z", yaw[:, None]).as_quat()
    streams["/odom"] = rec.stream(
        tb,
        {
            "position": np.c_[xy, np.zeros(len(tb))],
            "orientation": yaw_q,
            "linear": np.c_[tw[:, :2], np.zeros(len(tb))],
            "angular": np.c_[np.zeros((len(tb), 2)), tw[:, 2]],
        },
    )
    _, _, twc = rec.motion.base(tb + dt)
    # cmd_vel is a bare Twist: no header, its time is the receive time (no latency, so truth stays exact)
    streams["/cmd_vel"] = Stream(
        _ns(tb, rec.t0_ns),
        _ns(tb, rec.t0_ns),
        {"linear": np.c_[twc[:, :2], np.zeros(len(tb))], "angular": np.c_[np.zeros((len(tb), 2)), twc[:, 2]]},
    )


class _DefectLog:
    """The planted defects of one episode as truth.json lists them, and the grid frames they invalidate."""

    def __init__(self, index: int, tg: np.ndarray):
        self.index, self.tg = index, tg
        self.defects: list[dict] = []
        self.invalid = np.zeros(len(tg), dtype=bool)

    def note(
        self,
        kind: str,
        window: tuple[float, float],
        stream: str,
        detail: str,
        flag: tuple[float, float] | None,
        frames_range: tuple[int, int] | None = None,
    ):
        tg = self.tg
        frames = np.flatnonzero(_in(tg, flag or window)) if frames_range is None else np.arange(*frames_range)
        self.defects.append(
            {
                "kind": kind,
                "episode": self.index,
                "stream": stream,
                "detail": detail,
                "time_range_s": [window[0], window[1]],
                "frames": [int(frames[0]), int(frames[-1]) + 1] if len(frames) else [0, 0],
            }
        )
        if flag is not None:
            self.invalid[_in(tg, flag)] = True

    def episode_level(self, kinds: set[str]):
        for kind in sorted(kinds):
            self.defects.append(
                {
                    "kind": kind,
                    "episode": self.index,
                    "stream": "*",
                    "detail": "",
                    "time_range_s": None,
                    "frames": None,
                }
            )


def _jump_back(streams: dict[str, Stream], t0_ns: int, log: _DefectLog):
    w = DEFECT_WINDOWS["timestamp_jump_back"]
    s = streams["/left_arm/joint_states"]
    m = _in((s.header_ns - t0_ns) / 1e9, w)
    s.header_ns = s.header_ns.copy()
    s.header_ns[m] -= int(JUMP_BACK_S * 1e9)
    # ambiguous from the first revisited stamp; no valid stamp until the window ends
    first_revisited = float((s.header_ns[m].min() - t0_ns) / 1e9)
    log.note(
        "timestamp_jump_back",
        w,
        "/left_arm/joint_states",
        f"header stamps jump back {JUMP_BACK_S} s",
        (first_revisited, w[1]),
    )


def _drop_gap(streams: dict[str, Stream], t0_ns: int, log: _DefectLog):
    w = DEFECT_WINDOWS["gap"]
    for name, s in streams.items():
        if name == "/task/instruction":
            continue
        keep = ~_in((s.recv_ns - t0_ns) / 1e9, w) & ~_in((s.header_ns - t0_ns) / 1e9, w)
        streams[name] = Stream(s.header_ns[keep], s.recv_ns[keep], {k: v[keep] for k, v in s.values.items()})
    log.note("gap", w, "*", "no message on any stream", w)


def _note_stationary(log: _DefectLog, duration_s: float):
    # the robot is still before/after these times; the frame it leaves from and the frame it arrives at
    # belong to the motion, so the trimmed frames are all still frames but those two
    tg = log.tg
    n_still = int(np.count_nonzero(tg < STATIONARY_PREFIX_S - 1e-9))
    first_rest = int(np.flatnonzero(tg >= duration_s - STATIONARY_SUFFIX_S - 1e-9)[0])
    log.note(
        "stationary_prefix",
        (0.0, STATIONARY_PREFIX_S),
        "*",
        "robot still (trimmed frames)",
        None,
        (0, n_still - 1),
    )
    log.note(
        "stationary_suffix",
        (duration_s - STATIONARY_SUFFIX_S, duration_s),
        "*",
        "robot still (trimmed frames)",
        None,
        (first_rest + 1, len(tg)),
    )


def _plant_frame_defects(
    rec: _Recording, streams: dict[str, Stream], log: _DefectLog, frame_defects: list[str], duration_s: float
):
    """Frame-level defects on the recorded streams, in truth.json's order."""
    if "nan_burst" in frame_defects:  # the NaNs themselves are written by _record_arms
        w = DEFECT_WINDOWS["nan_burst"]
        log.note("nan_burst", w, "/left_arm/joint_states", "position is NaN", w)
    if "frozen_joint" in frame_defects:
        log.note("frozen_joint", rec.frozen_w, "/left_arm/joint_states", "left_joint3 holds its value", None)
    if "gripper_chatter" in frame_defects:
        sw = _switch_frames(rec.grip("left", log.tg))
        sw = sw[_in(log.tg[sw], rec.chatter_w)]
        log.note(
            "gripper_chatter",
            rec.chatter_w,
            "/left_arm/joint_states",
            "gripper toggles every 0.08 s",
            None,
            (int(sw[0]), int(sw[-1]) + 1),
        )
    if "timestamp_jump_back" in frame_defects:
        _jump_back(streams, rec.t0_ns, log)
    if "gap" in frame_defects:
        _drop_gap(streams, rec.t0_ns, log)
    if "stationary_prefix_suffix" in frame_defects:
        _note_stationary(log, duration_s)


def _ground_truth(
    rec: _Recording, layout: Layout, tg: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """State and action on the control grid: what the engine should recover from the records."""
    motion = rec.motion
    st = np.zeros((len(tg), layout.dims))
    ac = np.zeros((len(tg), layout.dims))
    for arm in robot.ARMS:
        js = layout.segment(f"{arm}.joints")
        q = rec.q(arm, tg)
        st[:, js.start : js.start + robot.N_ARM_JOINTS] = q
        tcp = tcp_in_base(arm, motion.q(arm, tg))  # the pose stream is not frozen: it carries the real motion
        st[:, layout.slice(f"{arm}.eef_pos")] = tcp[:, :3, 3]
        st[:, layout.slice(f"{arm}.eef_rot6d")] = rot.matrix_to_rot6d(tcp[:, :3, :3])
        st[:, layout.slice(f"{arm}.gripper")] = rec.grip(arm, tg)[:, None]
        ac[:, js.start : js.start + robot.N_ARM_JOINTS] = motion.q(arm, tg + dt)
        ac[:, layout.slice(f"{arm}.gripper")] = (motion.grip(arm, tg + dt) > 0.5)[:, None]
    xy, _, tw = motion.base(tg)
    yaw_u = motion.unwrapped_yaw(tg)
    c0, s0 = np.cos(yaw_u[0]), np.sin(yaw_u[0])
    d = xy - xy[0]
    st[:, layout.slice("body.base_vel")] = tw
    st[:, layout.slice("body.base_pose")] = np.c_[
        c0 * d[:, 0] + s0 * d[:, 1], -s0 * d[:, 0] + c0 * d[:, 1], yaw_u - yaw_u[0]
    ]
    ac[:, layout.slice("body.base_vel")] = motion.base(tg + dt)[2]
    return st, ac


def _camera_frames(streams: dict[str, Stream], grid_ns: np.ndarray) -> dict[str, np.ndarray]:
    """Per view, the camera frame each grid step shows (-1 where none is fresh enough)."""
    camera_frame = {}
    for view in VIEWS:
        s = streams[f"/cam_{view}/image/compressed"]
        k = np.searchsorted(s.header_ns, grid_ns, side="right") - 1
        age = grid_ns - s.header_ns[np.clip(k, 0, None)]
        idx = np.where((k >= 0) & (age <= int(STALE_S * 1e9)), s.values["frame"][np.clip(k, 0, None)], -1)
        camera_frame[view] = idx.astype(np.int64)
    return camera_frame


def build_episode(
    index: int,
    seed: int,
    duration_s: float,
    layout: Layout,
    frame_defects: list[str],
    episode_defects: set[str],
    grid_only: bool,
) -> Episode:
    """Plan, record and ground-truth one episode.

    `grid_only` records every stream on the control grid (HDF5/LeRobot style) instead of at sensor rates.
    """
    # the draw order on rng is the data: motion, language, then the streams as _record_* write them
    rng = np.random.default_rng([seed, index])
    stationary = "stationary_prefix_suffix" in frame_defects
    motion = Motion(
        rng,
        duration_s,
        STATIONARY_PREFIX_S if stationary else 0.0,
        STATIONARY_SUFFIX_S if stationary else 0.0,
        "all_stationary" in episode_defects,
    )
    t0_ns = T0_NS + index * 3_600_000_000_000
    dt = 1.0 / CONTROL_HZ
    tg = _times(CONTROL_HZ, duration_s)
    grid_ns = _ns(tg, t0_ns)
    language = None if "no_language" in episode_defects else TASKS[int(rng.integers(len(TASKS)))]
    rate = (
        {"joint": CONTROL_HZ, "base": CONTROL_HZ, "camera": CONTROL_HZ}
        if grid_only
        else {"joint": JOINT_HZ, "base": BASE_HZ, "camera": CAMERA_HZ}
    )
    rec = _Recording(
        rng,
        motion,
        t0_ns,
        DEFECT_WINDOWS["frozen_joint"] if "frozen_joint" in frame_defects else None,
        DEFECT_WINDOWS["gripper_chatter"] if "gripper_chatter" in frame_defects else None,
    )
    streams: dict[str, Stream] = {}
    _record_arms(rec, _times(rate["joint"], duration_s), dt, "nan_burst" in frame_defects, streams)
    _record_base(rec, _times(rate["base"], duration_s), dt, streams)
    tc = _times(rate["camera"], duration_s)
    for view in VIEWS:
        streams[f"/cam_{view}/image/compressed"] = rec.stream(tc, {"frame": np.arange(len(tc))})
    if language is not None:
        streams["/task/instruction"] = Stream(
            np.array([t0_ns]), np.array([t0_ns]), {"data": np.array([language])}
        )

    log = _DefectLog(index, tg)
    _plant_frame_defects(rec, streams, log, frame_defects, duration_s)
    log.episode_level(episode_defects)
    st, ac = _ground_truth(rec, layout, tg, dt)
    camera_frame = _camera_frames(streams, grid_ns)
    st[log.invalid] = np.nan
    ac[log.invalid] = np.nan
    return Episode(
        index,
        duration_s,
        t0_ns,
        language,
        log.defects,
        streams,
        grid_ns,
        st,
        ac,
        ~log.invalid,
        camera_frame,
        set(episode_defects),
    )


def _switch_frames(g: np.ndarray) -> np.ndarray:
    """Grid frames where the gripper flips between open (> 0.6) and closed (< 0.4), with hysteresis."""
    state, out = g[0] >= 0.5, []
    for k in range(1, len(g)):
        new = True if g[k] > 0.6 else False if g[k] < 0.4 else state
        if new != state:
            out.append(k)
        state = new
    return np.asarray(out, dtype=int)


def expected_decision(ep: Episode, min_length: int) -> dict:
    """What the engine must decide, from the planted defects alone: the longest run free of frame-level
    defects, trimmed of the stationary prefix/suffix, or the episode-level rejection."""
    for kind, reason in (
        ("truncated_file", "t0_unreadable"),
        ("no_language", "t0_language_missing"),
        ("all_stationary", "t3_stationary"),
    ):
        if kind in ep.episode_defects:
            return {"status": "rejected", "reason": reason, "segment": None, "retained": None}
    n = len(ep.grid_ns)
    bad = np.zeros(n, dtype=bool)
    trims = {}
    for d in ep.defects:
        if d["kind"] in ("stationary_prefix", "stationary_suffix"):
            trims[d["kind"]] = d["frames"]
        elif d["frames"]:
            bad[d["frames"][0] : d["frames"][1]] = True
    runs, k = [], 0
    while k < n:
        if bad[k]:
            k += 1
            continue
        j = k
        while j < n and not bad[j]:
            j += 1
        runs.append((k, j))
        k = j
    a, b = max(runs, key=lambda r: (r[1] - r[0], -r[0])) if runs else (0, 0)
    if b - a < min_length:
        return {"status": "rejected", "reason": "seg_too_short", "segment": [a, b], "retained": None}
    ra, rb = a, b
    if "stationary_prefix" in trims and a < trims["stationary_prefix"][1]:
        ra = trims["stationary_prefix"][1]
    if "stationary_suffix" in trims and b > trims["stationary_suffix"][0]:
        rb = trims["stationary_suffix"][0]
    if rb - ra < min_length:
        return {
            "status": "rejected",
            "reason": "t3_too_short_after_trim",
            "segment": [a, b],
            "retained": None,
        }
    return {"status": "retained", "reason": None, "segment": [a, b], "retained": [ra, rb]}


def masks(layout: Layout) -> tuple[np.ndarray, np.ndarray]:
    """State and action masks of the synthetic robot (joint-space supervision)."""
    state = np.zeros(layout.dims, dtype=bool)
    action = np.zeros(layout.dims, dtype=bool)
    for arm in robot.ARMS:
        js = layout.segment(f"{arm}.joints")
        for m in (state, action):
            m[js.start : js.start + robot.N_ARM_JOINTS] = True
            m[layout.slice(f"{arm}.gripper")] = True
        state[layout.slice(f"{arm}.eef_pos")] = True
        state[layout.slice(f"{arm}.eef_rot6d")] = True
    state[layout.slice("body.base_vel")] = True
    state[layout.slice("body.base_pose")] = True
    action[layout.slice("body.base_vel")] = True
    return state, action
