"""Quality-tier thresholds: every default lives here, in one place.

A contract's `tiers:` section overrides any of them for its source; unknown keys are errors.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

ACTION_CHUNK = 64  # the model's action horizon (paper, Section 4)

# The detectors a contract may switch off with `tiers: {disable: [CODE, ...]}`, and what each judges. Structural
# Tier 0 verdicts (unreadable, missing field, too short, non-finite) cannot be: their data cannot be written.
# The episode layer's registry (dataengine/episode/detectors.py) declares exactly these codes, each with the
# thresholds of RETUNE (tests/test_detectors.py); `dataengine contract detectors` lists them.
DETECTORS = {
    "t0_camera_black": "a black or flat camera frame (pass 2, decoded pixels)",
    "t0_camera_frozen": "a camera whose pictures stay alike while the robot moves (pass 2)",
    "t0_camera_stereo_pair": "a view that is a side-by-side stereo pair without a `crop` (pass 2)",
    "t1_eef_speed": "TCP speed above eef_speed_max_mps",
    "t1_workspace": "TCP outside the workspace box",
    "t1_fk_disagreement": "a recorded TCP pose against FK of the recorded joints",
    "t1_rotation_invalid": "a rotation that is not orthonormal before projection",
    "t1_frozen": "a stale stream (every channel held) or a stuck channel (held while its velocity or command moves)",
    "t1_gripper_chatter": "gripper open/close switching faster than gripper_max_switch_hz",
    "t1_gripper_range": "gripper raw values outside the declared closed..open",
    "t1_gripper_encoding": "which of a gripper key's per-episode encodings an episode is in; masked if it cannot be told",
    "t1_twist_pose": "base twist against the base pose's motion (unit, order)",
    "t1_base_not_planar": "a planar base tilted (a misread quaternion order)",
    "t1_joint_limits": "joints outside their URDF limits (state and action)",
    "t1_implausible": "a TCP beyond any arm's reach (a unit or frame error)",
    "t1_joint_unit": "joints declared deg that are radians, or rad that are degrees",
    "t1_joint_velocity": "joint velocities against the positions' motion",
    "t1_delta_action": "delta pose actions against the state's motion, in size",
    "t1_delta_direction": "delta pose actions against the state's steps, in direction",
    "t1_gripper_direction": "gripper state and command moving opposite ways",
    "t1_zero_slot": "a mapped joint exactly 0 while the field's others move (warning)",
    "t1_zero_filled": "a whole joints field exactly 0 while others move: a zero-filled missing stream (masked)",
    "t1_action_range": "joint targets beyond their joints' range (warning)",
    "t1_action_scale": "joint targets on another scale than their joints (deg over rad, or the reverse)",
    "t1_spike": "one frame out and straight back, far beyond the channel's step, resolution and range",
    "t1_action_frozen": "a command channel constant for the whole episode while its own joint moves",
    "t1_action_lag": "joint targets trailing the state",
    "t1_joint_target_swap": "a joint target tracking another joint's state",
    "t1_normalized_units": "joints declared deg/rad that saturate at round bounds (normalised units)",
    "t1_saturated": "a joint at exactly a round bound on many samples (a warning; one joint is not a verdict)",
    "t2_gap": "a gap in a stream's samples",
    "t2_jitter": "sustained irregular sample intervals",
    "t2_camera_stale": "a required camera without a frame within its max age",
    "t3_keyframe_start": "the retained start moved to the source videos' next common keyframe, so they are copied",
}


# The thresholds that retune each detector (a detector without any is judged by the contract's own values,
# a gripper's closed/open, or by nothing one could tune).
RETUNE = {
    "t1_eef_speed": ("eef_speed_max_mps",),
    "t1_workspace": ("workspace_min_m", "workspace_max_m"),
    "t1_fk_disagreement": ("fk_pos_tol_m", "fk_rot_tol_rad"),
    "t1_rotation_invalid": ("rotation_tol",),
    "t1_frozen": ("frozen_max_s", "frozen_quantum"),
    "t1_gripper_chatter": ("gripper_max_switch_hz", "gripper_switch_window_s"),
    "t1_twist_pose": ("twist_pose_ratio_max", "twist_pose_window_ratio_max"),
    "t1_base_not_planar": ("base_tilt_max_rad",),
    "t1_joint_limits": ("joint_limit_tol_rad",),
    "t1_implausible": ("tcp_reach_max_m",),
    "t1_joint_unit": ("degree_joints_min_reach", "radian_joints_max_reach"),
    "t1_joint_velocity": ("joint_velocity_ratio_max", "joint_velocity_window_ratio_max"),
    "t1_delta_action": ("delta_action_ratio_max",),
    "t1_delta_direction": ("delta_direction_min_cos", "delta_direction_max_lag"),
    "t1_gripper_direction": ("gripper_direction_min_anticorrelation",),
    "t1_gripper_encoding": ("gripper_encoding_min_coverage",),
    "t1_action_range": ("action_range_factor", "action_range_min"),
    "t1_action_scale": ("action_scale_ratio_max", "action_scale_min_span"),
    "t1_spike": ("spike_factor", "spike_min", "spike_range_fraction"),
    "t1_action_frozen": ("stationary_joint_eps_rad", "stationary_eef_eps_m"),
    "t1_zero_filled": ("stationary_joint_eps_rad",),
    "t1_action_lag": ("action_lag_frames",),
    "t1_joint_target_swap": ("joint_target_other_ratio", "joint_target_min_span"),
    "t1_normalized_units": ("normalized_saturation_share",),
    "t2_gap": ("gap_factor", "stale_max_age_s"),
    "t2_jitter": ("jitter_max_frac", "jitter_min_count", "jitter_chance"),
    "t2_camera_stale": ("stale_max_age_s",),
    "t3_keyframe_start": ("keyframe_shift_max_frames",),
}


def how_to_tune(code: str) -> str:
    """What a detector's message says about switching it off or retuning it, in the contract's `tiers:`."""
    keys = RETUNE.get(code, ())
    retune = f"tiers.{', '.join(keys)} retune{'s' if len(keys) == 1 else ''} it, " if keys else ""
    return f"{retune}tiers.disable: [{code}] turns it off"


class TierThresholds(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    disable: list[str] = Field(
        [],
        description="detectors switched off for this source (their findings are not recorded and the "
        "validator skips its counterpart, saying so; `disable`, not `off`, which YAML reads as false): "
        + ", ".join(DETECTORS),
    )

    @field_validator("disable")
    @classmethod
    def _known_detectors(cls, v: list[str]) -> list[str]:
        unknown = [c for c in v if c not in DETECTORS]
        if unknown:
            raise ValueError(f"unknown detector(s) {', '.join(unknown)}; known: {', '.join(DETECTORS)}")
        return v

    # Tier 0 / segmenting
    segments: Literal["longest", "all"] = Field(
        "longest",
        description="longest: each episode keeps its longest valid segment (the paper's rule); all: every "
        "valid segment of at least min_length_steps becomes its own episode, recorded in the manifest with "
        "its source episode and range",
    )
    min_length_steps: int = Field(
        ACTION_CHUNK + 16, ge=1, description="shortest retained segment, in control steps"
    )
    require_language: bool = Field(True, description="reject episodes without a language instruction")
    keyframe_shift_max_frames: int = Field(
        15,
        ge=0,
        description="an already-encoded source whose retained start falls between keyframes: move the start "
        "to the next keyframe all its views share, at most this many frames on, so they are stream-copied "
        "(t3_keyframe_start); further, or 0, and the views are re-encoded from the exact start",
    )
    # Tier 1, physical
    eef_speed_max_mps: float = Field(2.0, gt=0, description="TCP speed limit, m/s")
    workspace_min_m: list[float] = Field(
        [-2.0, -2.0, -1.0],
        min_length=3,
        max_length=3,
        description="workspace box lower corner in the canonical frame, m",
    )
    workspace_max_m: list[float] = Field(
        [2.0, 2.0, 2.5],
        min_length=3,
        max_length=3,
        description="workspace box upper corner in the canonical frame, m",
    )
    rotation_tol: float = Field(1e-3, gt=0, description="max |R^T R - I| entry and |det R - 1|")
    frozen_max_s: float = Field(
        2.0, gt=0, description="a channel exactly constant longer than this while others move"
    )
    frozen_quantum: float = Field(
        1e-5,
        ge=0,
        description="channels whose distinct values lie this far apart or more (an encoder's counts, SI units) "
        "hold exact values when still: their holds are stale only when their own commands move meanwhile",
    )
    frozen_tol: float = Field(
        1e-9,
        ge=0,
        description="changes smaller than this (SI units) are float noise: neither motion nor a new value",
    )
    gripper_encoding_min_coverage: float = Field(
        0.5,
        gt=0,
        le=1,
        description="an episode whose gripper values fit several of its key's encodings is read in the one "
        "they span this fraction of; below it in all, its gripper slot is masked (t1_gripper_encoding)",
    )
    gripper_max_switch_hz: float = Field(
        2.0, gt=0, description="open/close switches per second over the window"
    )
    gripper_switch_window_s: float = Field(2.0, gt=0)
    fk_pos_tol_m: float = Field(0.01, gt=0, description="recorded EEF vs FK(joints), position")
    fk_rot_tol_rad: float = Field(0.05, gt=0, description="recorded EEF vs FK(joints), geodesic angle")
    # Tier 1, physical consistency (contract mistakes: wrong unit, quaternion order, column index)
    twist_pose_ratio_max: float = Field(
        2.0,
        gt=1,
        description="base pose travel / integrated twist (and heading turned / integrated wz) over the "
        "episode outside [1/x, x] rejects it (a unit mistake is a factor of 57 or 1000)",
    )
    twist_pose_window_ratio_max: float = Field(
        10.0,
        gt=1,
        description="the same ratio over one window outside [1/x, x] flags its frames (real odometry "
        "varies 0.3-2x over a window)",
    )
    twist_pose_window_s: float = Field(2.0, gt=0, description="window the twist/pose ratio is judged over")
    twist_pose_min_motion_m: float = Field(
        0.5, gt=0, description="windows where pose and twist both travel less are not judged"
    )
    twist_pose_min_turn_rad: float = Field(
        0.5, gt=0, description="windows where pose and twist both turn less are not judged"
    )
    joint_velocity_ratio_max: float = Field(
        2.0,
        gt=1,
        description="joint travel / integrated joint velocity over the episode outside [1/x, x] rejects "
        "it (per joints field; deg/s for rad/s is a factor of 57)",
    )
    joint_velocity_window_ratio_max: float = Field(
        10.0, gt=1, description="the same ratio over one window outside [1/x, x] flags its frames"
    )
    joint_velocity_window_s: float = Field(2.0, gt=0, description="window the joint ratio is judged over")
    joint_velocity_min_hz: float = Field(
        5.0,
        gt=0,
        description="below this control rate the check is off: a velocity sampled seconds apart (a robot "
        "holding calibration poses) says nothing about the motion between samples",
    )
    joint_velocity_min_motion: float = Field(
        0.1,
        gt=0,
        description="windows where positions and velocities both travel less (rad or m, summed over the "
        "field's joints) are not judged",
    )
    spike_factor: float = Field(
        20.0, gt=1, description="a frame farther than this many typical steps from both neighbours is a spike"
    )
    spike_min: float = Field(0.05, ge=0, description="smallest excursion (rad or m) that counts as a spike")
    spike_range_fraction: float = Field(
        0.05,
        ge=0,
        description="a spike also exceeds this fraction of the channel's spread (p5..p95 over the episode): "
        "noise on a wide channel in normalised units is not one",
    )
    action_lag_frames: int = Field(
        3, ge=1, description="joint targets trailing the state by this many frames contradict their semantics"
    )
    base_tilt_max_rad: float = Field(
        0.35, gt=0, description="an omni or differential base tilted more than this is a misread orientation"
    )
    joint_limit_tol_rad: float = Field(
        1e-3, ge=0, description="tolerance on the URDF joint limits (the validator's contract.joint_limits)"
    )
    action_range_factor: float = Field(
        1.0,
        gt=0,
        description="joint targets beyond the joints' own range by more than this many times that range "
        "(and action_range_min) are a warning: another unit, scale or order",
    )
    action_range_min: float = Field(0.5, ge=0, description="smallest excess over the state range warned of")
    delta_action_ratio_max: float = Field(
        20.0,
        gt=1,
        description="the state pose's travel (or turn) over an episode / what its delta actions add up to, "
        "outside [1/x, x], rejects the episode: a unit or scale off by 57.3, 100 or 1000 on one side",
    )
    delta_action_min_motion_m: float = Field(
        0.05, gt=0, description="episodes where the state and the deltas both travel less are not judged"
    )
    delta_action_min_turn_rad: float = Field(
        0.1, gt=0, description="episodes where the state and the deltas both turn less are not judged"
    )
    delta_direction_min_cos: float = Field(
        0.3,
        ge=-1,
        le=1,
        description="the state pose's steps against its delta actions, as the normalised inner product of "
        "the two step sequences over an episode (1: the same direction; best of delta_direction_max_lag "
        "lags): below this the arm moves elsewhere than it is told, and the episode is rejected: axes "
        "swapped, a sign, an Euler sequence or the delta frame",
    )
    delta_direction_max_lag: int = Field(
        2, ge=0, description="steps by which the state may trail its delta actions in the direction check"
    )
    joint_target_other_ratio: float = Field(
        0.5,
        gt=0,
        le=1,
        description="a joint target closer to another joint's state than this fraction of its distance to "
        "its own (the best of lags 0..action_lag_frames) reads a permuted select: the episode is rejected",
    )
    joint_target_min_span: float = Field(
        0.02, ge=0, description="joints whose state or target spans less are not compared"
    )
    gripper_direction_min_anticorrelation: float = Field(
        0.5,
        gt=0,
        le=1,
        description="a gripper state and command correlated below minus this over an episode move opposite "
        "ways: closed/open swapped on one side, the episode is rejected",
    )
    gripper_direction_min_span: float = Field(
        0.1, gt=0, description="both must span this much of closed..open for the direction to be judged"
    )
    contract_mistake_max_share: float = Field(
        0.05,
        ge=0,
        le=1,
        description="a plan where more of the judged episodes (retained or rejected by one) are rejected by "
        "a contract-mistake verdict (`tiers.CONTRACT_MISTAKES`) is refused before anything is written: the "
        "episodes such a check could not judge are wrong in the same way; 1: write the rest anyway",
    )
    degree_joints_min_reach: float = Field(
        math.tau,
        ge=0,
        description="an arm's joints declared in deg that all stay within this many degrees of zero for a "
        "whole episode (while one moves degree_joints_min_span) are radians: an episode is rejected; 0: off",
    )
    degree_joints_min_span: float = Field(
        0.3, ge=0, description="smallest motion (in the declared unit) of some joint for that to be judged"
    )
    radian_joints_max_reach: float = Field(
        math.tau,
        ge=0,
        description="an arm's joints declared in rad of which radian_joints_min_count reach beyond this (a full "
        "turn) without a URDF limit are degrees: the episode is rejected; 0: off",
    )
    radian_joints_min_count: int = Field(
        2, ge=1, description="joints beyond a full turn for that (one continuous wrist may spin)"
    )
    normalized_saturation_share: float = Field(
        0.02,
        ge=0,
        le=1,
        description="joints declared deg/rad whose recorded values sit exactly at a round bound (+-100, 0..100, "
        "+-1, 4095) on this share of the samples, on two joints at least, are in normalised units: the "
        "episode is rejected unless the field states a calibration; 0: off",
    )
    action_scale_ratio_max: float = Field(
        20.0,
        gt=1,
        description="joint targets whose span is, in the median over the field's joints, outside [1/x, x] "
        "times their joints' span are on another scale (deg over rad: 57.3): the episode is rejected",
    )
    action_scale_min_span: float = Field(
        0.1, gt=0, description="joints where neither state nor target spans this much (rad) are not compared"
    )
    tcp_reach_max_m: float = Field(
        3.0, gt=0, description="a TCP farther from the canonical frame is a unit or frame error"
    )
    # Tier 2, time
    jitter_max_frac: float = Field(0.5, gt=0, description="|dt - nominal| / nominal flagged above this")
    jitter_window: int = Field(10, ge=1, description="consecutive sample intervals jitter is judged over")
    jitter_min_count: int = Field(
        3,
        ge=1,
        description="jittered intervals within jitter_window for jitter to be a defect: an isolated late or "
        "dropped message is not (sync holds the last sample; longer ones are gaps)",
    )
    jitter_chance: float = Field(
        0.01,
        ge=0,
        description="sustained jitter must also be more than the stream's own background of irregular "
        "intervals explains: a window count its background reaches in fewer than this many windows per stream, "
        "by chance (a bus delivering a message late every so often is judged against itself); 0: the count "
        "alone (jitter_min_count)",
    )
    gap_factor: float = Field(
        3.0,
        gt=1,
        description="dt above gap_factor x nominal is a gap, when it is also longer than the stream's max age "
        "in sync (max_age_s, default stale_max_age_s): one dropped message of a fast stream is bridged",
    )
    stale_max_age_s: float = Field(0.2, gt=0, description="default max age of an as-of sample in sync")
    # Tier 3, stationary
    stationary_window_s: float = Field(0.5, gt=0)
    stationary_eef_eps_m: float = Field(
        0.002, gt=0, description="EEF displacement over the window below this is still"
    )
    stationary_joint_eps_rad: float = Field(0.005, gt=0)
    stationary_base_eps_m: float = Field(0.002, gt=0)
    stationary_gripper_eps: float = Field(
        0.05, gt=0, description="gripper opening change (fraction of its range) that counts as motion"
    )
    stationary_max_fraction: float = Field(
        0.8, gt=0, le=1, description="reject when more frames than this are still"
    )
    min_total_displacement_m: float = Field(0.02, gt=0, description="reject when EEF and base barely move")
