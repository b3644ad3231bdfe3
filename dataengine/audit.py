"""`dataengine audit`: what a data engineer needs before writing a contract, and a contract draft.

The audit detects each source's format, lists its streams (type, shape, count, rate with p5/p95 of dt,
span), JointState joint names, cameras (resolution, encoding, rate) and episodes. The draft maps every
stream whose meaning follows from its message type; what a driver or dataset chooses (units, which arm,
which camera view, the control mode) is left as a `TODO: ...` value, which `contract check` reports and
nothing else until it is filled in.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from adapters import hdf5, lerobot, rlds, ros, sniff, zarr_store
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
    if sniff.detect(path) == "rlds":
        return "rlds"
    if path.is_dir():
        inner = [p for p in path.iterdir() if p.suffix == ".zarr"]
        if len(inner) == 1:
            return "zarr"
    raise AuditError(
        f"{path}: unknown source format (expected a .bag, .mcap, rosbag2 directory, LeRobot "
        "dataset, .hdf5 file, zarr store or RLDS/TFDS dataset directory)"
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
        elif fmt == "rlds":
            a = rlds.audit(path, progress)
        else:
            a = zarr_store.audit(_zarr_root(path), progress)
    except AdapterError as e:
        raise AuditError(str(e)) from None
    a["format"] = fmt
    layout = known_layout(a)
    if layout is not None:
        a["layout"] = {"template": f"contracts/{layout[0]}.yaml", "what": layout[1]}
    return a


# --- unit suggestions --------------------------------------------------------------------------------------

LIMIT_TOL = 0.05  # rad or m beyond a URDF limit still "fits": calibration offsets, a joint at its stop


def suggest_joint_unit(
    lo: list,
    hi: list,
    names: list[str] | None = None,
    limits: dict[str, tuple[float, float, str]] | None = None,
) -> tuple[str, str]:
    """(unit, why) for joint values ranging lo..hi per column. With URDF limits (name -> lower, upper,
    type), the unit in which the recorded ranges fit them; without, the magnitude alone (radians of a
    revolute joint stay within 2 pi)."""
    lo_a = np.array([np.nan if x is None else x for x in lo], dtype=float)
    hi_a = np.array([np.nan if x is None else x for x in hi], dtype=float)
    reach = float(np.nanmax(np.abs(np.r_[lo_a, hi_a]))) if np.isfinite(np.r_[lo_a, hi_a]).any() else 0.0
    known = [
        (k, limits[n]) for k, n in enumerate(names or []) if limits and n in limits and np.isfinite(lo_a[k])
    ]
    if known:
        fits = {}
        for unit in ("rad", "deg"):
            ok = True
            for k, (lower, upper, jtype) in known:
                f = (np.pi / 180 if unit == "deg" else 1.0) if jtype != "prismatic" else 1.0
                ok &= lo_a[k] * f >= lower - LIMIT_TOL and hi_a[k] * f <= upper + LIMIT_TOL
            fits[unit] = bool(ok)
        n = len(known)
        if fits["rad"]:
            return "rad", f"the values fit the URDF limits of {n} joint(s) in radians"
        if fits["deg"]:
            return (
                "deg",
                f"the values reach {reach:.3g} and fit the URDF limits of {n} joint(s) only in degrees",
            )
        return "rad", (
            f"the values (up to {reach:.3g}) fit the URDF limits of {n} joint(s) in neither radians nor "
            "degrees: check the names or indices"
        )
    # the typical joint, not the largest: a continuous joint (a wheel) winds far past 2 pi in radians
    col_reach = np.fmax(np.abs(lo_a), np.abs(hi_a))
    typical = float(np.nanmedian(col_reach)) if np.isfinite(col_reach).any() else 0.0
    if typical > 2 * np.pi + 0.1:
        return "deg", (
            f"the typical joint reaches {typical:.3g}, beyond 2 pi: degrees, unless they are prismatic in mm"
        )
    return "rad", f"the typical joint stays within {typical:.3g}" if typical else "REP 103"


def urdf_limits(urdf: Path | None) -> dict[str, tuple[float, float, str]]:
    if urdf is None:
        return {}
    from .kinematics import inspect_urdf

    info = inspect_urdf(urdf)
    return {
        j.name: (j.lower, j.upper, j.type)
        for j in info.joints.values()
        if j.type in ("revolute", "prismatic") and j.lower is not None and j.upper is not None
    }


def _unit_todo(rng: dict | None, cols: list[int] | None, names, limits, fallback: str) -> str:
    """A unit TODO whose first alternative is the suggestion, with the reason."""
    if not rng:
        return _todo(fallback)
    idx = cols if cols is not None else list(range(len(rng["min"])))
    idx = [k for k in idx if k < len(rng["min"])]
    picked = [names[k] for k in idx] if names else None
    assumed = ""
    if picked is None and limits:  # unnamed columns: the URDF's limited joints in its order, said so
        order = [n for n, (_lo, _hi, jtype) in limits.items() if jtype == "revolute"][: len(idx)]
        if len(order) == len(idx):
            picked, assumed = order, f"; columns taken as {order[0]}..{order[-1]} in URDF order"
    unit, why = suggest_joint_unit([rng["min"][k] for k in idx], [rng["max"][k] for k in idx], picked, limits)
    why += assumed
    other = "deg" if unit == "rad" else "rad"
    return _todo(f"{unit} ({why}) | {other}")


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


# Source layouts with a shipped contract to start from: (test on the audit, template, what it is)
KNOWN_LAYOUTS = (
    (
        lambda a: (
            a["format"] == "hdf5"
            and {"states", "actions"} <= {s["name"] for s in a["streams"]}
            and "repository_version" in a.get("metadata", {})
        ),
        "robosuite_lift_panda",
        "a robosuite raw demo file (data/demo_N/states, actions; env_info)",
    ),
    (
        lambda a: a["format"] == "hdf5" and any(s["name"].startswith("obs/") for s in a["streams"]),
        "panda_robomimic_lift",
        "a robomimic / LIBERO HDF5 (data/demo_N/obs/..., actions)",
    ),
    (
        lambda a: a["format"] == "rlds" and a.get("name") == "bridge_dataset",
        "bridge_widowx_rlds",
        "BridgeData in RLDS (WidowX 250: EEF xyz + extrinsic xyz Euler, delta-EEF actions)",
    ),
    (
        lambda a: a["format"] == "lerobot" and str(a.get("robot_type", "")).lower().startswith("so10"),
        "so101_follower_v30",
        "a LeRobot SO-100/101 arm dataset",
    ),
    (
        lambda a: a["format"] == "lerobot" and "g1" in str(a.get("robot_type", "")).lower(),
        "unitree_g1_inspire_v21",
        "a LeRobot Unitree G1 dataset",
    ),
)


def known_layout(audit: dict) -> tuple[str, str] | None:
    """(shipped contract, layout) when the audit recognises the source's layout."""
    for test, template, what in KNOWN_LAYOUTS:
        if test(audit):
            return template, what
    return None


