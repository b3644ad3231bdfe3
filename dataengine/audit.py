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

from adapters import hdf5, lance_table, lerobot, mcap_msgs, rlds, ros, sniff, zarr_store
from adapters.ranges import saturated_columns
from adapters.types import AdapterError
from dataengine.base.errors import EngineError
from dataengine.base.yamlio import dump_yaml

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
    if sniff.detect(path) in ("rlds", "lance"):
        return sniff.detect(path)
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
    if recs:  # a folder of recordings: one per layout stands for its files, the draft globs them all
        kinds = {detect_format(r) for r in recs}
        if len(kinds) > 1:
            raise AuditError(f"{path}: holds recordings of several formats ({', '.join(sorted(kinds))})")
        groups = _layout_groups(recs, kinds.pop(), progress)
        main = max(groups, key=lambda g: len(groups[g]))  # the most files; a tie: the first listed
        a = audit_source(groups[main][0], progress)
        a["recordings"] = [str(r) for r in recs]
        a["folder"] = str(path)
        a["layouts"] = [
            {
                "files": [str(r) for r in files],
                "differs": _layout_diff(dict(sig), dict(main)),
                **({"unreadable": True} if UNREADABLE in dict(sig) else {}),
            }
            for sig, files in sorted(groups.items(), key=lambda g: g[0] != main)  # the audited one first
        ]
        return a
    fmt = detect_format(path)
    try:
        if fmt == "mcap":  # a ROS 2 recording goes on to adapters.ros; JSON/protobuf channels are read here
            from dataengine.episode.sources import require_for

            require_for(mcap_msgs, path)
            a = mcap_msgs.audit(path, progress)
        elif fmt in ros.FORMATS:
            a = ros.audit(path, progress)
        elif fmt == "lerobot":
            a = lerobot.audit(path, progress)
        elif fmt == "hdf5":
            a = hdf5.audit(path, progress)
        elif fmt == "rlds":
            a = rlds.audit(path, progress)
        elif fmt == "lance":
            from dataengine.base.extras import require

            require("lance", "auditing a Lance table")
            a = lance_table.audit(path, progress)
        else:
            a = zarr_store.audit(_zarr_root(path), progress)
    except AdapterError as e:
        raise AuditError(str(e)) from None
    a["format"] = fmt
    layout = known_layout(a)
    if layout is not None:
        a["layout"] = {"template": f"contracts/{layout[0]}.yaml", "what": layout[1]}
    for st in a["streams"]:
        if st.get("header_stamps_zero"):
            a.setdefault("notes", []).append(
                f"every header stamp of {st['name']} is 0: use `timestamp: receive` (its rate is the "
                "receive clock's)"
            )
    return a


def _layout_of(rec: Path, fmt: str) -> dict[str, str]:
    """What a recording holds, name -> type: topics and message types (from a bag's index), an HDF5 demo's
    datasets, or for the other formats the streams their audit lists."""
    try:
        if fmt in ros.FORMATS:
            return dict(ros.layout(rec))
        if fmt == "hdf5":
            return {k: f"{dt} {list(shape)}" for k, dt, shape in hdf5.layout(rec)}
    except AdapterError as e:
        raise AuditError(str(e)) from None
    return {st["name"]: f"{st['type']} {st.get('shape')}" for st in audit_source(rec)["streams"]}


UNREADABLE = ""  # the layout key of a recording that cannot be read (no stream is named "")


def _layout_groups(recs: list[Path], fmt: str, progress=None) -> dict[tuple, list[Path]]:
    """Recordings by layout, in listing order."""
    groups: dict[tuple, list[Path]] = {}
    for k, r in enumerate(recs):
        try:
            lay = _layout_of(r, fmt)
        except AuditError as e:  # one damaged file is a layout of its own, not the end of the audit
            lay = {UNREADABLE: str(e).replace(f"{r}: ", "")}
        groups.setdefault(tuple(sorted(lay.items())), []).append(r)
        if progress:
            progress(k + 1, len(recs))
    return groups


