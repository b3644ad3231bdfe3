"""What each field of a contract reads from its source: one stream value per field or field part.

The reader requests (`dataengine.episode.sources.field_requests`) and the contract check that two fields of one
role never read the same value are both built on this list, so they cannot disagree about it.
"""

from __future__ import annotations

from dataclasses import dataclass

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


@dataclass(frozen=True)
class ValueRead:
    """`key`: the field name, or `<field>.<part>` (position, orientation, linear, angular, velocity).
    `loc`: where in the contract document the selection is written."""

    key: str
    field: str
    role: str
    stream: str
    path: str
    names: tuple[str, ...] | None
    indices: tuple[int, ...] | None
    loc: tuple


def _selection(select) -> tuple[tuple[str, ...] | None, tuple[int, ...] | None]:
    if select is None:
        return None, None
    return (tuple(select.names) if select.names else None, tuple(select.indices) if select.indices else None)


def value_reads(c: Contract) -> list[ValueRead]:
    out: list[ValueRead] = []
    for i, f in enumerate(c.fields):
        loc = ("fields", i)
        if isinstance(f, (JointsField, ScalarField, GripperField)):
            names, idx = _selection(f.select)
            out.append(ValueRead(f.name, f.name, f.role, f.stream, f.path, names, idx, loc + ("select",)))
            v = getattr(f, "velocity", None)
            if v is not None:  # the same joints' rates, by index or by the positions' names
                if v.indices or v.names:
                    vn, vi = (tuple(v.names) if v.names else None), (tuple(v.indices) if v.indices else None)
                else:
                    vn, vi = names, idx
                out.append(
                    ValueRead(
                        f"{f.name}.velocity", f.name, f.role, v.stream or f.stream, v.path, vn, vi,
                        loc + ("velocity",),
                    )
                )  # fmt: skip
        elif isinstance(f, (PoseField, BasePoseField, BaseVelocityField)):
            parts = ("linear", "angular") if isinstance(f, BaseVelocityField) else ("position", "orientation")
            for part in parts:
                vp = getattr(f, part)
                idx = tuple(vp.indices) if vp.indices else None
                names = tuple(vp.names) if vp.names else None
                out.append(
                    ValueRead(
                        f"{f.name}.{part}", f.name, f.role, vp.stream or f.stream, vp.path, names, idx,
                        loc + (part, "names" if names else "indices"),
                    )
                )  # fmt: skip
        elif isinstance(f, FkPoseField):
            continue  # computed from another field
    return out
