"""Inspect one episode in rerun: `dataengine view DATASET --episode K [--save FILE.rrd | --serve]`, or a source
episode before conversion: `dataengine view --source CONTRACT [SOURCE...] --episode K`.

Logged, on three timelines (`frame`, the row; `time`, a duration since the episode's first row; and
`source_frame`, the control step in the source episode, where the manifest's decisions live):
- cameras/<view>: the episode's video (an AV1 asset with a frame reference per row, nothing re-encoded) or,
  for a source episode, its compressed images;
- slots/<group>/<segment>/<component>/{state,action}: every unmasked canonical slot, grouped by segment so
  each segment's view overlays action on state;
- world/base (base pose), world/base/<arm>_eef (TCP in the base frame) as 3-D transforms, with trajectory
  line strips; robot/, the URDF the dataset carries, its joints driven by the joint states, its root link
  mounted on world/base);
- decisions: the retained range, the stationary trims and every defect interval with its reason code, as
  text on the source timeline and as 0/1 series.
A blueprint lays out cameras, the 3-D view, the decisions and one time-series view per segment.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dataengine.base.errors import EngineError
from dataengine.core.layout import Layout, canonical_layout
from dataengine.core.rotations import rot6d_to_matrix
from dataengine.dataset.format import CONTRACT


@dataclass
class EpisodeView:
    """What gets logged, independent of where it came from (a converted dataset or a source)."""

    name: str
    fps: float
    state: np.ndarray  # (N, 80)
    action: np.ndarray
    state_mask: np.ndarray  # (80,)
    action_mask: np.ndarray
    source_frames: np.ndarray  # (N,) control step in the source episode of each row
    source_total: int  # control steps in the source episode
    retained: tuple[int, int]
    trims: tuple[int, int]  # stationary prefix and suffix, frames
    findings: list[dict] = field(default_factory=list)  # {code, tier, message, intervals}
    status: str = "retained"
    videos: dict[str, bytes] = field(default_factory=dict)  # view -> mp4 of the rows (stream-copied clip)
    images: dict[str, list] = field(default_factory=dict)  # view -> per row (encoding, bytes | array)
    urdf: Path | None = None
    joint_slots: dict[int, str] = field(default_factory=dict)  # state slot -> URDF joint
    notes: list[str] = field(default_factory=list)  # said once by the CLI, and logged in the recording


def _joint_slots(contract, lay: Layout) -> dict[int, str]:
    from dataengine.contract.model import JointsField

    out = {}
    for f in contract.fields_by_role("state"):
        if isinstance(f, JointsField):
            names = f.urdf_joints or f.select.names or []
            start = lay.segment(f.target).start + f.offset
            out.update({start + k: n for k, n in enumerate(names)})
    return out


RERUN_CODECS = (
    "av1",
    "h264",
)  # what rerun's video assets decode (corpus.video.COPY_CODECS copies only these)


def from_dataset(root: Path, episode: int) -> EpisodeView:
    from adapters.video import codec_long_name, file_codec
    from dataengine.contract.loader import parse_contract_text
    from dataengine.dataset.meta import DatasetMeta, EpisodeRows, vectors
    from dataengine.dataset.video import clip

    ds = DatasetMeta(root)
    ep = ds.episode(episode)
    row = ds.retained_row(episode)
    t = EpisodeRows().read(ep, ["observation.state", "action"])
    state, action = vectors(t, "observation.state"), vectors(t, "action")
    prof = ds.profile
    a, b = int(row["retained_start"]), int(row["retained_stop"])
    videos = {}
    for view, span in ep.videos.items():  # the episode's frames only, not its whole packed file
        try:
            codec, _ = file_codec(span.path)
            if codec not in RERUN_CODECS:  # rerun would stop half-way with "unsupported codec"
                raise EngineError(
                    f"{span.path}: video codec {codec} ({codec_long_name(codec)}) is not one rerun plays "
                    f"({', '.join(RERUN_CODECS)}); convert the source again: the engine re-encodes such "
                    "streams to AV1"
                )
            videos[view] = clip(span.path, span.from_timestamp, ep.length, ds.fps)
        except EngineError:
            raise
        except Exception as e:  # PyAV raises many kinds for a damaged file: name it in one line
            raise EngineError(f"{span.path}: unreadable video ({type(e).__name__}: {e})") from None
    lay = canonical_layout()
    contract = parse_contract_text(ds.contract_text, str(ds.path(CONTRACT)), semantic=False)
    urdf = ds.path(prof.urdf["file"]) if prof.urdf else None
    return EpisodeView(
        name=f"{prof.name}/episode_{episode:06d}",
        fps=ds.fps,
        state=state,
        action=action,
        state_mask=prof.state_mask,
        action_mask=prof.action_mask,
        source_frames=np.arange(a, a + len(state)),
        source_total=int(row["source_frames"]),
        retained=(a, b),
        trims=(int(row["trim_prefix"] or 0), int(row["trim_suffix"] or 0)),
        findings=json.loads(row["findings"] or "[]"),
        videos=videos,
        urdf=urdf if urdf and urdf.is_file() else None,
        joint_slots=_joint_slots(contract, lay),
    )


def from_source(contract: Path, sources: list[Path] | None, episode: int) -> EpisodeView:
    """A source episode through pass 1's decisions (plus its camera frames), before anything is written."""
    from dataengine.contract import load_contract
    from dataengine.core.kinematics import resolve_urdf
    from dataengine.dataset.video import decode_frames
    from dataengine.episode.pipeline import process
    from dataengine.episode.sources import list_episodes

    lc = load_contract(contract)
    refs = list_episodes(lc, [s.resolve() for s in sources] if sources else None).refs
    if not 0 <= episode < len(refs):
        raise EngineError(
            f"{contract}: no source episode {episode} (the sources have {len(refs)}: 0..{len(refs) - 1})"
        )
    o = process(lc, refs[episode], with_images=True)
    c, d, ce = lc.contract, o.decision, o.canonical
    if ce is None:
        raise EngineError(
            f"{refs[episode].source}: episode {refs[episode].episode_id}: no canonical values to show "
            f"({d.reason}: {'; '.join(str(e) for e in o.raw.errors[:2])})"
        )
    n = len(ce.state)
    images: dict[str, list] = {}
    for cam in c.cameras:
        m, im = o.synced.cameras.get(cam.view), o.raw.images.get(cam.stream)
        if m is None or im is None:
            continue
        pos = m.index
        ok = pos >= 0
        frames, fmt = decode_frames(im, pos[ok]) if ok.any() else ([], "rgb24")
        it = iter(frames)
        images[cam.view] = [(fmt, next(it)) if good else None for good in ok]
    lay = canonical_layout()
    urdf = None
    if c.source.robot.urdf:
        try:
            urdf = resolve_urdf(c.source.robot.urdf, lc.base_dir)
        except Exception:
            urdf = None
    return EpisodeView(
        name=f"{c.name}/{refs[episode].episode_id}",
        fps=c.source.control_hz,
        state=ce.state,
        action=ce.action,
        state_mask=ce.state_mask,
        action_mask=ce.action_mask,
        source_frames=np.arange(n),
        source_total=n,
        retained=tuple(d.retained) if d.status == "retained" else (0, 0),
        trims=(d.trim_prefix, d.trim_suffix),
        findings=[f.as_dict() for f in d.findings],
        status=d.status,
        images=images,
        urdf=urdf,
        joint_slots=_joint_slots(c, lay),
    )