def _from_template(template: str, source: dict, name: str) -> dict:
    """A shipped contract for the same layout, pointed at this source: its revision is the one thing that
    cannot be true of another file."""
    import yaml

    from .paths import contracts_dir

    doc = yaml.safe_load((contracts_dir() / f"{template}.yaml").read_text())  # a shipped, trusted file
    doc["source"].pop("revision", None)  # the template's upstream commit is not this file's; sha256 pins it
    doc["source"].update(format=source["format"], files=source["files"], sha256=source["sha256"])
    doc["name"] = _ident(name).replace("_", "-") or template
    doc["description"] = f"Draft from `dataengine audit`, starting from contracts/{template}.yaml"
    return doc


JOINT_KEY = re.compile(r"(joint|qpos|q_pos|^q$|/q$)", re.I)
VELOCITY_KEY = re.compile(r"(vel|qvel|q_dot|qd$)", re.I)
NOT_JOINTS = re.compile(
    r"(torque|effort|current|force|image|rgb|depth|gripper|eef|ee_|tcp|cart|pose|quat)", re.I
)


def _grid_fields(audit: dict, limits: dict, used: set[str], notes: list[str]) -> list[dict]:
    """HDF5 / zarr arrays by name: joint positions (with velocities of the same width, for the Tier 1
    cross-check) and actions. Anything else only the dataset's docs can say: left as a note."""
    fields: list[dict] = []
    by_name = {s["name"]: s for s in audit["streams"]}
    vels = {
        n: s for n, s in by_name.items() if VELOCITY_KEY.search(n.rsplit("/", 1)[-1]) and len(s["shape"]) == 1
    }
    for name, s in by_name.items():
        leaf = name.rsplit("/", 1)[-1]
        if len(s["shape"]) != 1:
            notes.append(f"{name} ({s['type']} {s['shape']}): map it by hand")
            continue
        width = int(s["shape"][0])
        cols = list(range(min(width, 7)))
        if "action" in leaf.lower():
            fields.append(
                {
                    "name": _unique("action", used),
                    "kind": "joints",
                    "role": "action",
                    "stream": name,
                    "path": "",
                    "select": {"indices": cols},
                    "unit": _unit_todo(s.get("range"), cols, None, limits, "rad | deg | m"),
                    "target": _todo("right.joints | left.joints | ..."),
                    "action": {"type": _todo("joint_target | pose_target | delta | velocity")},
                }
            )
        elif JOINT_KEY.search(leaf) and not VELOCITY_KEY.search(leaf) and not NOT_JOINTS.search(leaf):
            f = {
                "name": _unique(_ident(leaf), used),
                "kind": "joints",
                "role": "state",
                "stream": name,
                "path": "",
                "select": {"indices": cols},
                "unit": _unit_todo(s.get("range"), cols, None, limits, "rad | deg | m"),
                "target": _todo("right.joints | left.joints | ..."),
            }
            vel = next((v for v in vels.values() if v["shape"] == s["shape"]), None)
            if vel is not None:
                f["velocity"] = {
                    "stream": vel["name"],
                    "path": "",
                    "indices": cols,
                    "unit": _todo("rad/s | deg/s"),
                }
            fields.append(f)
        elif name not in vels:
            notes.append(f"{name} ({s['type']} {s['shape']}): map it by hand")
            continue
        else:
            continue
        if width > 7:
            notes.append(f"{name}: {width} values; the draft maps the first 7")
    return fields


