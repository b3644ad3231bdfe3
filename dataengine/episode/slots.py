"""Which contract field fills each canonical slot, from which stream, and what the user called the entry:
detector messages name `q_cmd_a[joint2]`, the thing a contract writer can find in their file, beside the
canonical slot (`right.joints.1`)."""

from __future__ import annotations

from dataclasses import dataclass

from dataengine.contract.model import Contract, FkPoseField, GripperField, JointsField, PoseField, ScalarField
from dataengine.core.layout import Layout


@dataclass(frozen=True)
class SlotSource:
    field: str  # the contract field's name
    entry: str  # the entry inside it: a joint name, an index, x/y/z
    stream: str  # the stream it is read from (fk_pose: its joints' stream)
    slot: str  # canonical slot name

    @property
    def label(self) -> str:
        return f"{self.field}[{self.entry}] ({self.slot})"


def _entries(f) -> list[str]:
    if f.select is None:
        return ["0"]
    if f.select.names is not None:
        return list(f.select.names)
    return [str(i) for i in f.select.indices or []]


def slot_sources(c: Contract, lay: Layout, role: str) -> dict[int, SlotSource]:
    """Slot -> the field of `role` that fills it. Actions read from the state (action_source: next_state)
    are not listed: their slots belong to the state."""
    names = lay.slot_names()
    out: dict[int, SlotSource] = {}
    for f in c.fields_by_role(role):
        if isinstance(f, JointsField | ScalarField):
            seg = lay.segment(f.target)
            first = seg.start + f.offset
            labels = (f.urdf_joints if isinstance(f, JointsField) and f.urdf_joints else None) or _entries(f)
            for k, entry in enumerate(labels[: f.width]):
                out[first + k] = SlotSource(f.name, entry, f.stream, names[first + k])
        elif isinstance(f, PoseField | FkPoseField):
            arm = f.target.split(".")[0]
            stream = f.stream if isinstance(f, PoseField) else _joints_stream(c, f.joints)
            sl = lay.slice(f"{arm}.eef_pos")
            for k, axis in enumerate("xyz"):
                out[sl.start + k] = SlotSource(f.name, axis, stream, names[sl.start + k])
        elif isinstance(f, GripperField):
            sl = lay.slice(f.target)
            out[sl.start] = SlotSource(f.name, "opening", f.stream, names[sl.start])
    return out


def _joints_stream(c: Contract, name: str) -> str:
    try:
        return c.field(name).stream
    except KeyError:
        return name


def label(sources: dict[int, SlotSource], d: int, names: list[str]) -> str:
    """`field[entry] (slot)` where a field fills slot d, else the slot's name."""
    s = sources.get(d)
    return s.label if s is not None else names[d]
