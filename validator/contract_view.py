"""What the dataset's own contract (meta/contract.yaml, read as data) says about its slots, derived here from
the contract's definition in DESIGN.md, independently of the engine:

- a `joints` or `scalar` field fills `offset .. offset + width` of its target segment;
- a `pose` or `fk_pose` field fills `<arm>.eef_pos` and `<arm>.eef_rot6d`;
- a `gripper` field fills its target; `base_velocity` fills body.base_vel, `base_pose` body.base_pose;
- the action carries only the representation the control mode supervises: joint supervision never
  supervises EEF slots, EEF supervision never supervises joint or hand slots. With `action_source:
  next_state` the action is the supervised part of the state.

Joint limits come from the URDF copy the dataset carries (meta/robot.urdf), parsed with ElementTree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np


@dataclass
class ContractView:
    state_slots: np.ndarray  # (D,) bool: slots some state field maps
    action_slots: np.ndarray  # (D,) bool: slots some action field maps, after the control mode
    supervision: str
    forbidden_in_action: np.ndarray  # (D,) bool: slots the control mode must never supervise
    joint_slots: dict[int, str] = field(default_factory=dict)  # slot -> joint name (state and action)
    gripper_slots: list[int] = field(default_factory=list)
    gap_factor: float | None = None


class LayoutView:
    def __init__(self, layout: dict):
        self.dims = int(layout["dims"])
        self.segments = {s["name"]: s for s in layout["segments"]}

    def range(self, name: str) -> range:
        s = self.segments[name]
        return range(s["start"], s["stop"])

    def of_kind(self, kind: str) -> list[dict]:
        return [s for s in self.segments.values() if s["kind"] == kind]


def _width(f: dict) -> int:
    sel = f.get("select") or {}
    names, idx = sel.get("names"), sel.get("indices")
    if names is not None:
        return len(names)
    if idx is not None:
        return len(idx)
    return 0


def _slots(f: dict, lay: LayoutView) -> list[int]:
    kind = f.get("kind")
    if kind in ("joints", "scalar"):
        seg = lay.range(f["target"])
        off = int(f.get("offset", 0))
        w = _width(f) or (len(seg) - off)
        return list(seg[off : off + w])
    if kind in ("pose", "fk_pose"):
        arm = f["target"].split(".")[0]
        return [*lay.range(f"{arm}.eef_pos"), *lay.range(f"{arm}.eef_rot6d")]
    if kind == "gripper":
        return list(lay.range(f["target"]))
    if kind == "base_velocity":
        return list(lay.range("body.base_vel"))
    if kind == "base_pose":
        return list(lay.range("body.base_pose"))
    return []


def view_of(contract: dict, layout: dict) -> ContractView:
    lay = LayoutView(layout)
    d = lay.dims
    state, action = np.zeros(d, bool), np.zeros(d, bool)
    control = contract.get("control") or {}
    supervision = control.get("supervision", "joint")
    forbidden = np.zeros(d, bool)
    for arm in ("left", "right"):
        kinds = ("eef_pos", "eef_rot6d") if supervision == "joint" else ("joints", "hand")
        for k in kinds:
            forbidden[list(lay.range(f"{arm}.{k}"))] = True
    joints: dict[int, str] = {}
    grippers: list[int] = []
    for f in contract.get("fields") or []:
        slots = _slots(f, lay)
        (state if f.get("role") == "state" else action)[slots] = True
        if f.get("kind") == "joints":
            names = f.get("urdf_joints") or (f.get("select") or {}).get("names") or []
            for s, n in zip(slots, names, strict=False):
                joints[s] = n
        if f.get("kind") == "gripper":
            grippers += slots
    if control.get("action_source") == "next_state":
        action = state.copy()
    action &= ~forbidden
    gap = (contract.get("tiers") or {}).get("gap_factor")
    return ContractView(state, action, supervision, forbidden, joints, sorted(set(grippers)), gap)


def _urdf_xml(path: Path) -> str:
    """The URDF as ROS reads it: comments holding `--` (invalid XML that ROS tolerates) are dropped when the
    file does not parse as it is."""
    import re

    text = Path(path).read_text(encoding="utf-8", errors="replace")
    try:
        ET.fromstring(text)
        return text
    except ET.ParseError:
        return re.sub(r"<!--.*?-->", "", text, flags=re.DOTALL)


def urdf_limits(path: Path) -> dict[str, tuple[float, float]]:
    """Joint name -> (lower, upper) for revolute and prismatic joints; continuous joints have none."""
    out = {}
    root = ET.fromstring(_urdf_xml(path))
    for j in root.iter("joint"):
        if j.get("type") not in ("revolute", "prismatic"):
            continue
        lim = j.find("limit")
        if lim is None or lim.get("lower") is None or lim.get("upper") is None:
            continue
        out[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
    return out