def draft_contract(audit: dict, contract_dir: Path, urdf: Path | None = None) -> tuple[dict, list[str]]:
    """A contract dict for one audited source, plus notes on streams left unmapped. With a URDF, joint
    units are suggested from its limits and the draft points at it."""
    fmt = audit["format"]
    src = Path(audit.get("folder") or audit["path"]).resolve()
    rel = Path(os.path.relpath(src, contract_dir.resolve())).as_posix()
    if audit.get("folder"):  # every recording in the folder, by the pattern they share
        suffixes = {Path(r).suffix for r in audit["recordings"]}
        rel = f"{rel}/*{suffixes.pop()}" if len(suffixes) == 1 else f"{rel}/*"
    limits = urdf_limits(urdf)
    fields: list[dict] = []
    cameras: list[dict] = []
    used: set[str] = set()
    notes: list[str] = []
    language: dict = {  # training needs an instruction; only a person knows it when no stream holds one
        "source": "constant",
        "value": _todo(
            "the instruction every episode shares (or source: none, tiers: {require_language: false})"
        ),
    }
    control_hz: object = _todo("control rate in Hz")
    from .provenance import files_of, hash_files, pin_of

    # pinned by content: the plan refuses other files under this name
    # over exactly what `files` resolves to: a folder's recordings, not its LICENSE beside them
    pinned = [Path(r).resolve() for r in audit["recordings"]] if audit.get("folder") else [src]
    pinned_files = sorted({f for r in pinned for f in files_of(r)})
    source: dict = {"format": fmt, "files": [rel], "sha256": pin_of(hash_files(pinned_files, {}))}
    layout = known_layout(audit)
    if layout is not None and fmt in (
        "hdf5",
        "rlds",
    ):  # arrays only a template can name (robosuite's `states`)
        return _from_template(layout[0], source, src.stem), notes
    if fmt in ros.FORMATS:
        rates = []
        for s in audit["streams"]:
            name, t = s["name"], s["type"]
            if s["count"] == 0:
                notes.append(f"{name} ({t}): no messages")
                continue
            side = _side(name)
            rate = s.get("header_rate_hz") or s.get("rate_hz")  # the clock the engine uses
            if t.endswith("JointState"):
                rates.append(("joint states", rate))
                fields += _joint_state_fields(s, side, limits, used, notes)
            elif t.endswith("nav_msgs/msg/Odometry"):
                rates.append(("odometry", rate))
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
                        "target": f"{side}.eef" if side else _todo("right.eef | left.eef"),
                        "position": {"path": "pose.position", "unit": _todo("m (REP 103) | mm")},
                        "orientation": {
                            "path": "pose.orientation",
                            "rotation": {"convention": "quat", "order": "xyzw"},
                        },
                        "frame": {
                            "parent": _todo("base_link (the canonical frame) | a frame under `frames:`")
                        },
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
        for what, rate in rates:  # joint states first: they are the control stream when there are any
            if rate:
                control_hz = _todo(f"{rate:.3g} (the {what} rate on the header clock)")
                break
    elif fmt == "lerobot":
        control_hz = float(audit["fps"])
        source.update(
            revision=_todo(f"pin the dataset revision (codebase {audit['codebase_version']})"),
            time_key="timestamp",
            time_unit="s",
            schema_version=audit["codebase_version"],
            episodes={"mode": "per_group"},
        )
        if audit.get(
            "video_path"
        ):  # the videos are elsewhere than info.json says: where the audit found them
            source["video_path"] = audit["video_path"]
        language = {"source": "metadata", "key": "task"}
        no_files = _videos_without_files(audit)
        for s in audit["streams"]:
            name, t = s["name"], s["type"]
            if t == "video":
                if name in no_files:
                    notes.append(f"{name}: a video feature with no files on disk: not offered as a camera")
                    continue
                cameras.append(
                    {"view": _todo("primary | wrist_left | wrist_right"), "stream": name, "encoding": "video"}
                )
            elif name in ("observation.state", "action") and s.get("shape"):
                width = int(s["shape"][0])
                role = "action" if name == "action" else "state"
                cols = list(range(min(width, 7)))
                from adapters.lerobot import feature_names

                f = {
                    "name": _unique("state" if role == "state" else "action", used),
                    "kind": "joints",
                    "role": role,
                    "stream": name,
                    "path": "",
                    "select": {"indices": cols},
                    "unit": _unit_todo(s.get("range"), cols, feature_names(s), limits, "rad | deg | m"),
                    "target": _todo("right.joints | left.joints | ..."),
                }
                if role == "action":
                    f["action"] = {"type": _todo("joint_target | pose_target | delta | velocity")}
                fields.append(f)
                if width > 7:
                    notes.append(f"{name}: {width} values; map the remaining ones with more fields")
            elif name not in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
                notes.append(f"{name} ({t}): not mapped")
    elif fmt == "rlds":
        control_hz = _todo("control rate in Hz (RLDS stores none: see the dataset documentation)")
        source["episodes"] = {"mode": "per_group"}
        fields, cameras, language = _rlds_fields(audit, limits, used, notes, language)
    else:  # hdf5, zarr: arrays whose meaning the names suggest, and only the dataset's docs confirm
        source["episodes"] = {"mode": "per_group"}
        control_hz = _todo("control rate in Hz (the file stores none: see the dataset documentation)")
        times = [
            s["name"] for s in audit["streams"] if s["name"].rsplit("/", 1)[-1] in ("timestamp", "time", "t")
        ]
        if times and audit["streams"][[s["name"] for s in audit["streams"]].index(times[0])]["shape"] in (
            [],
            [1],
        ):
            source.update(time_key=times[0], time_unit=_todo("s | ms | us | ns"))
        fields = _grid_fields(audit, limits, used, notes)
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
    robot: dict = {"name": _todo("robot name"), "embodiment": _todo("profile id")}
    if urdf is not None:
        robot["urdf"] = Path(os.path.relpath(Path(urdf).resolve(), contract_dir.resolve())).as_posix()
    if any(f["kind"] in ("base_velocity", "base_pose") for f in fields):
        robot["base"] = _todo("differential | omni | legged | fixed")
    source.update(control_hz=control_hz, robot=robot)
    if len(cameras) == 1:
        cameras[0]["view"] = "primary"
    doc = {
        "contract_version": 1,
        "name": _ident(src.stem or src.name).replace("_", "-") or "draft",
        "description": f"Draft from `dataengine audit` of {src.name}"
        + (f"; contracts/{layout[0]}.yaml is the template for {layout[1]}" if layout else ""),
        "source": source,
        "canonical_frame": _canonical_frame(urdf),
        "cameras": cameras,
        "language": language,
        "control": {
            "supervision": _todo("joint | eef"),
            "action_source": "stream" if has_action else "next_state",
        },
        "fields": fields,
    }
    return doc, notes


