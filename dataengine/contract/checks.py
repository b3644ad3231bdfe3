"""Semantic checks of a contract: what the schema alone cannot see.

Each check yields `(loc, message)` with `loc` a path into the YAML document, so the loader can report
`FILE:LINE: field.path: message`. They need the canonical layout, the unit table and, when the contract
names one, the URDF.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Iterator
from pathlib import Path

from dataengine.base.errors import KinematicsError, UnitError
from dataengine.contract.model import (
    BasePoseField,
    BaseVelocityField,
    Contract,
    FkPoseField,
    GripperField,
    JointsField,
    PoseField,
    ScalarField,
)
from dataengine.contract.reads import value_reads
from dataengine.core.kinematics import URDFInfo, inspect_urdf, resolve_urdf
from dataengine.core.layout import Layout
from dataengine.core.units import KIND_DIMENSIONS, check_dimension, get_unit

Loc = tuple
Finding = tuple[Loc, str]

JOINT_KINDS = {"joints", "hand", "torso", "head", "lift"}
SCALAR_KINDS = {"lift", "aux", "torso", "head"}
ACTION_TYPES = {
    "joints": {"joint_target", "delta", "velocity"},
    "pose": {"pose_target", "delta"},
    "fk_pose": {"pose_target"},
    "gripper": {"joint_target", "pose_target"},
    "base_velocity": {"velocity"},
    "base_pose": {"pose_target", "delta"},
    "scalar": {"joint_target", "pose_target", "delta", "velocity"},
}
SPLITS_BY_FORMAT = {
    "ros1": {"per_file", "topic", "marker"},
    "ros2-sqlite3": {"per_file", "topic", "marker"},
    "ros2-mcap": {"per_file", "topic", "marker"},
    "mcap": {"per_file", "topic", "marker"},
    "hdf5": {"per_file", "per_group"},
    "lerobot": {"per_group"},
    "zarr": {"per_group"},
    "rlds": {"per_group"},  # one record, one episode
    "lance": {"per_group"},  # a table's episodes, from its LeRobot metadata
}


def registered_hooks() -> set[str]:
    return {ep.name for ep in importlib.metadata.entry_points(group="dataengine.hooks")}


def _unit(loc: Loc, unit: str, allowed) -> Iterator[Finding]:
    try:
        check_dimension(unit, allowed)
    except UnitError as e:
        yield loc, str(e)


def field_slots(f, layout: Layout) -> list[int]:
    """Canonical dims a field fills (empty when its target is invalid; that is reported elsewhere)."""
    if isinstance(f, (JointsField, ScalarField)):
        if not layout.has(f.target):
            return []
        s = layout.segment(f.target)
        return list(range(s.start + f.offset, min(s.start + f.offset + f.width, s.stop)))
    if isinstance(f, (PoseField, FkPoseField)):
        arm = f.target.split(".")[0]
        return list(layout.segment(f"{arm}.eef_pos").indices) + list(
            layout.segment(f"{arm}.eef_rot6d").indices
        )
    return list(layout.segment(f.target).indices)


def _segment_checks(i: int, f, layout: Layout) -> Iterator[Finding]:
    loc = ("fields", i)
    if isinstance(f, (JointsField, ScalarField)):
        kinds = JOINT_KINDS if isinstance(f, JointsField) else SCALAR_KINDS
        if not layout.has(f.target):
            yield loc + ("target",), f"unknown canonical segment {f.target!r}"
            return
        seg = layout.segment(f.target)
        if seg.kind not in kinds:
            yield (
                loc + ("target",),
                f"a {f.kind} field cannot fill {seg.name} (kind {seg.kind}); "
                f"allowed kinds: {', '.join(sorted(kinds))}",
            )
            return
        if f.offset + f.width > seg.size:
            yield (
                loc + ("select",),
                f"{f.width} values from slot {f.offset} overflow {seg.name} ({seg.size} slots)",
            )
        yield from _unit(loc + ("unit",), f.unit, KIND_DIMENSIONS[seg.kind])
        if isinstance(f, JointsField) and f.urdf_joints is not None and len(f.urdf_joints) != f.width:
            yield loc + ("urdf_joints",), f"{len(f.urdf_joints)} URDF joints for {f.width} selected values"
        if isinstance(f, JointsField) and f.velocity is not None:
            rate = {"angle": "angular_velocity", "length": "linear_velocity"}
            try:  # the rate of the positions' dimension: deg with rad/s is fine, rad with m/s is not
                allowed = {rate[get_unit(f.unit).dimension]}
            except (UnitError, KeyError):
                allowed = set(rate.values())
            yield from _unit(loc + ("velocity", "unit"), f.velocity.unit, allowed)
        if isinstance(f, ScalarField) and f.labels is not None and len(f.labels) != f.width:
            yield loc + ("labels",), f"{len(f.labels)} labels for {f.width} values"
    elif isinstance(f, PoseField):
        yield from _unit(loc + ("position", "unit"), f.position.unit, KIND_DIMENSIONS["eef_pos"])
        for key in ("indices", "names"):
            sel = getattr(f.position, key)
            if sel is not None and len(sel) != 3:
                yield loc + ("position", key), f"a position takes exactly 3 {key}"
        w = f.orientation.rotation.to_convention().width
        for key in ("indices", "names"):
            sel = getattr(f.orientation, key)
            if sel is not None and len(sel) != w:
                yield loc + ("orientation", key), f"{f.orientation.rotation.convention} takes {w} {key}"
        if f.frame.tcp is not None:
            yield from _unit(loc + ("frame", "tcp", "unit"), f.frame.tcp.unit, {"length"})
    elif isinstance(f, FkPoseField):
        if f.tcp is not None:
            yield from _unit(loc + ("tcp", "unit"), f.tcp.unit, {"length"})
    elif isinstance(f, GripperField):
        yield from _unit(loc + ("unit",), f.unit, KIND_DIMENSIONS["gripper"])
    elif isinstance(f, BaseVelocityField):
        yield from _unit(loc + ("linear", "unit"), f.linear.unit, {"linear_velocity"})
        yield from _unit(loc + ("angular", "unit"), f.angular.unit, {"angular_velocity"})
    elif isinstance(f, BasePoseField):
        yield from _unit(loc + ("position", "unit"), f.position.unit, {"length"})


def _frame_checks(c: Contract) -> Iterator[Finding]:
    known = {c.canonical_frame} | {fr.name for fr in c.frames}
    parents = {fr.name: fr.parent for fr in c.frames}
    for i, fr in enumerate(c.frames):
        if fr.parent not in known:
            yield ("frames", i, "parent"), f"unknown frame {fr.parent!r}; known: {', '.join(sorted(known))}"
            continue
        seen, cur = {fr.name}, fr.parent
        while cur != c.canonical_frame:
            if cur in seen or cur not in parents:
                yield (
                    ("frames", i, "parent"),
                    f"frame {fr.name!r} does not lead to {c.canonical_frame!r} (cycle)",
                )
                break
            seen.add(cur)
            cur = parents[cur]
        yield from _unit(("frames", i, "transform", "unit"), fr.transform.unit, {"length"})
    for i, f in enumerate(c.fields):
        parent, sub = None, ()
        if isinstance(f, PoseField):
            parent, sub = f.frame.parent, ("frame", "parent")
        elif isinstance(f, FkPoseField):
            parent, sub = f.parent, ("parent",)
        elif isinstance(f, JointsField) and f.urdf_parent is not None:
            parent, sub = f.urdf_parent, ("urdf_parent",)
        if parent is not None and parent not in known:
            yield (
                ("fields", i) + sub,
                f"unknown frame {parent!r}; declare it under `frames` or use {c.canonical_frame!r}",
            )


def _overlap_checks(c: Contract, layout: Layout) -> Iterator[Finding]:
    names = layout.slot_names()
    for role in ("state", "action"):
        owner: dict[int, str] = {}
        for i, f in enumerate(c.fields):
            if f.role != role:
                continue
            clash = sorted(d for d in field_slots(f, layout) if d in owner)
            if clash:
                other = owner[clash[0]]
                yield (
                    ("fields", i, "target"),
                    f"{role} slots {names[clash[0]]}..{names[clash[-1]]} are already "
                    f"filled by field {other!r}",
                )
            for d in field_slots(f, layout):
                owner.setdefault(d, f.name)


def _shared_value_checks(c: Contract) -> Iterator[Finding]:
    """Two fields of one role reading the same entry of one stream value: a select shifted by one into the
    neighbouring field's columns converts silently otherwise (each column looks fine on its own). Names are
    compared with names and indices with indices; a dataset's names meet indices in Tier 0 (`tiers.shared_columns`)."""
    seen: dict[tuple, str] = {}
    for r in value_reads(c):
        items = [("name", n) for n in r.names or ()] + [("index", k) for k in r.indices or ()]
        clash = [(kind, v) for kind, v in items if (r.role, r.stream, r.path, kind, v) in seen]
        if clash:
            kind, v = clash[0]
            other = seen[(r.role, r.stream, r.path, kind, v)]
            where = f"{r.stream}{'.' + r.path if r.path else ''}[{v!r}]"
            yield (
                r.loc,
                f"{where} is also read by {other!r}: two {r.role} fields reading one value is a select shifted "
                "into its neighbour's columns",
            )
        for kind, v in items:
            seen.setdefault((r.role, r.stream, r.path, kind, v), r.key)