# --- logging ---------------------------------------------------------------------------------------------


def _slot_entities(lay: Layout) -> list[tuple[int, str, str]]:
    """(slot, segment entity, component) for every slot."""
    out = []
    for s in lay.segments:
        ent = "slots/" + s.name.replace(".", "/")
        for k in range(s.size):
            comp = s.components[k] if s.components else str(k)
            out.append((s.start + k, ent, comp))
    return out


def _intervals(findings: list[dict]) -> list[tuple[str, int, int, str, int]]:
    out = []
    for f in findings:
        for a, b in f.get("intervals") or []:
            out.append((f["code"], int(a), int(b), f.get("message", ""), int(f.get("tier", 0))))
    return out


def blueprint(v: EpisodeView, lay: Layout):
    import rerun.blueprint as rrb

    cams = [rrb.Spatial2DView(origin=f"cameras/{view}", name=view) for view in sorted({*v.videos, *v.images})]
    segs = [
        rrb.TimeSeriesView(origin="slots/" + s.name.replace(".", "/"), name=s.name)
        for s in lay.segments
        if v.state_mask[s.start : s.stop].any() or v.action_mask[s.start : s.stop].any()
    ]
    right = [
        rrb.Spatial3DView(origin="world", name="3-D"),
        rrb.TextLogView(origin="decisions", name="decisions"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*cams, name="cameras") if cams else rrb.TextLogView(origin="decisions"),
            rrb.Tabs(*segs, name="slots") if segs else rrb.TimeSeriesView(origin="slots"),
            rrb.Vertical(*right, rrb.TimeSeriesView(origin="decisions/frames", name="decisions (0/1)")),
            column_shares=[2, 3, 2],
        ),
        collapse_panels=True,
    )