ARM_WIDTH = 7  # slots of a canonical <arm>.joints segment


def _joint_state_fields(
    s: dict, side: str | None, limits: dict, used: set[str], notes: list[str]
) -> list[dict]:
    """One joints field per arm side named in the joint names (left_*, right_*), or one for the topic;
    wheels and grippers are left to the base and gripper fields, and joints past an arm's 7 slots are
    named in a note."""
    name = s["name"]
    all_names = s.get("joint_names") or []
    pos = next((r for r in s.get("ranges", []) if r["path"] == "position"), None)
    vel = next((r for r in s.get("ranges", []) if r["path"] == "velocity"), None)
    skip = [n for n in all_names if re.search(r"wheel|gripper|finger", n, re.I)]
    if skip:
        notes.append(f"{name}: {', '.join(skip)}: wheels and grippers, not arm joints: map them by hand")
    keep = [n for n in all_names if n not in skip]
    groups: dict[str | None, list[str]] = {}
    for n in keep:
        groups.setdefault(_side(n) or side, []).append(n)
    action = "cmd" in name or "command" in name
    out = []
    for grp_side, names in groups.items():
        if len(names) > ARM_WIDTH:
            notes.append(
                f"{name}: {', '.join(names[ARM_WIDTH:])}: past an arm's {ARM_WIDTH} slots, map them by hand"
            )
            names = names[:ARM_WIDTH]
        cols = [all_names.index(n) for n in names]
        f = {
            "name": _unique(_ident(name) + (f"_{grp_side}" if len(groups) > 1 else ""), used),
            "kind": "joints",
            "role": "action" if action else "state",
            "stream": name,
            "path": "position",
            "select": {"names": names},
            "unit": _unit_todo(pos, cols, all_names, limits, "rad (REP 103) | deg"),
            "target": f"{grp_side}.joints"
            if grp_side
            else _todo("right.joints | left.joints | body.torso | ..."),
        }
        if action:
            f["action"] = {"type": "joint_target"}
        elif vel is not None and any(vel["min"][k] != vel["max"][k] for k in cols if k < len(vel["min"])):
            f["velocity"] = {"path": "velocity", "unit": _todo("rad/s (REP 103) | deg/s")}
        out.append(f)
    return out


