"""Canonicalisation: a synced episode becomes 80-D state and action, with masks, driven only by the contract.

Per field: units to SI; orientations projected onto SO(3) and written as the canonical 6-D form; poses
chained from their parent frame into the canonical frame and moved from the recorded link to the TCP; EEF
from pinocchio FK where the contract asks; grippers normalised to 0 = closed, 1 = open; base twist in the
base frame; base pose kept absolute here and re-based on the first retained frame by `rebase`. Actions get
their temporal semantics (delay, next state) and deltas become absolute targets. The action mask follows
the control mode: only the supervised representation is kept.

Nothing is filled: a frame whose inputs were invalid in sync is marked in `defect` with the field that
caused it, and its values are NaN.

Each field kind of the contract has one handler (`CANON_HANDLERS`) and its slots (`FIELD_SLOTS`); a kind
without them is refused by name, never skipped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from dataengine.contract import LoadedContract
from dataengine.contract.model import (
    BasePoseField,
    BaseVelocityField,
    Contract,
    FkPoseField,
    GripperField,
    JointsField,
    PoseField,
    ScalarField,
    Transform,
)
from dataengine.core import rotations, se3
from dataengine.core.gripper import normalize_gripper, pick_encoding
from dataengine.core.kinematics import KinematicModel, resolve_urdf
from dataengine.core.layout import Layout, canonical_layout
from dataengine.core.temporal import apply_delay, delay_to_steps
from dataengine.core.units import get_unit
from dataengine.episode.episode_sync import SyncedEpisode

JOINT_TARGETS = ("joints", "hand", "torso", "head", "lift")


@dataclass
class CanonicalEpisode:
    episode_id: str
    grid_ns: np.ndarray
    state: np.ndarray  # (T, 80), NaN where a mapped input is invalid
    action: np.ndarray  # (T, 80)
    state_mask: np.ndarray  # (80,) bool: slots the contract fills in the state
    action_mask: np.ndarray  # (80,) bool: slots that supervise the action (control mode)
    defect: np.ndarray  # (T,) bool: some mapped input invalid at this frame
    field_invalid: dict[str, np.ndarray] = field(default_factory=dict)  # field -> (T,) bool
    recorded_eef: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> (T, 4, 4) from a pose stream
    fk_eef: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> (T, 4, 4) FK of the state joints
    rotation_error: dict[str, np.ndarray] = field(default_factory=dict)  # field -> (T,) before projection
    gripper_out_of_range: dict[str, np.ndarray] = field(default_factory=dict)
    gripper_raw_range: dict[str, tuple[float, float]] = field(default_factory=dict)  # field -> raw min, max
    # gripper field with alternatives -> (the encoding read: 0 the field's own, k its k-th alternative, None
    # when the episode cannot be told; which encodings fit; the fraction of each range the values span)
    gripper_encoding: dict[str, tuple[int | None, list[bool], list[float]]] = field(default_factory=dict)
    base_pose_absolute: np.ndarray | None = None  # (T, 3) x, y, yaw (unwrapped) in the odometry frame
    base_tilt: np.ndarray | None = None  # (T,) angle of the base's z axis from vertical, rad
    joint_velocity: dict[str, np.ndarray] = field(default_factory=dict)  # joints field -> (T, w) SI rates
    # canonical slot -> (URDF joint, lower, upper, field) for mapped joints with position limits
    joint_limits: dict[int, tuple[str, float, float, str]] = field(default_factory=dict)
    # delta pose action field -> (T, 8): each command's |translation| (m), rotation angle (rad), translation
    # (3, canonical frame) and rotation's sin(angle) x axis (3, canonical frame), before its delay, NaN where
    # invalid; Tier 1 compares them with the state's own steps, in size and in direction
    pose_delta: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return len(self.grid_ns)


# --- frames ----------------------------------------------------------------------------------------------


def transform_matrix(t: Transform) -> np.ndarray:
    rot = np.eye(3)
    if t.rotation is not None:
        rot = rotations.to_matrix(np.array([t.rotation.value]), t.rotation.rotation.to_convention())[0]
    return se3.make(rot, np.asarray(t.xyz, dtype=np.float64) * get_unit(t.unit).scale)


def frame_to_canonical(c: Contract, name: str) -> np.ndarray:
    """T_canonical_name: the static chain from a declared frame to the canonical frame."""
    frames = {f.name: f for f in c.frames}
    out = np.eye(4)
    seen = set()
    while name != c.canonical_frame:
        if name in seen or name not in frames:
            raise ValueError(f"frame {name!r} does not lead to {c.canonical_frame!r}")
        seen.add(name)
        out = transform_matrix(frames[name].transform) @ out
        name = frames[name].parent
    return out


@lru_cache(maxsize=8)
def _kinematics(urdf: Path) -> KinematicModel:
    return KinematicModel(urdf)


# --- the canonicaliser -------------------------------------------------------------------------------------


def _si(values: np.ndarray, unit: str, scale: float = 1.0) -> np.ndarray:
    return values * (get_unit(unit).scale * scale)


def joint_slots(layout: Layout, f) -> slice:
    seg = layout.segment(f.target)
    return slice(seg.start + f.offset, seg.start + f.offset + f.width)


def _pose_slots(layout: Layout, target: str) -> tuple[slice, slice]:
    arm = target.split(".")[0]
    return layout.slice(f"{arm}.eef_pos"), layout.slice(f"{arm}.eef_rot6d")


def _write_pose(arr: np.ndarray, layout: Layout, target: str, t: np.ndarray) -> None:
    ps, rs = _pose_slots(layout, target)
    arr[:, ps] = t[:, :3, 3]
    arr[:, rs] = rotations.matrix_to_rot6d(t[:, :3, :3])


def _yaw(r: np.ndarray) -> np.ndarray:
    return np.arctan2(r[:, 1, 0], r[:, 0, 0])


@dataclass
class _Canon:
    """One episode being canonicalised: what every field handler reads and writes."""

    lc: LoadedContract
    se: SyncedEpisode
    lay: Layout
    ce: CanonicalEpisode
    pose_state: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> (T, 4, 4) state EEF pose
    joint_state: dict[str, np.ndarray] = field(default_factory=dict)  # joints field -> (T, w) SI

    @property
    def c(self) -> Contract:
        return self.lc.contract

    @property
    def T(self) -> int:
        return len(self.se.grid_ns)

    @property
    def hz(self) -> float:
        return self.c.source.control_hz

    def synced(self, key: str) -> tuple[np.ndarray | None, np.ndarray]:
        s = self.se.values.get(key)
        if s is None:  # reader reported it missing: every frame invalid
            return None, np.zeros(self.T, dtype=bool)
        return s.values, s.valid.copy()

    def mark(self, f_name: str, ok: np.ndarray) -> None:
        bad = ~ok
        inv = self.ce.field_invalid
        inv[f_name] = inv.get(f_name, np.zeros(self.T, dtype=bool)) | bad


def canonicalize(lc: LoadedContract, se: SyncedEpisode, layout: Layout | None = None) -> CanonicalEpisode:
    c = lc.contract
    lay = layout or canonical_layout()
    T = len(se.grid_ns)
    ce = CanonicalEpisode(
        se.episode_id,
        se.grid_ns,
        np.zeros((T, lay.dims)),
        np.zeros((T, lay.dims)),
        np.zeros(lay.dims, dtype=bool),
        np.zeros(lay.dims, dtype=bool),
        np.zeros(T, dtype=bool),
    )
    cx = _Canon(lc, se, lay, ce)
    # state first: actions may be deltas on it
    for f in c.fields_by_role("state"):
        canon_handler(f)(cx, f, ce.state, ce.state_mask)
    ce.joint_limits = _joint_limits(lc, c, lay)
    # FK poses and the FK cross-check need the state joints in SI
    _fk_fields(cx)
    _fk_cross_check(cx)
    if c.control.action_source == "next_state":
        _actions_from_next_state(cx)
    else:
        _actions_from_streams(cx)
    _apply_defects(ce)
    return ce


def _fk_fields(cx: _Canon) -> None:
    """Poses the source does not record: FK of the state joints, into the state or the action."""
    ce, lay = cx.ce, cx.lay
    for f in cx.c.fields:
        if not isinstance(f, FkPoseField):
            continue
        src = cx.joint_state.get(f.joints)
        if src is None:
            continue
        is_state = f.role == "state"
        t = _fk_pose(cx.lc, cx.c, f.joints, src, f.link, f.parent, f.tcp, cx.joint_state)
        ok = np.isfinite(t).all(axis=(1, 2))
        _write_pose(ce.state if is_state else ce.action, lay, f.target, t)
        ps, rs = _pose_slots(lay, f.target)
        (ce.state_mask if is_state else ce.action_mask)[np.r_[ps, rs]] = True
        cx.mark(f.name, ok)
        if is_state:
            cx.pose_state[f.target.split(".")[0]] = t


def _fk_cross_check(cx: _Canon) -> None:
    """FK of the state joints at each recorded pose's link, for Tier 1 to compare with the recording."""
    c = cx.c
    for f in c.fields_by_role("state"):
        if not (isinstance(f, PoseField) and f.frame.link):
            continue
        arm = f.target.split(".")[0]
        jf = next(
            (
                j
                for j in c.fields_by_role("state")
                if isinstance(j, JointsField) and j.target == f"{arm}.joints"
            ),
            None,
        )
        if jf is not None and jf.name in cx.joint_state:
            cx.ce.fk_eef[arm] = _fk_pose(
                cx.lc,
                c,
                jf.name,
                cx.joint_state[jf.name],
                f.frame.link,
                jf.urdf_parent or c.canonical_frame,
                f.frame.tcp,
                cx.joint_state,
            )


