"""Forward kinematics from URDFs: pinocchio computes, yourdfpy inspects.

Joints are always addressed by name. Two pinocchio details make index-based mapping wrong:
- mimic joints are ordinary joints in the model (Panda: nq = 9 for 8 actuated joints), so their value is
  derived here from the master joint with the URDF's multiplier and offset;
- continuous (unbounded) joints take two q entries (cos, sin), so nq can exceed the joint count.
"""

from __future__ import annotations

import difflib
import importlib.metadata
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from dataengine.base.errors import KinematicsError

ERD_SCHEME = "example-robot-data://"


def example_robot_data_root() -> Path:
    """URDFs shipped by the example-robot-data wheel (it has no Python module)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise KinematicsError(
            "example-robot-data is not installed; it provides example-robot-data:// URDFs"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))


def resolve_urdf(ref: str, base_dir: str | Path | None = None) -> Path:
    """A URDF reference from a contract as a path: `example-robot-data://<pkg>/urdf/x.urdf`, absolute,
    or relative to the contract's directory. Raises KinematicsError when the file does not exist."""
    if ref.startswith(ERD_SCHEME):
        p = example_robot_data_root() / ref[len(ERD_SCHEME) :]
    else:
        p = Path(ref)
        if not p.is_absolute() and base_dir is not None:
            p = Path(base_dir) / p
    if not p.is_file():
        raise KinematicsError(f"URDF not found: {ref} (looked at {p})")
    return p


def _suggest(name: str, options) -> str:
    close = difflib.get_close_matches(name, list(options), n=3)
    return f"; did you mean {', '.join(close)}?" if close else ""


@dataclass(frozen=True)
class JointInfo:
    name: str
    type: str  # revolute, continuous, prismatic, fixed, floating, planar
    parent: str
    child: str
    lower: float | None
    upper: float | None
    mimic_of: str | None = None
    multiplier: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class URDFInfo:
    """What a contract check needs to know about a robot, read with yourdfpy."""

    path: Path
    robot_name: str
    base_link: str
    joints: dict[str, JointInfo]
    links: tuple[str, ...]
    actuated: tuple[str, ...]  # yourdfpy's actuated joints: movable and not mimic

    @property
    def movable(self) -> list[str]:
        return [j.name for j in self.joints.values() if j.type not in ("fixed",)]

    def require_joint(self, name: str) -> JointInfo:
        if name not in self.joints:
            raise KinematicsError(f"joint {name!r} is not in {self.path.name}{_suggest(name, self.joints)}")
        return self.joints[name]

    def require_frame(self, name: str) -> None:
        if name not in self.links:
            raise KinematicsError(
                f"frame {name!r} is not a link of {self.path.name}{_suggest(name, self.links)}"
            )


@lru_cache(maxsize=32)
def urdf_text(path: str | Path) -> str:
    """The URDF's XML, as ROS's parser reads it: real URDFs carry comments with `--` inside (invalid XML,
    which ROS tolerates), so when the file does not parse, it is parsed again without its comments. Still
    not well-formed: one line saying where."""
    import re
    import xml.etree.ElementTree as ET

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise KinematicsError(f"cannot read URDF {p}: {e.strerror}") from None
    try:
        ET.fromstring(text)
        return text
    except ET.ParseError as first:
        cleaned = re.sub(r"<!--.*?-->", "", text, flags=re.DOTALL)
        try:
            ET.fromstring(cleaned)
        except ET.ParseError:
            raise KinematicsError(
                f"cannot parse URDF {p}: {first} (and still not well-formed without its comments)"
            ) from None
        return cleaned


def inspect_urdf(path: str | Path) -> URDFInfo:
    """yourdfpy's view of a URDF. Its import costs ~0.7 s (trimesh, networkx), most of a small `plan` or
    `contract check`, so the result is cached by the XML's sha256 and yourdfpy's version: a URDF read
    once is not read by yourdfpy again."""
    p = Path(path)
    # well-formed XML first (ROS's tolerance included): yourdfpy would log complaints and retry
    text = urdf_text(p)
    cached = _cache_file(text)
    info = _read_cached(cached, p)
    if info is None:
        info = _inspect(p, text)
        _write_cached(cached, info)
    return info


