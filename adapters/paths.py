"""Generic value extraction from messages and rows: dotted paths, indexing, JointState names.

A path such as `pose.pose.orientation` resolves attribute by attribute; `position[3]` and `data[0:3]`
index into arrays. Geometry-like objects become vectors in their field order (x, y, z[, w]) so a Point, a
Vector3 and a Quaternion all turn into plain arrays.
"""

from __future__ import annotations

import re
from functools import lru_cache

import numpy as np

_VECTOR_FIELDS = (("x", "y", "z", "w"), ("x", "y", "z"), ("x", "y", "theta"))
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(-?\d+)(?::(-?\d+))?\]")


class PathError(ValueError):
    pass


@lru_cache(maxsize=1024)
def parse_path(path: str) -> tuple[tuple[str, object], ...]:
    """`a.b[2].c[0:3]` -> (('attr','a'), ('attr','b'), ('index',2), ('attr','c'), ('slice',(0,3)))."""
    if not path:
        return ()
    out: list[tuple[str, object]] = []
    pos = 0
    for part in path.split("."):
        if not part:
            raise PathError(f"empty component in path {path!r}")
        k = 0
        while k < len(part):
            m = _TOKEN.match(part, k)
            if not m or (m.group(1) and k > 0):
                raise PathError(f"cannot parse path {path!r} at {part[k:]!r}")
            if m.group(1):
                out.append(("attr", m.group(1)))
            elif m.group(3) is not None:
                out.append(("slice", (int(m.group(2)), int(m.group(3)))))
            else:
                out.append(("index", int(m.group(2))))
            k = m.end()
        pos += len(part) + 1
    return tuple(out)


def resolve(obj, path: str):
    for kind, arg in parse_path(path):
        if kind == "attr":
            try:
                obj = getattr(obj, arg)
            except AttributeError:
                raise PathError(f"no field {arg!r} (path {path!r})") from None
        elif kind == "index":
            try:
                obj = obj[arg]
            except (IndexError, TypeError):
                raise PathError(f"index [{arg}] out of range (path {path!r})") from None
        else:
            a, b = arg
            obj = obj[a:b]
    return obj


def as_vector(value) -> np.ndarray:
    """A resolved value as a 1-D float64 array (geometry messages by their x, y, z[, w] fields)."""
    if isinstance(value, (int, float, np.number, bool)):
        return np.array([float(value)])
    if isinstance(value, np.ndarray):
        return value.astype(np.float64, copy=False).ravel()
    if isinstance(value, (list, tuple)):
        return np.asarray(value, dtype=np.float64).ravel()
    for names in _VECTOR_FIELDS:
        if all(hasattr(value, n) for n in names):
            return np.array([float(getattr(value, n)) for n in names])
    raise PathError(f"value of type {type(value).__name__} is not numeric")


def joint_indices(msg_names, wanted: tuple[str, ...]) -> tuple[list[int], list[str]]:
    """Positions of `wanted` in a message's `name` list, and the names it lacks."""
    lookup = {n: i for i, n in enumerate(msg_names)}
    idx, missing = [], []
    for n in wanted:
        if n in lookup:
            idx.append(lookup[n])
        else:
            missing.append(n)
    return idx, missing


def raw_getter(path: str):
    """`operator.attrgetter` for an attributes-only path (it raises AttributeError), else None."""
    import operator

    tokens = parse_path(path)
    if tokens and all(kind == "attr" for kind, _ in tokens):
        return operator.attrgetter(".".join(str(arg) for _, arg in tokens))
    return None


def compile_path(path: str):
    """A fast accessor for `path`: `operator.attrgetter` when the path is attributes only (the common case),
    else the general resolver. Raises PathError like `resolve`."""
    tokens = parse_path(path)
    if not tokens:
        return lambda obj: obj
    getter = raw_getter(path)
    if getter is not None:

        def get(obj):
            try:
                return getter(obj)
            except AttributeError:
                return resolve(obj, path)  # raises PathError naming the missing field

        return get
    return lambda obj: resolve(obj, path)


class VectorConverter:
    """`as_vector` with the conversion chosen once per value type (arrays pass through, geometry messages
    read their x, y, z[, w] fields), so the per-message cost stays small."""

    def __init__(self):
        self._by_type: dict[type, object] = {}

    def __call__(self, value) -> np.ndarray:
        fn = self._by_type.get(type(value))
        if fn is None:
            fn = self._by_type[type(value)] = self._choose(value)
        return fn(value)

    @staticmethod
    def field_getter(value):
        """attrgetter of a geometry value's vector fields (x, y, z[, w]), or None."""
        import operator

        for names in _VECTOR_FIELDS:
            if all(hasattr(value, n) for n in names):
                return operator.attrgetter(*names)
        return None

    @staticmethod
    def _choose(value):
        if isinstance(value, np.ndarray):
            return lambda v: v.astype(np.float64, copy=False).ravel()
        for names in _VECTOR_FIELDS:
            if all(hasattr(value, n) for n in names):
                import operator

                getter = operator.attrgetter(*names)
                return lambda v: np.array(getter(v), dtype=np.float64)
        return as_vector