def _actions_from_next_state(cx: _Canon) -> None:
    ce = cx.ce
    keep = _supervised_slots(cx.lay, cx.c, ce.state_mask)
    shifted, ok = apply_delay(ce.state, -1)
    ce.action[:, keep] = shifted[:, keep]
    ce.action_mask[keep] = True
    # the frame before an invalid one has no valid next state to act towards
    ok &= np.isfinite(shifted[:, keep]).all(axis=1)
    ce.field_invalid["action<-next_state"] = ~ok


def _actions_from_streams(cx: _Canon) -> None:
    ce = cx.ce
    for f in cx.c.fields_by_role("action"):
        canon_handler(f)(cx, f, ce.action, ce.action_mask)
    drop = _unsupervised_slots(cx.lay, cx.c)
    ce.action_mask[drop] = False
    ce.action[:, drop] = 0.0


def _apply_defects(ce: CanonicalEpisode) -> None:
    """Any mapped input invalid makes the frame a defect; its values are NaN, never filled."""
    for bad in ce.field_invalid.values():
        ce.defect |= bad
    ce.state[:, ~ce.state_mask] = 0.0
    ce.action[:, ~ce.action_mask] = 0.0
    ce.state[ce.defect] = np.where(ce.state_mask, np.nan, 0.0)
    ce.action[ce.defect] = np.where(ce.action_mask, np.nan, 0.0)