def _cache_file(text: str) -> Path:
    import hashlib

    from dataengine.base.paths import cache_root

    try:
        version = importlib.metadata.version("yourdfpy")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover
        version = "?"
    key = hashlib.sha256(f"{version}\n{text}".encode()).hexdigest()[:32]
    return cache_root() / "urdf_info" / f"{key}.json"


def _read_cached(f: Path, p: Path) -> URDFInfo | None:
    import json

    try:
        d = json.loads(f.read_text())
        return URDFInfo(
            p,
            d["robot_name"],
            d["base_link"],
            {j["name"]: JointInfo(**j) for j in d["joints"]},
            tuple(d["links"]),
            tuple(d["actuated"]),
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None  # no entry or an unreadable one: yourdfpy reads the file


def _write_cached(f: Path, info: URDFInfo) -> None:
    """Best effort, atomic: a cache that cannot be written costs the next run yourdfpy's import."""
    import json
    import os

    d = {
        "robot_name": info.robot_name,
        "base_link": info.base_link,
        "joints": [vars(j) for j in info.joints.values()],
        "links": list(info.links),
        "actuated": list(info.actuated),
    }
    try:
        f.parent.mkdir(parents=True, exist_ok=True)
        tmp = f.with_name(f"{f.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(d))
        tmp.replace(f)
    except OSError:
        pass


def _inspect(p: Path, text: str) -> URDFInfo:
    import io
    import logging

    import yourdfpy  # imported lazily: ~0.7 s

    quiet = logging.getLogger("yourdfpy")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)
    try:
        rob = yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")),
            load_meshes=False,
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as e:  # yourdfpy raises assorted lxml/value errors on bad files
        why = f"missing attribute {e}" if isinstance(e, KeyError) else f"{type(e).__name__}: {e}"
        raise KinematicsError(f"cannot parse URDF {p}: {why}") from None
    finally:
        quiet.setLevel(level)
    joints = {}
    for j in rob.robot.joints:
        lim = j.limit
        joints[j.name] = JointInfo(
            name=j.name,
            type=j.type,
            parent=j.parent,
            child=j.child,
            lower=None if lim is None or lim.lower is None else float(lim.lower),
            upper=None if lim is None or lim.upper is None else float(lim.upper),
            mimic_of=j.mimic.joint if j.mimic is not None else None,
            multiplier=float(j.mimic.multiplier)
            if j.mimic is not None and j.mimic.multiplier is not None
            else 1.0,
            offset=float(j.mimic.offset) if j.mimic is not None and j.mimic.offset is not None else 0.0,
        )
    links = tuple(link.name for link in rob.robot.links)
    children = {j.child for j in joints.values()}
    roots = [link for link in links if link not in children]
    return URDFInfo(
        p, rob.robot.name, roots[0] if roots else links[0], joints, links, tuple(rob.actuated_joint_names)
    )


def _mimic_joints(path: Path) -> dict[str, tuple[str, float, float]]:
    """joint -> (master, multiplier, offset) for every <mimic> in a URDF."""
    import xml.etree.ElementTree as ET

    out = {}
    root = ET.fromstring(urdf_text(path))
    for j in root.iter("joint"):
        m = j.find("mimic")
        if m is not None and m.get("joint"):
            out[j.get("name")] = (
                m.get("joint"),
                float(m.get("multiplier", 1.0)),
                float(m.get("offset", 0.0)),
            )
    return out


class KinematicModel:
    """Batched FK for named frames of one URDF, with joints given by name."""

    def __init__(self, urdf_path: str | Path):
        import pinocchio as pin

        self.path = Path(urdf_path)
        if not self.path.is_file():
            raise KinematicsError(f"URDF not found: {self.path}")
        self._mimic = _mimic_joints(self.path)  # parsed directly: FK must not pay for yourdfpy's import
        try:
            self._model = pin.buildModelFromXML(urdf_text(self.path))
        except Exception as e:
            raise KinematicsError(f"pinocchio cannot build {self.path}: {e}") from None
        self._data = self._model.createData()
        self._pin = pin
        m = self._model
        # name -> (first q index, nq) for every 1-dof / continuous joint pinocchio made
        self._slots: dict[str, tuple[int, int]] = {}
        for jid in range(1, m.njoints):
            self._slots[m.names[jid]] = (m.joints[jid].idx_q, m.joints[jid].nq)
        self.joint_names = list(self._slots)

    @property
    def info(self) -> URDFInfo:
        """yourdfpy's view of the robot (joint types, limits, links); loaded on first use."""
        return inspect_urdf(self.path)

    @property
    def nq(self) -> int:
        return self._model.nq

    def frame_id(self, frame: str) -> int:
        if not self._model.existFrame(frame):
            names = [f.name for f in self._model.frames]
            raise KinematicsError(f"frame {frame!r} is not in {self.path.name}{_suggest(frame, names)}")
        return self._model.getFrameId(frame)

    def q_batch(self, names: list[str], values: np.ndarray) -> np.ndarray:
        """(N, len(names)) joint values by name -> (N, nq) pinocchio configurations.

        Joints not given stay at 0 (continuous: cos 1, sin 0); mimic joints not given follow their master.
        """
        values = np.asarray(values, dtype=np.float64)
        if values.ndim == 1:
            values = values[None]
        if values.shape[1] != len(names):
            raise ValueError(f"{len(names)} joint names but {values.shape[1]} values per row")
        given = {}
        for k, name in enumerate(names):
            if name not in self._slots:
                raise KinematicsError(
                    f"joint {name!r} is not in {self.path.name}{_suggest(name, self._slots)}"
                )
            given[name] = values[:, k]
        for name, (master, mult, off) in self._mimic.items():
            if name not in given and master in given and name in self._slots:
                given[name] = mult * given[master] + off
        q = np.tile(self._pin.neutral(self._model), (len(values), 1))
        for name, v in given.items():
            i, nq = self._slots[name]
            if nq == 1:
                q[:, i] = v
            elif nq == 2:  # continuous joint: (cos, sin)
                q[:, i], q[:, i + 1] = np.cos(v), np.sin(v)
            else:
                raise KinematicsError(
                    f"joint {name!r} has {nq} configuration entries; only 1-dof joints map by name"
                )
        return q

    def chain_joints(self, frame: str) -> list[str]:
        """The movable joints from the URDF root to `frame`, root first: every one moves the frame."""
        m = self._model
        j = m.frames[self.frame_id(frame)].parentJoint
        return [m.names[i] for i in m.supports[j] if i > 0]

    @property
    def mimic_joints(self) -> dict[str, tuple[str, float, float]]:
        """Mimic joint -> (master, multiplier, offset)."""
        return dict(self._mimic)

    def position_limits(self, names: list[str]) -> dict[str, tuple[float, float]]:
        """(lower, upper) of each named 1-dof joint whose URDF gives finite limits; continuous joints and
        unknown names are left out."""
        m = self._model
        out = {}
        for name in names:
            slot = self._slots.get(name)
            if slot is None or slot[1] != 1:
                continue
            lo, hi = float(m.lowerPositionLimit[slot[0]]), float(m.upperPositionLimit[slot[0]])
            if np.isfinite(lo) and np.isfinite(hi) and lo < hi and max(abs(lo), abs(hi)) < 1e6:
                out[name] = (lo, hi)
        return out

    def fk(self, names: list[str], values: np.ndarray, frames: list[str]) -> dict[str, np.ndarray]:
        """Poses (N, 4, 4) of each frame in the URDF root frame, one FK pass per configuration."""
        pin, m, d = self._pin, self._model, self._data
        fids = [self.frame_id(f) for f in frames]
        q = self.q_batch(names, values)
        out = {f: np.empty((len(q), 4, 4)) for f in frames}
        for k in range(len(q)):  # pinocchio has no batched FK; its per-call cost is ~2 us
            pin.forwardKinematics(m, d, q[k])
            for f, fid in zip(frames, fids, strict=True):
                out[f][k] = pin.updateFramePlacement(m, d, fid).homogeneous
        return out

    def fk_frame(self, names: list[str], values: np.ndarray, frame: str) -> np.ndarray:
        return self.fk(names, values, [frame])[frame]
