"""`dataengine audit`: what a data engineer needs before writing a contract, and a contract draft.

The audit detects each source's format, lists its streams (type, shape, count, rate with p5/p95 of dt,
span), JointState joint names, cameras (resolution, encoding, rate) and episodes. The draft maps every
stream whose meaning follows from its message type; what a driver or dataset chooses (units, which arm,
which camera view, the control mode) is left as a `TODO: ...` value, which `contract check` reports and
nothing else until it is filled in.
"""

from __future__ import annotations

import os
from pathlib import Path

from adapters import hdf5, lerobot, ros, sniff, zarr_store
from adapters.types import AdapterError

from .errors import EngineError
from .yamlio import dump_yaml

TODO = "TODO"


class AuditError(EngineError):
    pass


def detect_format(path: Path) -> str:
    if path.suffix == ".bag":
        return "ros1"
    if path.suffix == ".mcap":
        return "mcap"
    if path.is_dir() and (path / "metadata.yaml").is_file():
        files = ros.storage_files(path)
        return "ros2-mcap" if files and files[0].suffix == ".mcap" else "ros2-sqlite3"
    if path.is_dir() and (path / "meta" / "info.json").is_file():
        return "lerobot"
    if path.suffix in (".hdf5", ".h5", ".he5"):
        return "hdf5"
    if path.is_dir() and ((path / ".zgroup").is_file() or (path / "zarr.json").is_file()):
        return "zarr"
    if path.is_dir():
        inner = [p for p in path.iterdir() if p.suffix == ".zarr"]
        if len(inner) == 1:
            return "zarr"
    raise AuditError(
        f"{path}: unknown source format (expected a .bag, .mcap, rosbag2 directory, LeRobot "
        "dataset, .hdf5 file or zarr store)"
    )


def _zarr_root(path: Path) -> Path:
    if (path / ".zgroup").is_file() or (path / "zarr.json").is_file():
        return path
    return next(p for p in path.iterdir() if p.suffix == ".zarr")


def audit_source(path: Path, progress=None) -> dict:
    recs = sniff.recordings(path)
    if recs:  # a folder of recordings: the first one stands for its layout, the draft globs them all
        kinds = {detect_format(r) for r in recs}
        if len(kinds) > 1:
            raise AuditError(f"{path}: holds recordings of several formats ({', '.join(sorted(kinds))})")
        a = audit_source(recs[0], progress)
        a["recordings"] = [str(r) for r in recs]
        a["folder"] = str(path)
        return a
    fmt = detect_format(path)
    try:
        if fmt in ros.FORMATS:
            a = ros.audit(path, progress)
        elif fmt == "lerobot":
            a = lerobot.audit(path, progress)
        elif fmt == "hdf5":
            a = hdf5.audit(path, progress)
        else:
            a = zarr_store.audit(_zarr_root(path), progress)
    except AdapterError as e:
        raise AuditError(str(e)) from None
    a["format"] = fmt
    return a


# --- draft contract ----------------------------------------------------------------------------------------


def _todo(hint: str) -> str:
    return f"{TODO}: {hint}"


def _side(name: str) -> str | None:
    n = name.lower()
    left, right = "left" in n or "_l_" in n, "right" in n or "_r_" in n
    return "left" if left and not right else "right" if right and not left else None


def _ident(name: str) -> str:
    out = "".join(ch if ch.isalnum() else "_" for ch in name.strip("/")).strip("_").lower()
    return out if out and not out[0].isdigit() else f"f_{out}"


def _unique(name: str, used: set[str]) -> str:
    base, k = name, 2
    while name in used:
        name, k = f"{base}_{k}", k + 1
    used.add(name)
    return name


