"""The canonical 80-D layout, loaded from `contracts/canonical80.yaml` and validated.

No other module may hard-code an index: ask this one for a slice or a mask by segment name or group.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from dataengine.base.errors import LayoutError
from dataengine.base.paths import canonical_layout_path

GROUPS = ("left", "right", "body")
KINDS = (
    "joints",
    "eef_pos",
    "eef_rot6d",
    "gripper",
    "hand",
    "base_vel",
    "base_pose",
    "torso",
    "lift",
    "head",
    "aux",
)
NORMALIZATIONS = ("mean_std", "min_max", "identity")


@dataclass(frozen=True)
class Segment:
    name: str
    start: int
    stop: int
    kind: str
    group: str
    units: tuple[str, ...]
    normalization: str
    components: tuple[str, ...] = ()
    doc: str = ""

    @property
    def size(self) -> int:
        return self.stop - self.start

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)

    @property
    def indices(self) -> np.ndarray:
        return np.arange(self.start, self.stop)

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "start": self.start,
            "stop": self.stop,
            "size": self.size,
            "kind": self.kind,
            "group": self.group,
            "units": list(self.units),
            "normalization": self.normalization,
            "components": list(self.components),
            "doc": self.doc,
        }


@dataclass(frozen=True)
class Layout:
    dims: int
    blocks: dict[str, int]
    segments: tuple[Segment, ...]
    source: str = ""
    _by_name: dict[str, Segment] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._by_name.update({s.name: s for s in self.segments})

    # --- lookup -----------------------------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return [s.name for s in self.segments]

    def segment(self, name: str) -> Segment:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"unknown canonical segment {name!r}; known: {', '.join(self.names)}") from None

    def has(self, name: str) -> bool:
        return name in self._by_name

    def slice(self, name: str) -> slice:
        return self.segment(name).slice

    def group_segments(self, group: str) -> list[Segment]:
        if group not in GROUPS:
            raise KeyError(f"unknown group {group!r}; known: {', '.join(GROUPS)}")
        return [s for s in self.segments if s.group == group]

    def group_slice(self, group: str) -> slice:
        segs = self.group_segments(group)
        return slice(segs[0].start, segs[-1].stop)

    def segments_of_kind(self, kind: str) -> list[Segment]:
        return [s for s in self.segments if s.kind == kind]

    # --- masks ------------------------------------------------------------------------------------
    def mask(self, *names: str) -> np.ndarray:
        """Boolean (dims,) mask, True on the slots of the named segments."""
        m = np.zeros(self.dims, dtype=bool)
        for n in names:
            m[self.slice(n)] = True
        return m

    def group_mask(self, *groups: str) -> np.ndarray:
        m = np.zeros(self.dims, dtype=bool)
        for g in groups:
            m[self.group_slice(g)] = True
        return m

    def slot_names(self) -> list[str]:
        """One human-readable name per dim, e.g. `left.eef_pos.x`, `left.joints.3`."""
        out: list[str] = []
        for s in self.segments:
            comps = s.components or tuple(str(i) for i in range(s.size))
            out.extend(f"{s.name}.{c}" for c in comps)
        return out

    def slot_units(self) -> list[str]:
        out: list[str] = []
        for s in self.segments:
            out.extend(s.units if len(s.units) == s.size else s.units * s.size)
        return out

    def to_dict(self) -> dict:
        return {
            "dims": self.dims,
            "blocks": dict(self.blocks),
            "segments": [s.as_dict() for s in self.segments],
        }


def parse_layout(doc: dict, source: str = "<layout>") -> Layout:
    """Build and validate a layout from its YAML document; raises LayoutError naming the problem."""

    def fail(msg: str) -> LayoutError:
        return LayoutError(f"{source}: {msg}")

    if not isinstance(doc, dict) or "segments" not in doc:
        raise fail("expected a mapping with `dims`, `blocks` and `segments`")
    dims = doc.get("dims")
    blocks = doc.get("blocks") or {}
    if not isinstance(dims, int) or dims <= 0:
        raise fail("`dims` must be a positive integer")
    if set(blocks) != set(GROUPS):
        raise fail(f"`blocks` must size exactly the groups {GROUPS}")
    segs: list[Segment] = []
    for i, raw in enumerate(doc["segments"]):
        where = f"segments[{i}]"
        try:
            name, start, stop = raw["name"], int(raw["start"]), int(raw["stop"])
            kind, group = raw["kind"], raw["group"]
        except (KeyError, TypeError, ValueError) as e:
            raise fail(f"{where}: needs name, start, stop, kind, group ({e})") from None
        if kind not in KINDS:
            raise fail(f"{where} {name}: unknown kind {kind!r}")
        if group not in GROUPS:
            raise fail(f"{where} {name}: unknown group {group!r}")
        if not name.startswith(group + "."):
            raise fail(f"{where} {name}: name must start with its group `{group}.`")
        if stop <= start:
            raise fail(f"{where} {name}: empty range [{start}, {stop})")
        units = raw.get("unit", "1")
        units = tuple(units) if isinstance(units, list) else (str(units),)
        if len(units) not in (1, stop - start):
            raise fail(f"{where} {name}: `unit` list must have one entry per slot")
        norm = raw.get("normalization", "mean_std")
        if norm not in NORMALIZATIONS:
            raise fail(f"{where} {name}: unknown normalization {norm!r}")
        comps = tuple(raw.get("components", ()))
        if comps and len(comps) != stop - start:
            raise fail(f"{where} {name}: `components` must name every slot")
        segs.append(Segment(name, start, stop, kind, group, units, norm, comps, raw.get("doc", "")))

    names = [s.name for s in segs]
    if len(set(names)) != len(names):
        raise fail("duplicate segment names")
    # coverage and overlap: walk the segments in index order
    covered = np.zeros(dims, dtype=int)
    for s in segs:
        if s.start < 0 or s.stop > dims:
            raise fail(f"{s.name}: range [{s.start}, {s.stop}) outside 0..{dims}")
        covered[s.start : s.stop] += 1
    if (covered > 1).any():
        raise fail(f"overlapping segments at dims {np.flatnonzero(covered > 1).tolist()}")
    if (covered == 0).any():
        raise fail(f"dims not covered by any segment: {np.flatnonzero(covered == 0).tolist()}")
    segs.sort(key=lambda s: s.start)
    # groups must be contiguous blocks in the order left, right, body, with the declared sizes
    offset = 0
    for g in GROUPS:
        gs = [s for s in segs if s.group == g]
        size = sum(s.size for s in gs)
        if size != blocks[g]:
            raise fail(f"group {g} spans {size} dims, `blocks` says {blocks[g]}")
        if not gs or gs[0].start != offset or gs[-1].stop != offset + size:
            raise fail(f"group {g} is not one contiguous block starting at {offset}")
        offset += size
    if sum(blocks.values()) != dims:
        raise fail(f"blocks sum to {sum(blocks.values())}, dims is {dims}")
    return Layout(dims=dims, blocks=dict(blocks), segments=tuple(segs), source=source)


def load_layout(path: str | Path | None = None) -> Layout:
    p = Path(path) if path else canonical_layout_path()
    try:
        doc = yaml.load(
            p.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        )  # libyaml: faster
    except OSError as e:
        raise LayoutError(f"{p}: cannot read canonical layout ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise LayoutError(f"{p}: invalid YAML ({e})") from None
    return parse_layout(doc, str(p))


@lru_cache(maxsize=1)
def canonical_layout() -> Layout:
    """The project's layout, loaded once."""
    return load_layout()