def log_episode(v: EpisodeView, rec) -> None:
    import rerun as rr

    lay = canonical_layout()
    n = len(v.state)
    frame = np.arange(n)
    idx = _index(v, frame)
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    # cameras: the written AV1 file as an asset, one frame reference per row (nothing decoded or re-encoded)
    for view, data in sorted(v.videos.items()):
        try:
            asset = rr.AssetVideo(contents=data, media_type="video/mp4")
            ts = asset.read_frame_timestamps_nanos()
        except (OSError, RuntimeError, ValueError) as e:  # a damaged video: say which, in one line
            raise EngineError(f"{v.name}: camera {view}: unreadable video ({e})") from None
        rec.log(f"cameras/{view}", asset, static=True)
        m = min(len(ts), n)
        rec.send_columns(
            f"cameras/{view}",
            indexes=_index(v, frame[:m]),
            columns=rr.VideoFrameReference.columns_nanos(ts[:m]),
        )
    for view, frames in sorted(v.images.items()):  # a source episode: its decoded camera frames per row
        for k, item in enumerate(frames):
            if item is None:
                continue
            fmt, img = item
            _at(v, rec, k)
            rec.log(f"cameras/{view}", rr.Image(img, color_model="BGR" if fmt == "bgr24" else "RGB"))
    # slots, action overlaid on state
    for slot, ent, comp in _slot_entities(lay):
        for kind, x, m in (("state", v.state, v.state_mask), ("action", v.action, v.action_mask)):
            if m[slot]:
                rec.send_columns(
                    f"{ent}/{comp}/{kind}", indexes=idx, columns=rr.Scalars.columns(scalars=x[:, slot])
                )
    # 3-D: base pose in the world (relative to the first retained frame), TCPs in the base frame
    bp = lay.slice("body.base_pose")
    if v.state_mask[bp].all():
        xy, yaw = np.nan_to_num(v.state[:, bp][:, :2]), np.nan_to_num(v.state[:, bp][:, 2])
        tr = np.c_[xy, np.zeros(n)]
        rec.send_columns(
            "world/base", indexes=idx, columns=rr.Transform3D.columns(translation=tr, mat3x3=_yaw_mats(yaw))
        )
        rec.log("world/base_path", rr.LineStrips3D([tr]), static=True)
    for arm in ("left", "right"):
        ps, rs = lay.slice(f"{arm}.eef_pos"), lay.slice(f"{arm}.eef_rot6d")
        if not v.state_mask[ps].all():
            continue
        p = v.state[:, ps]
        ok = np.isfinite(p).all(axis=1) & np.isfinite(v.state[:, rs]).all(axis=1)
        r = np.tile(np.eye(3), (n, 1, 1))
        if v.state_mask[rs].all() and ok.any():
            r[ok] = rot6d_to_matrix(v.state[ok][:, rs])
        rows = np.flatnonzero(ok)
        rec.send_columns(
            f"world/base/{arm}_eef",
            indexes=_index(v, rows),
            columns=rr.Transform3D.columns(translation=p[ok], mat3x3=r[ok]),
        )
        rec.log(f"world/base/{arm}_eef/axes", rr.TransformAxes3D(axis_length=0.05), static=True)
        rec.log(f"world/base/{arm}_eef_path", rr.LineStrips3D([p[ok]]), static=True)
    _log_robot(v, rec)
    _log_decisions(v, rec)