def _layout_diff(other: dict[str, str], main: dict[str, str], limit: int = 3) -> str:
    """How a layout differs from the audited one: `/arm is acme/Arm, not sensor_msgs/msg/JointState; no
    /odom; adds /imu (sensor_msgs/msg/Imu)`; empty for the audited layout itself."""
    if UNREADABLE in other:
        return other[UNREADABLE]
    out = [f"{n} is {other[n]}, not {main[n]}" for n in sorted(main) if n in other and other[n] != main[n]]
    out += [f"no {n}" for n in sorted(main) if n not in other]
    out += [f"adds {n} ({other[n]})" for n in sorted(other) if n not in main]
    return "; ".join(out[:limit]) + (f"; and {len(out) - limit} more" if len(out) > limit else "")


def layout_notes(audit: dict) -> list[str]:
    """One line per recording layout other than the audited one, naming its files and how it differs."""
    lays = audit.get("layouts") or []
    if len(lays) < 2:
        return []
    first = Path(lays[0]["files"][0]).name
    out = []
    for lay in lays[1:]:
        names = [Path(f).name for f in lay["files"]]
        shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
        verb = "has" if len(names) == 1 else "have"
        if lay.get("unreadable"):
            out.append(
                f"{len(names)} of {len(audit['recordings'])} recordings cannot be read: {shown} ({lay['differs']})"
            )
            continue
        out.append(
            f"{len(names)} of {len(audit['recordings'])} recordings {verb} another layout than {first}: "
            f"{shown} ({lay['differs']}); a contract for {first} does not read them"
        )
    return out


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
    from dataengine.core.kinematics import inspect_urdf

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
    clipped = saturated_columns(rng)
    hit = [k for k in idx if k in clipped]
    said = ""
    if hit:  # a clip at +-100 is a normalised unit, however far past 2 pi it reaches: never degrees
        label = names[hit[0]] if names and hit[0] < len(names) else f"column {hit[0]}"
        more = f" (and {len(hit) - 1} more)" if len(hit) > 1 else ""
        said = f"{label}{more} {clipped[hit[0]]}: normalised units or raw counts, not degrees or radians"
        if 2 * len(hit) >= len(idx):
            return _todo(
                f"normalised ({said}: a contract must state a calibration to the joints' physical range)"
            )
        said = f"; {said}: map it by hand (a gripper?)"  # one such column among joints: the others decide
    picked = [names[k] for k in idx] if names else None
    assumed = ""
    if picked is None and limits:  # unnamed columns: the URDF's limited joints in its order, said so
        order = [n for n, (_lo, _hi, jtype) in limits.items() if jtype == "revolute"][: len(idx)]
        if len(order) == len(idx):
            picked, assumed = order, f"; columns taken as {order[0]}..{order[-1]} in URDF order"
    keep = [j for j, k in enumerate(idx) if k not in clipped]
    unit, why = suggest_joint_unit(
        [rng["min"][idx[j]] for j in keep],
        [rng["max"][idx[j]] for j in keep],
        [picked[j] for j in keep] if picked else None,
        limits,
    )
    why += assumed + said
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


def _insert_after(f: dict, key: str, **items) -> None:
    """Put `items` into f right after `key` (a draft reads in the order a contract is written)."""
    out = {}
    for k, v in f.items():
        if k not in items:
            out[k] = v
        if k == key:
            out.update(items)
    f.clear()
    f.update(out)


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

    from dataengine.base.paths import contracts_dir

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


def _files_pattern(audit: dict, src: Path, contract_dir: Path) -> str:
    """The source's `files` entry, relative to the contract."""
    rel = Path(os.path.relpath(src, contract_dir.resolve())).as_posix()
    if audit.get("folder"):  # every recording in the folder, by the pattern they share
        suffixes = {Path(r).suffix for r in audit["recordings"]}
        rel = f"{rel}/*{suffixes.pop()}" if len(suffixes) == 1 else f"{rel}/*"
    return rel