def _control_checks(c: Contract) -> Iterator[Finding]:
    actions = c.fields_by_role("action")
    for i, f in enumerate(c.fields):
        if f.role == "action" and not isinstance(f, FkPoseField):
            allowed = ACTION_TYPES[f.kind]
            if f.action.type not in allowed:
                yield (
                    ("fields", i, "action", "type"),
                    f"a {f.kind} action cannot be {f.action.type}; allowed: {', '.join(sorted(allowed))}",
                )
    if actions and not c.fields_by_role("state"):  # sync needs a state clock; every check needs a state
        yield (
            ("fields",),
            "no field has role: state, so there is nothing to sync the commands to or to check them against; "
            "a recording of commands only (a puppet or teleop recording that republishes the measured "
            "positions) can map them as the state (role: state, no `action:`) with control.action_source: "
            "next_state",
        )
    joint_act = [f for f in actions if isinstance(f, JointsField) and f.target.endswith(".joints")]
    eef_act = [f for f in actions if isinstance(f, (PoseField, FkPoseField))]
    if c.control.action_source == "next_state":
        if actions:
            yield (
                ("control", "action_source"),
                "action_source next_state derives actions from the state; "
                f"remove the action fields ({', '.join(f.name for f in actions)})",
            )
        states = c.fields_by_role("state")
        arm = (
            [f for f in states if (isinstance(f, JointsField) and f.target.endswith(".joints"))]
            if c.control.supervision == "joint"
            else [f for f in states if isinstance(f, (PoseField, FkPoseField))]
        )
        base = [f for f in states if isinstance(f, (BaseVelocityField, BasePoseField))]
        arms_declared = any(
            isinstance(f, (JointsField, PoseField, FkPoseField, GripperField)) for f in states
        )
        if not arm and (arms_declared or not base):
            yield (
                ("control", "supervision"),
                f"supervision {c.control.supervision} with next_state needs a "
                f"{c.control.supervision} state field",
            )
    else:
        if c.control.supervision == "joint" and not joint_act:
            yield (
                ("control", "supervision"),
                "supervision joint needs at least one action joints field targeting <arm>.joints",
            )
        if c.control.supervision == "eef" and not eef_act:
            yield ("control", "supervision"), "supervision eef needs at least one action pose field"
    if c.language.source == "none" and c.tiers.require_language:
        yield (
            ("language", "source"),
            "language source none, but tiers.require_language is true "
            "(set it false to keep episodes without an instruction)",
        )
    lo, hi = c.tiers.workspace_min_m, c.tiers.workspace_max_m
    if any(a >= b for a, b in zip(lo, hi, strict=True)):
        yield ("tiers", "workspace_max_m"), "workspace_max_m must exceed workspace_min_m on every axis"
    if c.source.episodes.mode not in SPLITS_BY_FORMAT[c.source.format]:
        yield (
            ("source", "episodes", "mode"),
            f"split {c.source.episodes.mode!r} does not apply to "
            f"{c.source.format}; use {', '.join(sorted(SPLITS_BY_FORMAT[c.source.format]))}",
        )
    if c.source.hook is not None and c.source.hook not in registered_hooks():
        yield (
            ("source", "hook"),
            f"no hook named {c.source.hook!r} is registered (entry point group dataengine.hooks)",
        )