def draft_contract(audit: dict, contract_dir: Path) -> tuple[dict, list[str]]:
    """A contract dict for one audited source, plus notes on streams left unmapped."""
    fmt = audit["format"]
    src = Path(audit.get("folder") or audit["path"]).resolve()
    rel = Path(os.path.relpath(src, contract_dir.resolve())).as_posix()
    if audit.get("folder"):  # every recording in the folder, by the pattern they share
        suffixes = {Path(r).suffix for r in audit["recordings"]}
        rel = f"{rel}/*{suffixes.pop()}" if len(suffixes) == 1 else f"{rel}/*"
    fields: list[dict] = []
    cameras: list[dict] = []
    used: set[str] = set()
    notes: list[str] = []
    language: dict = {"source": _todo("constant | stream | metadata | none")}
    control_hz: object = _todo("control rate in Hz")
    from .provenance import files_of, hash_files, pin_of

    # pinned by content: the plan refuses other files under this name
    source: dict = {"format": fmt, "files": [rel], "sha256": pin_of(hash_files(files_of(src), {}))}
    if fmt in ros.FORMATS:
        joint_rates = []
        for s in audit["streams"]:
            name, t = s["name"], s["type"]
            if s["count"] == 0:
                notes.append(f"{name} ({t}): no messages")
                continue
            side = _side(name)
            if t.endswith("JointState"):
                joint_rates.append(s.get("header_rate_hz") or s.get("rate_hz"))  # the clock the engine uses
                fields.append(
                    {
                        "name": _unique(_ident(name), used),
                        "kind": "joints",
                        "role": "action" if "cmd" in name or "command" in name else "state",
                        "stream": name,
                        "path": "position",
                        "select": {"names": s.get("joint_names") or []},
                        "unit": _todo("rad (REP 103) or deg: check the driver"),
                        "target": f"{side}.joints"
                        if side
                        else _todo("left.joints | right.joints | body.torso | ..."),
                        **(
                            {"action": {"type": "joint_target"}} if "cmd" in name or "command" in name else {}
                        ),
                    }
                )
            elif t.endswith("nav_msgs/msg/Odometry"):
                fields.append(
                    {
                        "name": _unique("base_twist", used),
                        "kind": "base_velocity",
                        "role": "state",
                        "stream": name,
                        "linear": {"path": "twist.twist.linear", "unit": _todo("m/s (REP 103)")},
                        "angular": {"path": "twist.twist.angular", "unit": _todo("rad/s (REP 103)")},
                        "frame": "base",
                    }
                )
                fields.append(
                    {
                        "name": _unique("base_odom", used),
                        "kind": "base_pose",
                        "role": "state",
                        "stream": name,
                        "position": {"path": "pose.pose.position", "unit": _todo("m (REP 103)")},
                        "orientation": {
                            "path": "pose.pose.orientation",
                            "rotation": {"convention": "quat", "order": "xyzw"},
                        },
                    }
                )
            elif t.endswith("geometry_msgs/msg/Twist") or t.endswith("TwistStamped"):
                base = "twist." if t.endswith("TwistStamped") else ""
                fields.append(
                    {
                        "name": _unique(_ident(name), used),
                        "kind": "base_velocity",
                        "role": "action",
                        "stream": name,
                        "timestamp": "header" if base else "receive",
                        "sync": "hold",
                        "linear": {"path": base + "linear", "unit": _todo("m/s (REP 103)")},
                        "angular": {"path": base + "angular", "unit": _todo("rad/s (REP 103)")},
                        "action": {"type": "velocity"},
                    }
                )
            elif t.endswith("PoseStamped"):
                fields.append(
                    {
                        "name": _unique(_ident(name), used),
                        "kind": "pose",
                        "role": "state",
                        "stream": name,
                        "target": f"{side}.eef" if side else _todo("left.eef | right.eef"),
                        "position": {"path": "pose.position", "unit": _todo("m (REP 103) or mm")},
                        "orientation": {
                            "path": "pose.orientation",
                            "rotation": {"convention": "quat", "order": "xyzw"},
                        },
                        "frame": {"parent": _todo("the frame the pose is expressed in")},
                    }
                )
            elif t.endswith("CompressedImage") or t.endswith("msg/Image"):
                cameras.append(
                    {
                        "view": _todo("primary | wrist_left | wrist_right"),
                        "stream": name,
                        "encoding": "jpeg" if t.endswith("CompressedImage") else "raw",
                    }
                )
            elif t.endswith("std_msgs/msg/String") and any(
                k in name for k in ("instruction", "task", "language")
            ):
                language = {"source": "stream", "stream": name}
            else:
                notes.append(f"{name} ({t}): not mapped")
        rates = [r for r in joint_rates if r]
        if rates:
            control_hz = _todo(f"control rate in Hz (joint states arrive at {min(rates):.0f} Hz)")
    elif fmt == "lerobot":
        control_hz = float(audit["fps"])
        source.update(
            revision=_todo(f"pin the dataset revision (codebase {audit['codebase_version']})"),
            time_key="timestamp",
            time_unit="s",
            schema_version=audit["codebase_version"],
            episodes={"mode": "per_group"},
        )
        language = {"source": "metadata", "key": "task"}
        for s in audit["streams"]:
            name, t = s["name"], s["type"]
            if t == "video":
                cameras.append(
                    {"view": _todo("primary | wrist_left | wrist_right"), "stream": name, "encoding": "video"}
                )
            elif name in ("observation.state", "action") and s.get("shape"):
                width = int(s["shape"][0])
                role = "action" if name == "action" else "state"
                f = {
                    "name": _unique("state" if role == "state" else "action", used),
                    "kind": "joints",
                    "role": role,
                    "stream": name,
                    "path": "",
                    "select": {"indices": list(range(min(width, 7)))},
                    "unit": _todo("rad | deg | m"),
                    "target": _todo("left.joints | right.joints | ..."),
                }
                if role == "action":
                    f["action"] = {"type": _todo("joint_target | pose_target | delta | velocity")}
                fields.append(f)
                if width > 7:
                    notes.append(f"{name}: {width} values; map the remaining ones with more fields")
            elif name not in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
                notes.append(f"{name} ({t}): not mapped")
    else:  # hdf5, zarr: arrays whose meaning only the dataset's docs know
        source["episodes"] = {"mode": "per_group"}
        for s in audit["streams"]:
            notes.append(f"{s['name']} ({s['type']} {s['shape']}): map it by hand")
    if not fields:
        fields.append(
            {
                "name": "todo_field",
                "kind": "joints",
                "role": "state",
                "stream": _todo("a stream"),
                "select": {"indices": [0]},
                "unit": _todo("unit"),
                "target": _todo("canonical segment"),
            }
        )
    has_action = any(f["role"] == "action" for f in fields)
    source.update(
        control_hz=control_hz, robot={"name": _todo("robot name"), "embodiment": _todo("profile id")}
    )
    if len(cameras) == 1:
        cameras[0]["view"] = "primary"
    doc = {
        "contract_version": 1,
        "name": _ident(src.stem or src.name).replace("_", "-") or "draft",
        "description": f"Draft from `dataengine audit` of {src.name}",
        "source": source,
        "canonical_frame": "base_link",
        "cameras": cameras,
        "language": language,
        "control": {
            "supervision": _todo("joint | eef"),
            "action_source": "stream" if has_action else "next_state",
        },
        "fields": fields,
    }
    return doc, notes


def draft_yaml(doc: dict, notes: list[str]) -> str:
    head = [
        "# Contract draft written by `dataengine audit --draft-contract`.",
        "# Fill every `TODO:` value, then run `dataengine contract check` on this file.",
    ]
    head += [f"#   unmapped: {n}" for n in notes]
    return "\n".join(head) + "\n" + dump_yaml(doc)