def _pinned_source(audit: dict, src: Path, rel: str) -> dict:
    """The source section's format, files and content hash (the plan refuses other files under this name),
    over exactly what `files` resolves to: a folder's recordings, not its LICENSE beside them."""
    from dataengine.passes.provenance import files_of, hash_files, pin_of

    pinned = [Path(r).resolve() for r in audit["recordings"]] if audit.get("folder") else [src]
    pinned_files = sorted({f for r in pinned for f in files_of(r)})
    return {"format": audit["format"], "files": [rel], "sha256": pin_of(hash_files(pinned_files, {}))}


def _ros_clock(s: dict) -> tuple[float | None, str]:
    """The clock the engine uses: the header's, unless the messages have none (or it is all 0)."""
    if s.get("header_rate_hz"):
        return s["header_rate_hz"], "header clock"
    if s.get("header_stamps_zero"):
        return s.get("rate_hz"), "receive clock; every header stamp is 0"
    return s.get("rate_hz"), "receive clock"


def _odometry_fields(name: str, used: set[str]) -> list[dict]:
    return [
        {
            "name": _unique("base_twist", used),
            "kind": "base_velocity",
            "role": "state",
            "stream": name,
            "linear": {"path": "twist.twist.linear", "unit": _todo("m/s (REP 103)")},
            "angular": {"path": "twist.twist.angular", "unit": _todo("rad/s (REP 103)")},
            "frame": "base",
        },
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
        },
    ]