def _index(v: EpisodeView, rows: np.ndarray) -> list:
    """The three timelines of the given rows."""
    import rerun as rr

    return [
        rr.TimeColumn("frame", sequence=rows),
        rr.TimeColumn("time", duration=rows / v.fps),
        rr.TimeColumn("source_frame", sequence=v.source_frames[rows]),
    ]


def _at(v: EpisodeView, rec, k: int) -> None:
    rec.set_time("frame", sequence=k)
    rec.set_time("time", duration=k / v.fps)
    rec.set_time("source_frame", sequence=int(v.source_frames[k]))


def _yaw_mats(yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    m = np.zeros((len(yaw), 3, 3))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2] = c, -s, s, c, 1.0
    return m


def _log_robot(v: EpisodeView, rec) -> None:
    """The URDF under robot/, its joints driven by the state's joint slots (one transform column per joint,
    computed by rerun's own URDF joint model), its root link mounted on world/base so it moves with the
    base pose (the URDF's root is the contract's base frame)."""
    import rerun as rr

    if v.urdf is None:
        return
    try:
        from rerun.urdf import UrdfTree

        _mesh_packages_on_path()
        # one path component: rerun escapes a prefix with slashes into a single name
        tree = UrdfTree.from_file_path(v.urdf, entity_path_prefix="robot")
        tree.log_urdf_to_recording(rec)
    except Exception as e:  # unsupported tags
        rec.log(
            "decisions",
            rr.TextLog(f"URDF {v.urdf.name} not shown: {type(e).__name__}: {e}", level="WARN"),
            static=True,
        )
        return
    missing, total = unresolved_meshes(v.urdf)
    if missing:  # an invisible robot otherwise: its links as lines between joint frames
        note = (
            f"URDF {v.urdf.name}: {len(missing)} of {total} meshes do not resolve (e.g. {missing[0]}): "
            "the links are drawn as lines between joint frames; put the mesh package on AMENT_PREFIX_PATH "
            "to see the meshes"
        )
        if note not in v.notes:
            v.notes.append(note)
        rec.log("decisions", rr.TextLog(note, level="WARN"), static=True)
        _log_skeleton(tree, rec)
    # a frame relation, not an entity pose: the URDF's link frames hang below the base entity's frame
    rec.log(
        "robot/mount",
        rr.Transform3D(parent_frame="tf#/world/base", child_frame=tree.root_link().name),
        static=True,
    )
    rows = np.arange(len(v.state))
    for slot, name in sorted(v.joint_slots.items()):
        if not v.state_mask[slot]:
            continue
        try:
            joint = tree.get_joint_by_name(name)
        except Exception:
            joint = None
        if joint is None:
            continue
        q = np.nan_to_num(v.state[:, slot]).astype(float).tolist()
        rec.send_columns(
            f"robot/joints/{name}",
            indexes=_index(v, rows),
            columns=joint.compute_transform_columns(q, clamp=False),
        )


def _log_skeleton(tree, rec) -> None:
    """Each joint as a line from its parent link's origin to the joint's origin, in the parent link's frame:
    static geometry that the joint transforms then move, like the meshes would be."""
    import rerun as rr

    for joint in tree.joints():
        xyz = [float(x) for x in joint.origin_xyz]
        path = f"robot/skeleton/{joint.name}"
        rec.log(path, rr.CoordinateFrame(joint.parent_link), static=True)
        rec.log(path, rr.LineStrips3D([[[0.0, 0.0, 0.0], xyz]], radii=0.01), static=True)
        rec.log(path, rr.Points3D([xyz], radii=0.015), static=True)


def unresolved_meshes(urdf: Path) -> tuple[list[str], int]:
    """(mesh filenames that resolve to no file, number of meshes), resolving as ROS does: package://PKG/...
    under AMENT_PREFIX_PATH's share/PKG or an enclosing directory named PKG; file:// and plain paths
    relative to the URDF."""
    import os
    import xml.etree.ElementTree as ET

    from dataengine.core.kinematics import urdf_text

    try:
        root = ET.fromstring(urdf_text(urdf))
    except (ET.ParseError, OSError):
        return [], 0
    names = sorted({m.get("filename", "") for m in root.iter("mesh") if m.get("filename")})
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]

    def found(name: str) -> bool:
        if name.startswith("package://"):
            pkg, _, rest = name[len("package://") :].partition("/")
            roots = [p / "share" / pkg for p in prefixes]
            roots += [a for a in Path(urdf).resolve().parents if a.name == pkg]
            return any((r / rest).is_file() for r in roots)
        path = Path(name[len("file://") :] if name.startswith("file://") else name)
        return (path if path.is_absolute() else Path(urdf).parent / path).is_file()

    return [n for n in names if not found(n)], len(names)