def _rlds_fields(audit: dict, limits: dict, used: set[str], notes: list[str], language: dict):
    """Per-step features of an RLDS dataset: images as cameras, the instruction text as the language
    stream, observation state and action as joints to confirm (RLDS says nothing of their meaning, and
    features.json's descriptions are often template text)."""
    fields, cameras = [], []
    for s in audit["streams"]:
        name, shape = s["name"], s.get("shape") or []
        if not name.startswith("steps/"):
            continue
        leaf = name.rsplit("/", 1)[-1]
        if s["type"] == "image":
            cameras.append(
                {"view": _todo("primary | wrist_left | wrist_right"), "stream": name, "encoding": "jpeg"}
            )
        elif s["type"] == "text" and "instruction" in leaf:
            language = {"source": "stream", "stream": name}
        elif leaf in ("state", "action") and len(shape) == 1:
            role = "action" if leaf == "action" else "state"
            cols = list(range(min(int(shape[0]), ARM_WIDTH)))
            f = {
                "name": _unique(role, used),
                "kind": "joints",
                "role": role,
                "stream": name,
                "path": "",
                "select": {"indices": cols},
                "unit": _unit_todo(s.get("range"), cols, None, limits, "rad | deg | m"),
                "target": _todo("right.joints | left.joints | ..."),
            }
            if role == "action":
                f["action"] = {"type": _todo("joint_target | pose_target | delta | velocity")}
            fields.append(f)
            if int(shape[0]) > ARM_WIDTH:
                notes.append(f"{name}: {shape[0]} values; the draft maps the first {ARM_WIDTH}")
        elif leaf not in ("is_first", "is_last", "is_terminal", "reward", "discount"):
            notes.append(f"{name} ({s['type']} {shape}): not mapped")
    return fields, cameras, language


def _videos_without_files(audit: dict) -> set[str]:
    """LeRobot video features the audit found no files for (dataset_problems names them)."""
    out = set()
    for p in audit.get("problems", []):
        m = re.search(r"video (\S+): \d+ file\(s\) missing", p)
        if m:
            out.add(m.group(1))
    return out


def _canonical_frame(urdf: Path | None) -> str:
    """The URDF's root link (FK is expressed in it), else base_link (REP 105)."""
    if urdf is None:
        return "base_link"
    from .kinematics import inspect_urdf

    return inspect_urdf(urdf).base_link


def draft_yaml(doc: dict, notes: list[str]) -> str:
    head = [
        "# Contract draft written by `dataengine audit --draft-contract`.",
        "# Fill every `TODO:` value, then run `dataengine contract check` on this file.",
    ]
    head += [f"#   unmapped: {n}" for n in notes]
    return "\n".join(head) + "\n" + dump_yaml(doc)