def profile_masks(c: Contract, layout: Layout | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The (state, action) slot masks the contract defines: the same for every episode of the source,
    whatever its data (canonicalize sets exactly these; a test holds them equal)."""
    lay = layout or canonical_layout()
    smask = np.zeros(lay.dims, dtype=bool)
    amask = np.zeros(lay.dims, dtype=bool)
    for f in c.fields:
        if f.role == "state":
            for sl in field_slots(lay, f):
                smask[sl] = True
    if c.control.action_source == "next_state":
        amask = _supervised_slots(lay, c, smask)
    else:
        for f in c.fields:
            if f.role == "action":
                for sl in field_slots(lay, f):
                    amask[sl] = True
        amask[_unsupervised_slots(lay, c)] = False
    return smask, amask


def _supervised_slots(lay: Layout, c: Contract, smask: np.ndarray) -> np.ndarray:
    keep = smask.copy()
    keep[_unsupervised_slots(lay, c)] = False
    return keep


def _unsupervised_slots(lay: Layout, c: Contract) -> np.ndarray:
    """Slots of the representation the control mode does not supervise (joint vs EEF)."""
    drop = np.zeros(lay.dims, dtype=bool)
    if c.control.supervision == "joint":
        for arm in ("left", "right"):
            drop[lay.slice(f"{arm}.eef_pos")] = True
            drop[lay.slice(f"{arm}.eef_rot6d")] = True
    else:
        for arm in ("left", "right"):
            drop[lay.slice(f"{arm}.joints")] = True
            drop[lay.slice(f"{arm}.hand")] = True
    return drop


def _urdf_names(f) -> list[str]:
    return list(f.urdf_joints or f.select.names or [])


def _fk_pose(
    lc, c: Contract, joints_field: str, q_si: np.ndarray, link: str, parent: str, tcp, joint_state: dict
) -> np.ndarray:
    """FK of `link` from the joints field, and from every other state joints field's joints on the same
    chain (an arm on a torso moves with the torso: holding it at 0 puts the TCP elsewhere)."""
    km = _kinematics(resolve_urdf(c.source.robot.urdf, lc.base_dir))
    names, cols = _urdf_names(c.field(joints_field)), [q_si]
    chain = set(km.chain_joints(link))
    for f in c.fields_by_role("state"):
        if not isinstance(f, JointsField) or f.name == joints_field or f.name not in joint_state:
            continue
        for k, name in enumerate(_urdf_names(f)):
            if name in chain and name not in names:
                names.append(name)
                cols.append(joint_state[f.name][:, k : k + 1])
    q_si = np.concatenate(cols, axis=1)
    ok = np.isfinite(q_si).all(axis=1)
    out = np.full((len(q_si), 4, 4), np.nan)
    if ok.any():
        t = km.fk_frame(names, q_si[ok], link)
        base = frame_to_canonical(c, parent)
        tt = base @ t
        if tcp is not None:
            tt = tt @ transform_matrix(tcp)
        out[ok] = tt
    return out


def fk_notes(lc: LoadedContract) -> list[str]:
    """One line per FK link whose chain has movable joints no field maps: FK holds them at 0, which is
    right only if they never move. Said once per plan, not per episode."""
    c = lc.contract
    if not c.source.robot.urdf:
        return []
    mapped = {n for f in c.fields_by_role("state") if isinstance(f, JointsField) for n in _urdf_names(f)}
    links = [(f.name, f.link) for f in c.fields if isinstance(f, FkPoseField)]
    links += [
        (f.name, f.frame.link) for f in c.fields_by_role("state") if isinstance(f, PoseField) and f.frame.link
    ]
    if not links:
        return []
    km = _kinematics(resolve_urdf(c.source.robot.urdf, lc.base_dir))
    mimic = km.mimic_joints
    out = []
    for field_name, link in links:
        held = [
            j for j in km.chain_joints(link) if j not in mapped and not (j in mimic and mimic[j][0] in mapped)
        ]
        if held:
            out.append(
                f"{field_name}: FK of {link} has {', '.join(held)} held at 0 (on its chain, mapped by no field): "
                "map them, or the pose is right only while they stay at 0"
            )
    return out


def _joint_limits(lc, c: Contract, lay: Layout) -> dict[int, tuple[str, float, float, str]]:
    """URDF position limits of the joints the state fields map by URDF name (continuous joints have none)."""
    if not c.source.robot.urdf:
        return {}
    out = {}
    for f in c.fields_by_role("state"):
        if not isinstance(f, JointsField):
            continue
        names = f.urdf_joints or f.select.names
        if not names:
            continue
        km = _kinematics(resolve_urdf(c.source.robot.urdf, lc.base_dir))
        limits = km.position_limits(list(names))
        sl = joint_slots(lay, f)
        for k, name in enumerate(names):
            if name in limits:
                out[sl.start + k] = (name, *limits[name], f.name)
    return out


def _action_shift(f, hz: float, values: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = f.action
    steps = delay_to_steps(hz, a.delay_steps, a.delay_s)
    if steps == 0:
        return values, ok
    shifted, valid = apply_delay(values.reshape(len(values), -1), steps)
    okd, _ = apply_delay(ok[:, None].astype(np.float64), steps)
    return shifted.reshape((len(values),) + values.shape[1:]), valid & (np.nan_to_num(okd[:, 0]) > 0.5)


# --- one handler per field kind ----------------------------------------------------------------------------
# Each reads the field's synced inputs, writes its slots of `arr` (the state or the action), sets them in
# `mask` and marks the frames whose inputs were invalid. A missing input still claims its slots: the mask is
# the contract's, not the data's.


def _missing(cx: _Canon, f, ok: np.ndarray, mask: np.ndarray, *slots: slice) -> None:
    for sl in slots:
        mask[sl] = True
    cx.mark(f.name, ok)


def _write_segment(cx: _Canon, f, si: np.ndarray, ok: np.ndarray, arr: np.ndarray, mask: np.ndarray) -> None:
    """Joint-like SI values (joints, scalars) into their segment; an action gets its temporal semantics."""
    sl = joint_slots(cx.lay, f)
    if f.role == "action":
        si, ok = _action_shift(f, cx.hz, si, ok)
        current = cx.ce.state[:, sl]
        if f.action.type == "delta":
            si = _delta_on(si, current, f.action.delta_reference)
        elif f.action.type == "velocity":
            si = current + si / cx.hz  # a velocity command: the position it reaches in one step
    arr[:, sl] = si
    mask[sl] = True
    cx.mark(f.name, ok & np.isfinite(si).all(axis=1))


def _canon_joints(cx: _Canon, f: JointsField, arr: np.ndarray, mask: np.ndarray) -> None:
    v, ok = cx.synced(f.name)
    if v is None:
        _missing(cx, f, ok, mask, joint_slots(cx.lay, f))
        return
    if f.calibration is not None:  # normalised units or counts
        v = f.calibration.apply(v)
    si = _si(v, f.unit)
    if f.role == "state":
        _keep_joint_state(cx, f, si, ok)
    _write_segment(cx, f, si, ok, arr, mask)


def _keep_joint_state(cx: _Canon, f: JointsField, si: np.ndarray, ok: np.ndarray) -> None:
    """The state joints in SI, for FK and deltas; their recorded rates, checked in Tier 1 (no slot)."""
    cx.joint_state[f.name] = np.where(ok[:, None], si, np.nan)
    if f.velocity is None:
        return
    vel, vok = cx.synced(f"{f.name}.velocity")
    if vel is not None and vel.shape == si.shape:
        cx.ce.joint_velocity[f.name] = np.where(vok[:, None], _si(vel, f.velocity.unit), np.nan)


def _canon_scalar(cx: _Canon, f: ScalarField, arr: np.ndarray, mask: np.ndarray) -> None:
    v, ok = cx.synced(f.name)
    if v is None:
        _missing(cx, f, ok, mask, joint_slots(cx.lay, f))
        return
    _write_segment(cx, f, _si(v, f.unit), ok, arr, mask)


def _gripper_encoding(cx: _Canon, f: GripperField, raw: np.ndarray) -> tuple[str, float, float]:
    """(unit, closed, open) this episode's gripper values are in: the field's own, or for a key whose
    encoding changes between episodes the alternative its values fit and span best (recorded)."""
    own = (f.unit, f.closed, f.open)
    if not f.alternatives:
        return own
    encodings = [own] + [(a.unit, a.closed, a.open) for a in f.alternatives]
    k, fits, cover = pick_encoding(
        raw, [(c, o) for _, c, o in encodings], f.tolerance, cx.c.tiers.gripper_encoding_min_coverage
    )
    cx.ce.gripper_encoding[f.name] = (k, fits, cover)
    return encodings[k] if k is not None else own


def _canon_gripper(cx: _Canon, f: GripperField, arr: np.ndarray, mask: np.ndarray) -> None:
    v, ok = cx.synced(f.name)
    sl = cx.lay.slice(f.target)
    if v is None:
        _missing(cx, f, ok, mask, sl)
        return
    unit, closed, open_ = _gripper_encoding(cx, f, np.where(ok, v[:, 0], np.nan))
    scale = get_unit(unit).scale
    frac, oor = normalize_gripper(_si(v[:, 0], unit), closed * scale, open_ * scale, f.tolerance)
    told = cx.ce.gripper_encoding.get(f.name)
    if told is not None and told[0] is None and sum(told[1]) > 1:
        oor[:] = False  # fits several encodings but cannot be told: masked (t1_gripper_encoding), not cut
    if f.role == "action":
        frac2, ok = _action_shift(f, cx.hz, frac[:, None], ok)
        frac = frac2[:, 0]
    cx.ce.gripper_out_of_range[f.name] = oor & ok
    raw = np.where(ok, v[:, 0], np.nan)
    if np.isfinite(raw).any():
        cx.ce.gripper_raw_range[f.name] = (float(np.nanmin(raw)), float(np.nanmax(raw)))
    mask[sl] = True
    arr[:, sl] = frac[:, None]
    cx.mark(f.name, ok & np.isfinite(frac))


def _canon_pose(cx: _Canon, f: PoseField, arr: np.ndarray, mask: np.ndarray) -> None:
    pos, ok_p = cx.synced(f"{f.name}.position")
    rot, ok_r = cx.synced(f"{f.name}.orientation")
    ps, rs = _pose_slots(cx.lay, f.target)
    if pos is None or rot is None:
        _missing(cx, f, ok_p & ok_r, mask, ps, rs)
        return
    mask[ps] = True
    mask[rs] = True
    ok = ok_p & ok_r
    p = _si(pos, f.position.unit, f.position.scale)
    r = _projected_rotation(cx, f, rot, ok)
    parent = frame_to_canonical(cx.c, f.frame.parent)
    arm = f.target.split(".")[0]
    is_action = f.role == "action"
    if is_action and f.action.type == "delta":
        cur = cx.pose_state.get(arm)
        if cur is None:  # no state pose to add the displacement to
            cx.mark(f.name, np.zeros(cx.T, dtype=bool))
            return
        t = _delta_pose_target(cx, f, cur, parent, p, r, ok)
        t, ok = _action_shift(f, cx.hz, t, ok)
    else:
        t = parent @ se3.make(r, p)
        if f.frame.tcp is not None:
            t = t @ transform_matrix(f.frame.tcp)
        if is_action:
            t, ok = _action_shift(f, cx.hz, t, ok)
    ok &= np.isfinite(t).all(axis=(1, 2))
    _write_pose(arr, cx.lay, f.target, np.where(ok[:, None, None], t, np.nan))
    cx.mark(f.name, ok)
    if not is_action:
        cx.pose_state[arm] = t
        cx.ce.recorded_eef[arm] = np.where(ok[:, None, None], t, np.nan)


def _projected_rotation(cx: _Canon, f: PoseField, rot: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """The recorded rotations projected onto SO(3); how far off they were is kept for Tier 1."""
    err, det = rotations.orthonormality_error(np.nan_to_num(rot))
    cx.ce.rotation_error[f.name] = np.where(ok, np.maximum(err, det), 0.0)
    # invalid frames get the identity added so that their projection stays defined
    return rotations.project_to_so3(
        np.nan_to_num(rot, nan=0.0) + np.where(ok, 0.0, 1.0)[:, None, None] * np.eye(3)
    )


def _delta_pose_target(
    cx: _Canon,
    f: PoseField,
    cur: np.ndarray,
    parent: np.ndarray,
    p: np.ndarray,
    r: np.ndarray,
    ok: np.ndarray,
) -> np.ndarray:
    """A delta is a displacement: rotated into the canonical frame, then added to the state pose `cur`."""
    world = f.action.rotation_delta_frame == "world"
    dp = p @ parent[:3, :3].T
    dr = parent[:3, :3] @ r @ parent[:3, :3].T if world else r
    # the turn's direction in the canonical frame: a body-frame delta R d turns about R's view of d's axis
    axis = rotations.axis_sine(dr)
    if not world:
        axis = np.einsum("tij,tj->ti", cur[:, :3, :3], axis)
    mag = np.c_[np.linalg.norm(dp, axis=1), rotations.rotation_angle(dr), dp, axis]
    cx.ce.pose_delta[f.name] = np.where(ok[:, None], mag, np.nan)
    t = np.empty_like(cur)
    t[:] = cur
    t[:, :3, 3] = cur[:, :3, 3] + dp
    t[:, :3, :3] = rotations.apply_delta(cur[:, :3, :3], dr, f.action.rotation_delta_frame)
    return t


def _canon_fk_pose(cx: _Canon, f: FkPoseField, arr: np.ndarray, mask: np.ndarray) -> None:
    """Nothing yet: FK needs every state joints field, so `_fk_fields` runs it after them."""


def _canon_base_velocity(cx: _Canon, f: BaseVelocityField, arr: np.ndarray, mask: np.ndarray) -> None:
    lin, ok_l = cx.synced(f"{f.name}.linear")
    ang, ok_a = cx.synced(f"{f.name}.angular")
    sl = cx.lay.slice("body.base_vel")
    if lin is None or ang is None:
        _missing(cx, f, ok_l & ok_a, mask, sl)
        return
    mask[sl] = True
    ok = ok_l & ok_a
    # one linear value: a differential base's forward speed, whose sideways speed is 0 by construction
    xy = lin[:, :2] if lin.shape[1] >= 2 else np.c_[lin[:, :1], np.zeros(len(lin))]
    v = np.c_[_si(xy, f.linear.unit, f.linear.scale), _si(ang[:, -1:], f.angular.unit, f.angular.scale)]
    if f.frame == "odom":
        v, yaw_ok = _odom_twist_in_base(cx, f, v)
        ok &= yaw_ok
    if f.role == "action":
        v, ok = _action_shift(f, cx.hz, v, ok)
    arr[:, sl] = v
    cx.mark(f.name, ok & np.isfinite(v).all(axis=1))


def _odom_twist_in_base(cx: _Canon, f: BaseVelocityField, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An odometry-frame twist rotated into the base frame by the base pose field's yaw (and its validity)."""
    rot, yaw_ok = cx.synced(f"{f.base_pose}.orientation")
    yaw = _yaw(np.nan_to_num(rot)) if rot is not None else np.zeros(cx.T)
    cy, sy = np.cos(yaw), np.sin(yaw)
    return np.c_[cy * v[:, 0] + sy * v[:, 1], -sy * v[:, 0] + cy * v[:, 1], v[:, 2]], yaw_ok


def _canon_base_pose(cx: _Canon, f: BasePoseField, arr: np.ndarray, mask: np.ndarray) -> None:
    pos, ok_p = cx.synced(f"{f.name}.position")
    rot, ok_r = cx.synced(f"{f.name}.orientation")
    sl = cx.lay.slice("body.base_pose")
    if pos is None or rot is None:
        _missing(cx, f, ok_p & ok_r, mask, sl)
        return
    mask[sl] = True
    ok = ok_p & ok_r
    xy = _si(pos[:, :2], f.position.unit, f.position.scale)
    yaw = np.where(ok, _yaw(np.nan_to_num(rot)), np.nan)
    is_action = f.role == "action"
    if not is_action:
        cx.ce.base_tilt = np.where(ok, np.arccos(np.clip(np.nan_to_num(rot)[:, 2, 2], -1.0, 1.0)), np.nan)
    absolute = np.c_[xy, rotations.unwrap_angle(yaw)]
    if is_action:
        absolute, ok = _action_shift(f, cx.hz, absolute, ok)
    else:
        cx.ce.base_pose_absolute = np.where(ok[:, None], absolute, np.nan)
    arr[:, sl] = absolute  # absolute until `rebase` makes it relative to the first retained frame
    cx.mark(f.name, ok & np.isfinite(absolute).all(axis=1))


FieldHandler = Callable[[_Canon, Any, np.ndarray, np.ndarray], None]

# field class -> its handler; every kind of the contract's FieldSpec has one (a test holds them equal)
CANON_HANDLERS: dict[type, FieldHandler] = {
    JointsField: _canon_joints,
    ScalarField: _canon_scalar,
    GripperField: _canon_gripper,
    PoseField: _canon_pose,
    FkPoseField: _canon_fk_pose,
    BaseVelocityField: _canon_base_velocity,
    BasePoseField: _canon_base_pose,
}

# field class -> the canonical slots it fills, for `profile_masks`
FIELD_SLOTS: dict[type, Callable[[Layout, Any], list[slice]]] = {
    JointsField: lambda lay, f: [joint_slots(lay, f)],
    ScalarField: lambda lay, f: [joint_slots(lay, f)],
    PoseField: lambda lay, f: list(_pose_slots(lay, f.target)),
    FkPoseField: lambda lay, f: list(_pose_slots(lay, f.target)),
    GripperField: lambda lay, f: [lay.slice(f.target)],
    BaseVelocityField: lambda lay, f: [lay.slice("body.base_vel")],
    BasePoseField: lambda lay, f: [lay.slice("body.base_pose")],
}


def _for_kind(table: dict[type, Any], f) -> Any:
    """The entry for the field's class or, like isinstance, the nearest base class that has one."""
    return next((table[k] for k in type(f).__mro__ if k in table), None)


def canon_handler(f) -> FieldHandler:
    handler = _for_kind(CANON_HANDLERS, f)
    if handler is None:
        raise TypeError(
            f"field {getattr(f, 'name', '?')!r}: no canonicalisation handler for its kind "
            f"{getattr(f, 'kind', '?')!r} ({type(f).__name__}); add one to CANON_HANDLERS"
        )
    return handler


def field_slots(lay: Layout, f) -> list[slice]:
    slots = _for_kind(FIELD_SLOTS, f)
    if slots is None:
        raise TypeError(f"no slots for field kind {type(f).__name__}")
    return slots(lay, f)


def _delta_on(delta: np.ndarray, current: np.ndarray, reference: str) -> np.ndarray:
    if reference == "state":
        return current + delta
    # previous_action: targets accumulate from the first state
    return current[:1] + np.cumsum(delta, axis=0)


def rebase(
    values: np.ndarray, start: int, layout: Layout | None = None, reference: np.ndarray | None = None
) -> np.ndarray:
    """Base pose slots relative to frame `start`: position rotated into that frame's heading, yaw offset.

    `reference` is the (x, y, yaw) to re-base on (default: the state's own row `start`), so that state and
    action share one reference.
    """
    lay = layout or canonical_layout()
    sl = lay.slice("body.base_pose")
    out = values.copy()
    ref = values[start, sl] if reference is None else reference
    x0, y0, yaw0 = ref
    c, s = np.cos(yaw0), np.sin(yaw0)
    dx, dy = values[:, sl][:, 0] - x0, values[:, sl][:, 1] - y0
    out[:, sl.start] = c * dx + s * dy
    out[:, sl.start + 1] = -s * dx + c * dy
    out[:, sl.start + 2] = values[:, sl][:, 2] - yaw0
    return out