def _reference_checks(c: Contract) -> Iterator[Finding]:
    by_name = {f.name: f for f in c.fields}
    for i, f in enumerate(c.fields):
        if isinstance(f, FkPoseField):
            j = by_name.get(f.joints)
            if not isinstance(j, JointsField):
                yield ("fields", i, "joints"), f"{f.joints!r} is not a joints field of this contract"
            elif j.role != f.role or j.target.split(".")[0] != f.target.split(".")[0]:
                yield (
                    ("fields", i, "joints"),
                    f"{f.joints!r} must have role {f.role} and the same arm as {f.target}",
                )
        if isinstance(f, BaseVelocityField) and f.frame == "odom":
            b = by_name.get(f.base_pose or "")
            if not isinstance(b, BasePoseField):
                yield (
                    ("fields", i, "base_pose"),
                    "an odom-frame twist needs `base_pose`: the name of a base_pose field",
                )


def _urdf_checks(c: Contract, base_dir: Path) -> Iterator[Finding]:
    needs = [
        (i, f)
        for i, f in enumerate(c.fields)
        if isinstance(f, FkPoseField)
        or (isinstance(f, PoseField) and f.frame.link)
        or (isinstance(f, JointsField) and f.urdf_joints)
    ]
    if c.source.robot.urdf is None:
        for i, f in needs:
            yield ("fields", i, "kind"), f"field {f.name!r} uses URDF names, but source.robot.urdf is not set"
        return
    try:
        info: URDFInfo = inspect_urdf(resolve_urdf(c.source.robot.urdf, base_dir))
    except KinematicsError as e:
        yield ("source", "robot", "urdf"), str(e)
        return
    fk_joint_fields = {f.joints for f in c.fields if isinstance(f, FkPoseField)}
    # joints of an arm whose recorded pose names a URDF link are FK-checked too
    linked_arms = {
        f.target.split(".")[0]
        for f in c.fields
        if isinstance(f, PoseField) and f.frame.link and f.role == "state"
    }
    for i, f in enumerate(c.fields):
        if isinstance(f, JointsField) and f.target.endswith(".joints"):
            used = f.name in fk_joint_fields or (f.role == "state" and f.target.split(".")[0] in linked_arms)
            names = f.urdf_joints or (f.select.names if used else None)
            key = "urdf_joints" if f.urdf_joints else "select"
            for k, jn in enumerate(names or []):
                try:
                    ji = info.require_joint(jn)
                except KinematicsError as e:
                    yield ("fields", i, key) + (("names",) if key == "select" else ()) + (k,), str(e)
                    continue
                if ji.type == "fixed":
                    yield ("fields", i, key, k), f"joint {jn!r} is fixed in {info.path.name}"
            if used and names is None:
                yield ("fields", i, "select"), "FK needs joint names: give select.names or urdf_joints"
        link = f.link if isinstance(f, FkPoseField) else f.frame.link if isinstance(f, PoseField) else None
        if link:
            try:
                info.require_frame(link)
            except KinematicsError as e:
                yield ("fields", i) + (("link",) if isinstance(f, FkPoseField) else ("frame", "link")), str(e)
    # FK gives poses in the URDF root's frame; placed at the canonical frame, the root must be that frame
    fk_joints = fk_joint_fields | {
        j.name
        for j in c.fields_by_role("state")
        if isinstance(j, JointsField) and j.target.split(".")[0] in linked_arms
    }
    for f in c.fields:
        root_at = None
        if isinstance(f, FkPoseField):
            root_at = f.parent
        elif isinstance(f, JointsField) and f.name in fk_joints:
            root_at = f.urdf_parent or c.canonical_frame
        if root_at == c.canonical_frame and c.canonical_frame != info.base_link:
            where = (
                "is not a link of it"
                if c.canonical_frame not in info.links
                else f"is a link of it, but not its root {info.base_link!r}"
            )
            yield (
                ("canonical_frame",),
                f"{c.canonical_frame!r} {where}, so FK for field {f.name!r} would be expressed in the "
                f"wrong frame: set canonical_frame: {info.base_link} (the root of {info.path.name}), or "
                "declare where the root sits under `frames` and use that frame as the FK parent",
            )
            break