def _twist_command_field(name: str, t: str, used: set[str]) -> dict:
    """A (stamped) Twist: the base velocity command, held between messages; a bare Twist has no header."""
    base = "twist." if t.endswith("TwistStamped") else ""
    return {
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


def _pose_stamped_field(name: str, side: str | None, used: set[str]) -> dict:
    return {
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
        "frame": {"parent": _todo("base_link (the canonical frame) | a frame under `frames:`")},
    }


def _ros_streams(audit: dict, limits: dict, used: set[str], notes: list[str], language: dict):
    """Each ROS stream by its message type: (fields, cameras, language, rates of the streams that could be
    the control stream as (what, rate, clock))."""
    fields: list[dict] = []
    cameras: list[dict] = []
    rates: list[tuple] = []
    for s in audit["streams"]:
        name, t = s["name"], s["type"]
        if s["count"] == 0:
            notes.append(f"{name} ({t}): no messages")
            continue
        side = _side(name)
        clock = _ros_clock(s)
        if t.endswith("JointState"):
            rates.append(("joint states", *clock))
            fields += _joint_state_fields(s, side, limits, used, notes)
        elif t.endswith("nav_msgs/msg/Odometry"):
            rates.append(("odometry", *clock))
            fields += _odometry_fields(name, used)
        elif t.endswith("geometry_msgs/msg/Twist") or t.endswith("TwistStamped"):
            fields.append(_twist_command_field(name, t, used))
        elif t.endswith("PoseStamped"):
            fields.append(_pose_stamped_field(name, side, used))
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
            got = _vendor_fields(s, limits, used)
            if got:
                rates.append(("commands" if got[0]["role"] == "action" else "state", *clock))
                fields += got
            else:
                notes.append(f"{name} ({t}): not mapped")
    return fields, cameras, language, rates


def _ros_timing_and_roles(audit: dict, fields: list[dict], notes: list[str]) -> None:
    """Receive time for streams whose header stamps are all 0; commands as the state when nothing is
    measured."""
    for f in fields:  # a stream whose header stamps are all 0 has only the receive clock
        if next(s for s in audit["streams"] if s["name"] == f["stream"]).get("header_stamps_zero"):
            _insert_after(f, "stream", timestamp="receive")
    if fields and all(f["role"] == "action" and f["kind"] in ("joints", "gripper") for f in fields):
        for f in fields:  # nothing measured to sync to: the commands stand for the state
            f["role"] = "state"
            f.pop("action", None)
        notes.append(
            "no stream holds the robot's state (JointState, odometry, a pose): the commands are mapped "
            "as the state, with control.action_source: next_state (action[t] = state[t+1]); right where "
            "they are the measured positions republished (a puppet or teleop recording): check that"
        )


def _ros_control_hz(rates: list[tuple]) -> str | None:
    order = ("joint states", "state", "odometry", "commands")  # the control stream, when there is one
    for what, rate, clock in sorted(rates, key=lambda r: order.index(r[0])):
        if rate:
            return _todo(f"{rate:.3g} (the {what} rate on the {clock})")
    return None


def _lerobot_joints_field(s: dict, role: str, limits: dict, used: set[str], notes: list[str]) -> dict:
    from adapters.lerobot import feature_names

    name = s["name"]
    width = int(s["shape"][0])
    cols = list(range(min(width, 7)))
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
    if width > 7:
        notes.append(f"{name}: {width} values; map the remaining ones with more fields")
    return f


def _lerobot_streams(audit: dict, limits: dict, used: set[str], notes: list[str], source: dict):
    """LeRobot: the source's time and episode keys (into `source`), the videos as cameras, the state and
    action features by name; (fields, cameras, language)."""
    source.update(
        revision=_todo(f"pin the dataset revision (codebase {audit['codebase_version']})"),
        time_key="timestamp",
        time_unit="s",
        schema_version=audit["codebase_version"],
        episodes={"mode": "per_group"},
    )
    if audit.get("video_path"):  # the videos are elsewhere than info.json says: where the audit found them
        source["video_path"] = audit["video_path"]
    fields: list[dict] = []
    cameras: list[dict] = []
    no_files = _videos_without_files(audit)
    picked, also = _lerobot_state_action(audit["streams"])
    for s in audit["streams"]:
        name, t = s["name"], s["type"]
        if t == "video":
            if name in no_files:
                notes.append(f"{name}: a video feature with no files on disk: not offered as a camera")
                continue
            cameras.append(
                {"view": _todo("primary | wrist_left | wrist_right"), "stream": name, "encoding": "video"}
            )
        elif name in picked:
            fields.append(_lerobot_joints_field(s, picked[name], limits, used, notes))
        elif name not in INDEX_COLUMNS:
            notes.append(also.get(name, f"{name} ({t}): not mapped"))
    return fields, cameras, {"source": "metadata", "key": "task"}


def _array_streams(audit: dict, limits: dict, used: set[str], notes: list[str], source: dict) -> list[dict]:
    """HDF5, zarr: per-group episodes, a scalar time array as the time key, and the arrays by name."""
    source["episodes"] = {"mode": "per_group"}
    times = [
        s["name"] for s in audit["streams"] if s["name"].rsplit("/", 1)[-1] in ("timestamp", "time", "t")
    ]
    if times and audit["streams"][[s["name"] for s in audit["streams"]].index(times[0])]["shape"] in (
        [],
        [1],
    ):
        source.update(time_key=times[0], time_unit=_todo("s | ms | us | ns"))
    return _grid_fields(audit, limits, used, notes)


def _robot_section(urdf: Path | None, contract_dir: Path, fields: list[dict]) -> dict:
    robot: dict = {"name": _todo("robot name"), "embodiment": _todo("profile id")}
    if urdf is not None:
        robot["urdf"] = Path(os.path.relpath(Path(urdf).resolve(), contract_dir.resolve())).as_posix()
    if any(f["kind"] in ("base_velocity", "base_pose") for f in fields):
        robot["base"] = _todo("differential | omni | legged | fixed")
    return robot


def draft_contract(audit: dict, contract_dir: Path, urdf: Path | None = None) -> tuple[dict, list[str]]:
    """A contract dict for one audited source, plus notes on streams left unmapped. With a URDF, joint
    units are suggested from its limits and the draft points at it."""
    fmt = audit["format"]
    src = Path(audit.get("folder") or audit["path"]).resolve()
    rel = _files_pattern(audit, src, contract_dir)
    limits = urdf_limits(urdf)
    fields: list[dict] = []
    cameras: list[dict] = []
    used: set[str] = set()
    notes: list[str] = layout_notes(audit)  # the draft follows the audited recording's layout
    language: dict = {  # training needs an instruction; only a person knows it when no stream holds one
        "source": "constant",
        "value": _todo(
            "the instruction every episode shares (or source: none, tiers: {require_language: false})"
        ),
    }
    control_hz: object = _todo("control rate in Hz")
    source = _pinned_source(audit, src, rel)
    layout = known_layout(audit)
    if layout is not None and fmt in (
        "hdf5",
        "rlds",
    ):  # arrays only a template can name (robosuite's `states`)
        return _from_template(layout[0], source, src.stem), notes
    if fmt == "mcap" and any(s.get("message_encoding") in ("json", "protobuf") for s in audit["streams"]):
        fields, cameras, rates = _mcap_fields(audit, limits, used, notes)
        for what, rate in rates:
            if rate:
                control_hz = _todo(f"{rate:.3g} (the {what} rate on the messages' own clock)")
                break
    elif fmt in ros.FORMATS:
        fields, cameras, language, rates = _ros_streams(audit, limits, used, notes, language)
        _ros_timing_and_roles(audit, fields, notes)
        control_hz = _ros_control_hz(rates) or control_hz
    elif fmt == "lerobot":
        control_hz = float(audit["fps"])
        fields, cameras, language = _lerobot_streams(audit, limits, used, notes, source)
    elif fmt == "rlds":
        control_hz = _todo("control rate in Hz (RLDS stores none: see the dataset documentation)")
        source["episodes"] = {"mode": "per_group"}
        fields, cameras, language = _rlds_fields(audit, limits, used, notes, language)
    else:  # hdf5, zarr: arrays whose meaning the names suggest, and only the dataset's docs confirm
        control_hz = _todo("control rate in Hz (the file stores none: see the dataset documentation)")
        fields = _array_streams(audit, limits, used, notes, source)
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
    source.update(control_hz=control_hz, robot=_robot_section(urdf, contract_dir, fields))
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


COMMAND = re.compile(r"cmd|command|target|goal", re.I)


def _vendor_fields(s: dict, limits: dict, used: set[str]) -> list[dict]:
    """A message type the draft does not know (a vendor's JointGroupCommand, an ArmState): its numeric
    arrays named like joints or commands (`cmd`, `joint_pos`) as joints, targets when the topic or the
    field says command; a single command value whose message names a gripper (`name: gripper`) as the
    gripper. Anything else stays a note."""
    name = s["name"]
    command = bool(COMMAND.search(name))
    labels = " ".join((s.get("labels") or {}).values())
    timestamp = {} if s.get("has_header") else {"timestamp": "receive"}
    out = []
    for g in s.get("ranges", []):
        if g.get("names") is not None:  # the scalar fields of a (sub-)message
            if len(g["names"]) == 1 and command and re.search(r"gripper|finger", labels + name, re.I):
                lo, hi = g["min"][0], g["max"][0]
                path = f"{g['path']}.{g['names'][0]}" if g["path"] else g["names"][0]
                out.append(
                    {
                        "name": _unique(_ident(name), used),
                        "kind": "gripper",
                        "role": "action",
                        "stream": name,
                        **timestamp,
                        "path": path,
                        "unit": _todo("m (closed and open are in this unit) | rad | count"),
                        "closed": _todo(
                            f"{lo:.6g} (the smallest value recorded, if it grows as it opens) | {hi:.6g}"
                        ),
                        "open": _todo(f"{hi:.6g} (the largest value recorded) | {lo:.6g}"),
                        "target": _todo("right.gripper | left.gripper"),
                        "action": {"type": "joint_target"},
                    }
                )
            continue
        leaf = g["path"].rsplit(".", 1)[-1]
        cmd = command or bool(COMMAND.search(leaf))
        joints = JOINT_KEY.search(leaf) or "position" in leaf.lower()
        if not (cmd or joints) or NOT_JOINTS.search(leaf) or VELOCITY_KEY.search(leaf):
            continue
        cols = list(range(min(len(g["min"]), ARM_WIDTH)))
        f = {
            "name": _unique(_ident(name), used),
            "kind": "joints",
            "role": "action" if cmd else "state",
            "stream": name,
            **timestamp,
            "path": g["path"],
            "select": {"indices": cols},
            "unit": _unit_todo(g, cols, None, limits, "rad | deg | m"),
            "target": _todo("right.joints | left.joints | ..."),
        }
        if cmd:
            f["action"] = {"type": _todo("joint_target (a position command) | velocity | delta")}
        out.append(f)
    return out


ACTION_TOPIC = re.compile(r"(action|cmd|command|target|goal)", re.I)
JOINT_ARRAY = re.compile(r"(^|\.)(position|positions|joint_positions|qpos|q)$")


def _mcap_camera(s: dict) -> dict:
    raw = "format" not in {f["path"] for f in s.get("fields", [])} and s.get("encoding") != "jpeg"
    video = str(s.get("encoding", "")).lower() in ("h264", "h265")  # CompressedVideo chunks
    return {
        "view": _todo("primary | wrist_left | wrist_right"),
        "stream": s["name"],
        "encoding": "video" if video else "raw" if raw else "jpeg",
        **({} if s.get("has_header") else {"timestamp": "receive"}),
    }


def _mcap_pose_field(name: str, stamp: dict, action: bool, path: str, orient: str, used: set[str]) -> dict:
    """A {position, orientation} sub-message pair: an EEF pose (or pose target, on a command topic)."""
    side = _side(name)
    return {
        "name": _unique(_ident(name), used),
        "kind": "pose",
        "role": "action" if action else "state",
        "stream": name,
        **stamp,
        "target": f"{side}.eef" if side else _todo("right.eef | left.eef"),
        "position": {"path": path, "unit": _todo("m | mm")},
        "orientation": {
            "path": orient,
            "rotation": {"convention": "quat", "order": "xyzw"},
        },
        "frame": {"parent": _todo("base_link (the canonical frame) | a frame under `frames:`")},
        **({"action": {"type": _todo("pose_target | delta")}} if action else {}),
    }


def _mcap_joints_field(
    name: str, stamp: dict, action: bool, g: dict, names: list[str] | None, limits: dict, used: set[str]
) -> dict:
    """An array of positions: by name where the message lists them, else by index; its first ARM_WIDTH."""
    side = _side(name)
    cols = list(range(min(len(g["min"]), ARM_WIDTH)))
    f = {
        "name": _unique(_ident(name), used),
        "kind": "joints",
        "role": "action" if action else "state",
        "stream": name,
        **stamp,
        "path": g["path"],
        "select": {"names": names[: len(cols)]} if names else {"indices": cols},
        "unit": _unit_todo(g, cols, names, limits, "rad | deg | m"),
        "target": f"{side}.joints" if side else _todo("right.joints | left.joints | body.torso | ..."),
    }
    if action:
        f["action"] = {"type": "joint_target"}
    return f


def _mcap_fields(audit: dict, limits: dict, used: set[str], notes: list[str]):
    """Streams of a JSON/protobuf MCAP by what their schema fields and names say: an array of positions
    with a name list (by name) or on an arm-like topic (by index) as joints, a {position, orientation} pair
    as a pose, camera messages as cameras. Grippers, single values and the rest are notes to map by hand."""
    fields: list[dict] = []
    cameras: list[dict] = []
    rates: list[tuple[str, float | None]] = []
    for s in audit["streams"]:
        name, t = s["name"], s["type"]
        if s["count"] == 0:
            notes.append(f"{name} ({t}): no messages")
            continue
        if s.get("message_encoding") not in ("json", "protobuf", "cdr"):
            notes.append(f"{name} ({t}): message encoding {s.get('message_encoding')!r} is not read")
            continue
        if s.get("image"):
            cameras.append(_mcap_camera(s))
            continue
        stamp = {} if s.get("has_header") else {"timestamp": "receive"}
        if s.get("static"):
            stamp = {**stamp, "sync": "hold"}
        action = bool(ACTION_TOPIC.search(name))
        groups = {g["path"]: g for g in s.get("ranges", [])}
        mapped = False
        for path, g in groups.items():
            width = len(g["min"])
            if g.get("names") is not None:  # scalars of one sub-message
                orient = path.rsplit(".", 1)[0] + ".orientation" if "." in path else "orientation"
                if path.endswith("position") and g["names"] == ["x", "y", "z"] and orient in groups:
                    fields.append(_mcap_pose_field(name, stamp, action, path, orient, used))
                    mapped = True
                continue
            names = (s.get("name_lists") or {}).get(path.rpartition(".")[0])
            if not JOINT_ARRAY.search(path) or width < 2 or NOT_JOINTS.search(name + " " + path):
                continue
            if names is None and not re.search(r"(arm|joint)", name + path, re.I):
                continue
            f = _mcap_joints_field(name, stamp, action, g, names, limits, used)
            if not action:
                vel = groups.get(path.rpartition(".")[0] + ".velocity" if "." in path else "velocity")
                if vel is not None and len(vel["min"]) == width:
                    f["velocity"] = {"path": vel["path"], "unit": _todo("rad/s | deg/s")}
                rates.append(("joint state", s.get("header_rate_hz") or s.get("rate_hz")))
            if width > ARM_WIDTH:
                notes.append(f"{name}: {width} values at {path}; the draft maps the first {ARM_WIDTH}")
            fields.append(f)
            mapped = True
        if not mapped:
            what = ", ".join(f"{p} ({len(g['min'])})" for p, g in groups.items()) or "no numeric values"
            notes.append(f"{name} ({t}): {what}: map it by hand")
    return fields, cameras, rates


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


STATE_NAME = re.compile(
    r"(^|[._/])(state|states|qpos|joint_?pos\w*|joint_?positions?)$|^observation\.joints?", re.I
)
ACTION_NAME = re.compile(r"(^|[._/])(action|actions)$|[._](cmd|command)s?$", re.I)
INDEX_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


def _lerobot_state_action(streams: list[dict]) -> tuple[dict[str, str], dict[str, str]]:
    """Feature -> role for the state and the action a LeRobot dataset records, by name (`observation.state`,
    `state`, `qpos`, `observation.joint_positions`; `action`, `actions`, `*_cmd`), one of each; of several
    states, the one as wide as the action is its pair. And a note for each other feature named so."""
    vec = [
        s
        for s in streams
        if s["type"] != "video"
        and len(s.get("shape") or []) == 1
        and s["name"] not in INDEX_COLUMNS
        and _numeric(s["type"])
    ]
    acts = [s for s in vec if ACTION_NAME.search(s["name"])]
    states = [s for s in vec if STATE_NAME.search(s["name"]) and s not in acts]
    action = min(acts, key=lambda s: (s["name"] != "action", acts.index(s)), default=None)
    state = min(
        states,
        key=lambda s: (
            action is not None and s["shape"] != action["shape"],
            s["name"] != "observation.state",
            states.index(s),
        ),
        default=None,
    )
    picked = {s["name"]: role for s, role in ((state, "state"), (action, "action")) if s is not None}
    also = {}
    for s in states + acts:
        if s["name"] not in picked:
            role = "state" if s in states else "action"
            chosen = state if role == "state" else action
            also[s["name"]] = (
                f"{s['name']} ({s['type']} {s['shape']}): named like a {role}, as is {chosen['name']}, which "
                "the draft maps: map this one by hand if it is another part of the robot"
            )
    return picked, also


def _numeric(dtype: str) -> bool:
    try:
        return bool(np.issubdtype(np.dtype(dtype), np.number))
    except TypeError:
        return False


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
    from dataengine.core.kinematics import inspect_urdf

    return inspect_urdf(urdf).base_link


def draft_yaml(doc: dict, notes: list[str]) -> str:
    head = [
        "# Contract draft written by `dataengine audit --draft-contract`.",
        "# Fill every `TODO:` value, then run `dataengine contract check` on this file.",
    ]
    head += [f"#   note: {n}" for n in notes]
    return "\n".join(head) + "\n" + dump_yaml(doc)