def _mesh_packages_on_path() -> None:
    """rerun resolves a URDF's package:// meshes through AMENT_PREFIX_PATH: add the example-robot-data
    wheel's prefix (Panda, Talos, ...), after whatever the user has there."""
    import os

    from dataengine.core.kinematics import KinematicsError, example_robot_data_root

    try:
        prefix = str(example_robot_data_root().parents[2])  # .../cmeel.prefix
    except KinematicsError:
        return
    have = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if prefix not in have:
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join([*have, prefix])


def _log_decisions(v: EpisodeView, rec) -> None:
    import rerun as rr

    a, b = v.retained
    lines = [(0, "INFO", f"{v.name}: {v.status}; source frames 0..{v.source_total}, retained {a}..{b}")]
    pre, suf = v.trims
    if pre:
        lines.append(
            (max(a - pre, 0), "INFO", f"t3_trim_prefix: {pre} stationary frames trimmed ({a - pre}..{a})")
        )
    if suf:
        lines.append((b, "INFO", f"t3_trim_suffix: {suf} stationary frames trimmed ({b}..{b + suf})"))
    for code, s, e, msg, tier in _intervals(v.findings):
        if code.startswith("t3_trim"):
            continue
        lines.append((s, "WARN" if tier < 3 else "INFO", f"{code} (tier {tier}) frames {s}..{e}: {msg}"))
    for f in v.findings:
        if not f.get("intervals"):
            lines.append(
                (0, "ERROR" if v.status != "retained" else "INFO", f"{f['code']}: {f.get('message', '')}")
            )
    for at, level, text in sorted(lines, key=lambda x: x[0]):
        rec.set_time("source_frame", sequence=int(at))
        rec.log("decisions", rr.TextLog(text, level=level))
    total = max(v.source_total, int(v.source_frames.max(initial=0)) + 1)
    steps = np.arange(total)
    series = {"retained": ((steps >= a) & (steps < b)).astype(float)}
    for code, s, e, _, _ in _intervals(v.findings):
        series.setdefault(code, np.zeros(total))[s:e] = 1.0
    for name, y in series.items():
        rec.send_columns(
            f"decisions/frames/{name}",
            indexes=[rr.TimeColumn("source_frame", sequence=steps)],
            columns=rr.Scalars.columns(scalars=y),
        )


def record(v: EpisodeView, path: Path | None = None):
    """A recording of the episode, saved to `path` when given: written under a temporary name and renamed
    when complete (the stream is flushed and disconnected then), so a failure leaves no partial file."""
    import rerun as rr

    from dataengine.base.atomic import commit, tmp_name

    rec = rr.RecordingStream("mmabc_dataengine", recording_id=v.name.replace("/", "_"))
    if path is None:
        log_episode(v, rec)
        return rec
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = tmp_name(path)
    try:
        rec.save(str(tmp), default_blueprint=blueprint(v, canonical_layout()))
        log_episode(v, rec)
        rec.flush()
        rec.disconnect()
        commit(tmp, path)
    except BaseException:
        rec.disconnect()  # the file sink lets go of the file before it is removed
        tmp.unlink(missing_ok=True)
        raise
    return rec


def start_server(path: Path, port: int):
    """A rerun server for a saved recording, on 127.0.0.1 only (rerun's server defaults to every
    interface). Keep the returned object alive to keep serving."""
    import rerun as rr

    return rr.server.Server(host="127.0.0.1", port=port, datasets={"episode": [str(path)]})


def serve_file(path: Path, port: int) -> None:
    import time

    server = start_server(path, port)
    print(
        f"serving {path} on 127.0.0.1:{port}; connect with `rerun rerun+http://127.0.0.1:{port}`; Ctrl-C stops"
    )
    try:
        while True:
            time.sleep(1)
    except KeyboardInterrupt:
        pass
    finally:
        del server