def _urdf_link_hints(c: Contract, base_dir: Path, found: list[Finding]) -> list[Finding]:
    """An unknown frame that is a link of the robot's URDF is most likely the canonical frame misnamed
    (a draft's default base_link for a Panda whose root is panda_link0): say so."""
    if c.source.robot.urdf is None or not any("unknown frame" in m for _, m in found):
        return found
    try:
        info: URDFInfo = inspect_urdf(resolve_urdf(c.source.robot.urdf, base_dir))
    except KinematicsError:
        return found
    out = []
    for loc, msg in found:
        name = msg.split("'")[1] if msg.startswith("unknown frame '") else None
        if name in info.links:
            msg += (
                f"; {name!r} is a link of {info.path.name} (its root is {info.base_link!r}): if the poses are "
                f"relative to the robot's base, set canonical_frame: {info.base_link}"
            )
        out.append((loc, msg))
    return out


def semantic_findings(c: Contract, layout: Layout, base_dir: Path) -> list[Finding]:
    out: list[Finding] = []
    for i, f in enumerate(c.fields):
        out.extend(_segment_checks(i, f, layout))
    out.extend(_urdf_link_hints(c, base_dir, list(_frame_checks(c))))
    out.extend(_overlap_checks(c, layout))
    out.extend(_shared_value_checks(c))
    out.extend(_reference_checks(c))
    out.extend(_control_checks(c))
    out.extend(_base_checks(c))
    out.extend(_urdf_checks(c, base_dir))
    return out


def _base_checks(c: Contract) -> Iterator[Finding]:
    """A twist with one linear value is a differential base's forward speed (vy is 0 by construction): on
    any other base the sideways speed would be invented."""
    for i, f in enumerate(c.fields):
        if not isinstance(f, BaseVelocityField):
            continue
        sel = f.linear.indices or f.linear.names
        if sel is not None and len(sel) == 1 and c.source.robot.base != "differential":
            yield (
                ("fields", i, "linear"),
                f"one linear value is a differential base's forward speed, but source.robot.base is "
                f"{c.source.robot.base!r}: select vx and vy, or set base: differential",
            )
