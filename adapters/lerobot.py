"""LeRobot datasets, codebase v2.1 (one parquet and one MP4 per episode) and v3.0 (episodes packed into
shared files, located through `meta/episodes/*.parquet`).

Episodes come from the metadata. Everything the metadata promises is checked against what is on disk:
missing data or video files and row counts that disagree become errors, for the episode concerned or, for
dataset-wide counts, in `dataset_problems`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .grid import row_times_ns, select
from .ranges import RangeAccumulator, is_low_dim
from .types import (
    AdapterError,
    EpisodeError,
    EpisodeRef,
    ImageRef,
    ImageStream,
    RawEpisode,
    RawStream,
    ReadOptions,
    StreamRequest,
)


def _info(root: Path) -> dict:
    p = root / "meta" / "info.json"
    try:
        return json.loads(p.read_text())
    except OSError:
        raise AdapterError(f"{root}: not a LeRobot dataset (no meta/info.json)") from None
    except ValueError as e:
        raise AdapterError(f"{p}: invalid JSON: {e}") from None


def version(root: Path) -> str:
    return str(_info(root).get("codebase_version", "?"))


def _episode_rows(root: Path, info: dict) -> list[dict]:
    import pyarrow.parquet as pq

    if str(info.get("codebase_version", "")).startswith("v2"):
        p = root / "meta" / "episodes.jsonl"
        if not p.is_file():
            raise AdapterError(f"{root}: meta/episodes.jsonl is missing")
        return [json.loads(line) for line in p.read_text().splitlines() if line.strip()]
    files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    if not files:
        raise AdapterError(f"{root}: meta/episodes/chunk-*/file-*.parquet is missing")
    rows: list[dict] = []
    for f in files:
        t = pq.ParquetFile(f).read(columns=[c for c in pq.read_schema(f).names if not c.startswith("stats/")])
        rows.extend(t.to_pylist())
    return sorted(rows, key=lambda r: r["episode_index"])


def _tasks(root: Path, info: dict) -> dict[int, str]:
    import pyarrow.parquet as pq

    if str(info.get("codebase_version", "")).startswith("v2"):
        p = root / "meta" / "tasks.jsonl"
        if not p.is_file():
            return {}
        rows = [json.loads(x) for x in p.read_text().splitlines() if x.strip()]
        return {int(r["task_index"]): r["task"] for r in rows}
    p = root / "meta" / "tasks.parquet"
    if not p.is_file():
        return {}
    rows = pq.ParquetFile(p).read().to_pylist()
    return {int(r["task_index"]): r.get("task", r.get("__index_level_0__")) for r in rows}


def feature_names(feature: dict) -> list[str] | None:
    """A feature's per-value names: LeRobot writes them as a list, a list of lists or {"motors": [...]};
    the early RoboCOIN release spells the key `name`. A feature with `field_descriptions` (AgiBot World
    2026: named blocks whose positions change from archive to archive) is named by them instead, value k
    of block `state/end/position` as `state/end/position[k]`, so a contract reads each archive's own map.
    Raises ValueError on a map that does not fit the feature."""
    if isinstance(feature.get("field_descriptions"), dict):
        return described_names(feature["field_descriptions"], (feature.get("shape") or [None])[0])
    names = feature.get("names", feature.get("name"))
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    if names and isinstance(names[0], list):
        names = names[0]
    return [str(n) for n in names] if isinstance(names, list) else None


def described_names(blocks: dict, width: int | None) -> list[str]:
    """Per-value names from `field_descriptions` ({block: {dimensions, indices, description}}). `indices`
    lists the block's positions, or gives them as a half-open [start, end] pair (both spellings are in
    third-party readers of the release); a zero-width block names nothing. Every position is named once."""
    size = int(width) if width else 0
    named: dict[int, str] = {}
    for block, d in blocks.items():
        dims = int(d.get("dimensions", len(d.get("indices") or [])))
        pos = _block_positions(block, d.get("indices"), dims)
        size = max(size, max(pos, default=-1) + 1) if not width else size
        for k, i in enumerate(pos):
            if not 0 <= i < size:
                raise ValueError(
                    f"field_descriptions {block!r}: index {i} is outside the feature's {size} values"
                )
            if i in named:
                raise ValueError(
                    f"field_descriptions {block!r} and {named[i].rsplit('[', 1)[0]!r} both claim value {i}"
                )
            named[i] = f"{block}[{k}]"
    return [named.get(i, f"[{i}]") for i in range(size)]


def _block_positions(block: str, idx, dims: int) -> list[int]:
    if dims == 0:
        return []
    if isinstance(idx, str) and ":" in idx:  # "2:8"
        a, b = (int(x) for x in idx.split(":"))
        idx = [a, b]
    if not isinstance(idx, list) or not all(isinstance(i, int) for i in idx):
        raise ValueError(f"field_descriptions {block!r}: indices {idx!r} are not a list of integers")
    consecutive = all(b == a + 1 for a, b in zip(idx, idx[1:], strict=False))
    if len(idx) == dims and (consecutive or not (len(idx) == 2 and idx[1] - idx[0] == dims)):
        return list(idx)
    if len(idx) == 2 and idx[1] - idx[0] == dims:  # half-open [start, end]
        return list(range(idx[0], idx[1]))
    raise ValueError(f"field_descriptions {block!r}: indices {idx} do not give its {dims} dimensions")


def frame_shape(root: Path, key: str) -> tuple[int, int] | None:
    """(height, width) that info.json declares for a video feature, or None when it declares none."""
    try:
        shape = _info(root)["features"][key].get("shape") or []
    except (AdapterError, KeyError, AttributeError):
        return None
    return (int(shape[0]), int(shape[1])) if len(shape) >= 2 else None


def video_keys(info: dict) -> list[str]:
    return [k for k, v in info.get("features", {}).items() if v.get("dtype") == "video"]


def _data_path(root: Path, info: dict, row: dict) -> Path:
    chunks = int(info.get("chunks_size", 1000))
    if _v2(info):
        ep = int(row["episode_index"])
        return root / info["data_path"].format(episode_chunk=ep // chunks, episode_index=ep)
    return root / info["data_path"].format(
        chunk_index=row["data/chunk_index"], file_index=row["data/file_index"]
    )


def _video_path(
    root: Path, info: dict, row: dict, key: str, template: str | None = None
) -> tuple[Path, float]:
    """The episode's file of video `key` and where its frames start in it. `template`: the contract's
    `source.video_path`, for a dataset whose files are not where its info.json says."""
    template = template or info["video_path"]
    fields = _video_fields(info, row, key)
    try:
        rel = template.format(**fields)
    except (KeyError, IndexError, ValueError) as e:
        raise AdapterError(
            f"{root}: video path template {template!r}: {type(e).__name__}: {e} (the fields of a "
            f"{info.get('codebase_version')} dataset: {', '.join(fields)})"
        ) from None
    start = 0.0 if _v2(info) else float(row.get(f"videos/{key}/from_timestamp", 0.0))
    return root / rel, start


def _v2(info: dict) -> bool:
    return str(info.get("codebase_version", "")).startswith("v2")


def _video_fields(info: dict, row: dict, key: str) -> dict:
    ep = int(row["episode_index"])
    if _v2(info):
        return {
            "episode_chunk": ep // int(info.get("chunks_size", 1000)),
            "video_key": key,
            "episode_index": ep,
        }
    return {
        "video_key": key,
        "chunk_index": row[f"videos/{key}/chunk_index"],
        "file_index": row[f"videos/{key}/file_index"],
        "episode_index": ep,
    }


def near_miss(root: Path, template: str, missing: Path) -> tuple[str, str] | None:
    """A missing video file found after all where one literal folder of the template is named otherwise
    (`video/` for `videos/`, as hand-copied sets have it): (where it is, the template that finds it)."""
    parts = template.split("/")
    if not missing.is_relative_to(root):  # a template of the source's own that leaves it: not looked for
        return None
    rel = missing.relative_to(root).parts
    if len(rel) != len(parts):
        return None
    for i, comp in enumerate(parts[:-1]):
        if "{" in comp:
            continue
        parent = root.joinpath(*rel[:i])
        try:
            names = sorted(d.name for d in parent.iterdir() if d.is_dir() and d.name != comp)
        except OSError:
            continue
        for name in names:
            found = parent / name / Path(*rel[i + 1 :])
            if found.is_file():
                return found.relative_to(root).as_posix(), "/".join([*parts[:i], name, *parts[i + 1 :]])
    return None


def _missing_video(root: Path, template: str, path: Path, overridden: bool) -> str:
    """The clause after "missing" that says where the file is after all, and what to set."""
    hit = None if overridden else near_miss(root, template, path)
    if hit is None:
        return ""
    found, fix = hit
    return f' (found at {found}: set `source.video_path: "{fix}"` in the contract)'


# how datasets spell a codec in info.json's video.codec, against FFmpeg's name of the format
CODEC_ALIASES = {
    "avc1": "h264",
    "avc": "h264",
    "libx264": "h264",
    "h265": "hevc",
    "hvc1": "hevc",
    "hev1": "hevc",
    "libx265": "hevc",
    "av01": "av1",
    "libsvtav1": "av1",
    "libaom-av1": "av1",
    "libdav1d": "av1",
    "mp4v": "mpeg4",
    "vp09": "vp9",
    "libvpx-vp9": "vp9",
}


def declared_codec(info: dict, key: str) -> str | None:
    c = ((info.get("features", {}).get(key) or {}).get("info") or {}).get("video.codec")
    return None if c in (None, "") else CODEC_ALIASES.get(str(c).lower(), str(c).lower())


def _snap_to_frames(ts: np.ndarray, fps: float) -> np.ndarray:
    """LeRobot stores `timestamp` as float32 seconds, nominally frame_index / fps. Values within 1/1000 of a
    frame of that grid are snapped onto it, removing float32 rounding (about 1 us at 10 s) while keeping real
    timing defects, which are far larger."""
    k = np.round(ts * fps)
    near = np.abs(ts * fps - k) < 1e-3
    return np.where(near, k / fps, ts)


def episodes(root: Path, fmt: str = "lerobot", split: dict | None = None) -> list[EpisodeRef]:
    info = _info(root)
    return [
        EpisodeRef(fmt, root, f"episode_{int(r['episode_index']):06d}", r) for r in _episode_rows(root, info)
    ]


def dataset_problems(root: Path, opts: ReadOptions | None = None) -> list[EpisodeError]:
    """Dataset-wide disagreements between info.json, the episode metadata and the files on disk (the
    files' codec included: read from the first file of each video feature)."""
    template = opts.video_path if opts else None
    info = _info(root)
    rows = _episode_rows(root, info)
    out: list[EpisodeError] = []

    def bad(field: str, msg: str) -> None:
        out.append(EpisodeError(str(root / "meta" / "info.json"), "*", field, "count_mismatch", msg))

    if info.get("total_episodes") != len(rows):
        bad(
            "total_episodes",
            f"info.json declares {info.get('total_episodes')} episodes, the episode metadata "
            f"lists {len(rows)}",
        )
    declared_frames = sum(int(r["length"]) for r in rows)
    if info.get("total_frames") != declared_frames:
        bad(
            "total_frames",
            f"info.json declares {info.get('total_frames')} frames, the episodes sum to {declared_frames}",
        )
    for split, spec in (info.get("splits") or {}).items():
        try:
            a, b = (int(x) for x in str(spec).split(":"))
        except ValueError:
            continue
        if b > len(rows) or a < 0:
            bad(f"splits.{split}", f"split {split} = {spec} reaches past the {len(rows)} episodes")
    present = [r for r in rows if _data_path(root, info, r).is_file()]
    if len(present) < len(rows):
        out.append(
            EpisodeError(
                str(root),
                "*",
                "data",
                "missing_data",
                f"{len(rows) - len(present)} of {len(rows)} episodes have no data file",
            )
        )
    for key in video_keys(info):
        paths = sorted({_video_path(root, info, r, key, template)[0] for r in present})
        missing = [q for q in paths if not q.is_file()]
        if missing:
            hint = _missing_video(root, template or info["video_path"], missing[0], template is not None)
            out.append(
                EpisodeError(
                    str(root),
                    "*",
                    key,
                    "missing_video",
                    f"video {key}: {len(missing)} file(s) missing, e.g. {missing[0].relative_to(root)}{hint}",
                )
            )
        first = next((q for q in paths if q.is_file()), None)
        mismatch = _codec_mismatch(root, info, key, first) if first else None
        if mismatch:
            out.append(EpisodeError(str(root / "meta" / "info.json"), "*", key, "codec_mismatch", mismatch))
    return out


def _codec_mismatch(root: Path, info: dict, key: str, file: Path) -> str | None:
    """What to say when info.json's video.codec is not what the file holds (one h264 in info.json over
    MPEG-4 Part 2 files): the file's codec is the one that counts."""
    from .video import VideoError, codec_long_name, file_codec

    declared = declared_codec(info, key)
    try:
        real, _ = file_codec(file)
    except VideoError:
        return None  # an unreadable file is the episode's problem, found when it is read
    if declared is None or declared == real:
        return None
    said = (info["features"][key].get("info") or {}).get("video.codec")
    return (
        f"video {key}: info.json says video.codec {said}, but {file.relative_to(root)} holds {real} "
        f"({codec_long_name(real)}): the files are read as what they are"
    )


def read(ref: EpisodeRef, requests: list[StreamRequest], opts: ReadOptions) -> RawEpisode:
    import pyarrow.parquet as pq

    root, row = ref.source, ref.key
    ep = RawEpisode(str(root), ref.episode_id, ref.format)
    info = _info(root)
    idx = int(row["episode_index"])
    ep.metadata.update(
        episode_index=idx,
        length=int(row["length"]),
        robot_type=info.get("robot_type"),
        fps=info.get("fps"),
        codebase_version=info.get("codebase_version"),
    )
    tasks = row.get("tasks") or []
    ep.metadata["task"] = tasks[0] if tasks else None
    data = _data_path(root, info, row)
    if not data.is_file():
        ep.error("data", "missing_data", f"data file {data.relative_to(root)} is missing")
        return ep
    try:
        table = pq.ParquetFile(data).read()
    except Exception as e:
        ep.error("data", "unreadable", f"{data.relative_to(root)}: {type(e).__name__}: {e}")
        return ep
    if str(info.get("codebase_version", "")).startswith("v3"):
        import pyarrow.compute as pc

        table = table.filter(pc.equal(table.column("episode_index"), idx))
    n = table.num_rows
    if n == 0:
        ep.error("", "empty", "the episode has no rows")
        return ep
    if n != int(row["length"]):
        ep.error(
            "length", "count_mismatch", f"metadata says {row['length']} frames, the parquet has {n} rows"
        )
    if "task_index" in table.column_names and ep.metadata["task"] is None:
        ep.metadata["task"] = _tasks(root, info).get(int(table.column("task_index")[0].as_py()))
    tcol = opts.time_key or ("timestamp" if "timestamp" in table.column_names else None)
    times = table.column(tcol).to_numpy() if tcol and tcol in table.column_names else None
    if tcol and times is None:
        ep.error(tcol, "missing_stream", f"time column {tcol!r} is not in the parquet")
        return ep
    if times is not None and tcol == "timestamp":
        times = _snap_to_frames(np.asarray(times, dtype=np.float64), float(info.get("fps", 30)))
    t = row_times_ns(n, opts if opts.time_key else ReadOptions(opts.control_hz, "timestamp", "s"), times)
    features = info.get("features", {})
    fps = float(info.get("fps", 30))
    fidx = table.column("frame_index").to_numpy() if "frame_index" in table.column_names else None
    if video_keys(info) and times is not None and tcol == "timestamp":
        # where the rows' clock sits against the videos' (frame j at j / fps): recorded, never dropped
        pos = np.arange(n) if fidx is None else np.asarray(fidx, dtype=np.float64)
        ep.metadata["video_offset_s"] = float(np.median(np.asarray(times, dtype=np.float64) - pos / fps))
    for req in requests:
        if req.image:
            _video_stream(ep, root, info, row, req, t, fidx, opts.video_pairing, opts.video_path)
            continue
        if req.stream not in table.column_names:
            ep.error(
                req.stream,
                "missing_stream",
                f"column {req.stream!r} is not in the parquet (columns: {', '.join(table.column_names)})",
            )
            continue
        col = table.column(req.stream)
        vals = np.array(col.to_pylist(), dtype=np.float64)
        try:
            flat = feature_names(features.get(req.stream, {}))
        except ValueError as e:
            ep.error(req.stream, "bad_shape", f"{root / 'meta' / 'info.json'}: features.{req.stream}: {e}")
            continue
        s = RawStream(req.stream, f"parquet:{col.type}", t, t)
        for fr in req.fields:
            v = select(ep, req.stream, vals, fr, flat)
            if v is not None:
                s.values[fr.key] = v
        ep.streams[req.stream] = s
    return ep


def _video_stream(ep, root, info, row, req, t, frame_index, pairing: str = "index", template=None) -> None:
    """Pairing `index`: row k meets frame `frame_index[k]` (LeRobot writes one frame per row, in order),
    whatever the timestamps say. Pairing `timestamp` (LeRobot's loader rule): video frame j is at j / fps
    past the episode's start in the file, and each row meets the frame at its timestamp, so a time column
    offset from the video (rows from 0.05 s, frames from 0.0) pairs row k with the frame at that time.
    Frames are fetched by their time in the file either way, never decoded here."""
    key = req.stream
    if key not in video_keys(info):
        ep.error(
            key,
            "missing_stream",
            f"{key!r} is not a video feature (video features: {', '.join(video_keys(info)) or 'none'})",
        )
        return
    try:
        path, t0 = _video_path(root, info, row, key, template)
    except AdapterError as e:
        ep.error(key, "missing_video", str(e).split(": ", 1)[-1])
        return
    if not path.is_file():
        hint = _missing_video(root, template or info["video_path"], path, template is not None)
        ep.error(key, "missing_video", f"video file {path.relative_to(root)} is missing{hint}")
        return
    fps = float(info.get("fps", 30))
    if pairing == "timestamp":
        n = _video_frames(row, key, fps, len(t))
        pos = np.arange(n)
        stamps = np.round(pos / fps * 1e9).astype(np.int64)
    else:
        pos = np.arange(len(t)) if frame_index is None else np.asarray(frame_index)
        stamps = t
    frames = [
        ImageRef("video", file=str(path), key=key, index=int(i), timestamp_s=t0 + float(i) / fps) for i in pos
    ]
    ep.images[key] = ImageStream(key, stamps, stamps, frames)


def _video_frames(row: dict, key: str, fps: float, rows: int) -> int:
    """The episode's frames in its video: v3 metadata gives its span in the file; v2 writes one frame per
    row (a shorter file is found when frames are decoded)."""
    a, b = row.get(f"videos/{key}/from_timestamp"), row.get(f"videos/{key}/to_timestamp")
    if a is not None and b is not None:
        return max(0, int(round((float(b) - float(a)) * fps)))
    return rows


def audit(root: Path, progress=None) -> dict:
    import pyarrow.parquet as pq

    info = _info(root)
    rows = _episode_rows(root, info)
    feats = []
    for k, v in info.get("features", {}).items():
        feats.append(
            {
                "name": k,
                "type": v.get("dtype"),
                "shape": v.get("shape"),
                "names": _audit_names(v),
                "info": v.get("info"),
            }
        )
    lengths = [int(r["length"]) for r in rows]
    files = sorted({_data_path(root, info, r) for r in rows if _data_path(root, info, r).is_file()})
    present_rows = sum(pq.read_metadata(f).num_rows for f in files)
    offsets = _video_offsets(files[:5], float(info.get("fps", 30))) if video_keys(info) else []
    moved = suggested_video_path(root, info, rows)  # videos under another folder than info.json says
    for feat in feats:
        if feat["type"] != "video" and is_low_dim(feat.get("shape") or [], feat["type"] or "f8"):
            feat["range"] = _column_range(files[:RANGE_FILES], feat["name"])
        if feat["type"] == "video":  # what the files hold, from the container: info.json may say otherwise
            feat.update(_file_codec(root, info, rows, feat["name"], moved))
    notes = []
    if offsets and abs(max(offsets, key=abs)) > 1e-3:
        notes.append(
            f"row timestamps are {max(offsets, key=abs):+.3f} s off the video clock at the same frame_index "
            "(frame j at j / fps): the engine pairs row k with frame_index k unless the contract says "
            "`source.video_pairing: timestamp` (LeRobot's loader rule, which picks other frames here)"
        )
    if moved:
        notes.append(
            f"the videos are not where info.json's video_path says ({info['video_path']}) but at {moved}: "
            "a contract needs `source.video_path` (the draft sets it)"
        )
    return {
        "format": "lerobot",
        "path": str(root),
        "codebase_version": info.get("codebase_version"),
        "robot_type": info.get("robot_type"),
        "fps": info.get("fps"),
        "episodes": len(rows),
        "lengths": lengths,
        "rows_on_disk": present_rows,
        "streams": feats,
        "tasks": sorted(set(_tasks(root, info).values()) - {None}),
        "problems": [
            str(p) for p in dataset_problems(root, ReadOptions(video_path=moved) if moved else None)
        ],
        "video_offset_s": max(offsets, key=abs) if offsets else None,
        "video_path": moved,
        "notes": notes,
    }


def _audit_names(feature: dict):
    if "field_descriptions" not in feature:
        return feature.get("names", feature.get("name"))
    try:
        return feature_names(feature)
    except ValueError as e:
        return [f"(field_descriptions unreadable: {e})"]


def suggested_video_path(root: Path, info: dict, rows: list[dict]) -> str | None:
    """The template that finds the videos when they are not where info.json says but one folder name off
    (near_miss); None when the first file found is where it should be, or none is found at all."""
    if not info.get("video_path"):
        return None
    for r in rows:
        for key in video_keys(info):
            try:
                path = _video_path(root, info, r, key)[0]
            except (AdapterError, KeyError):
                return None
            if path.is_file():
                return None
            hit = near_miss(root, info["video_path"], path)
            if hit:
                return hit[1]
    return None


def _file_codec(root: Path, info: dict, rows: list[dict], key: str, template: str | None = None) -> dict:
    """{codec, pix_fmt} of the feature's first video file on disk, or {} when it has none."""
    from .video import VideoError, file_codec

    for r in rows:
        try:
            path = _video_path(root, info, r, key, template)[0]
            if not path.is_file():
                continue
            codec, pix_fmt = file_codec(path)
        except (AdapterError, VideoError):
            return {}
        return {"codec": codec, "pix_fmt": pix_fmt, "codec_file": path.relative_to(root).as_posix()}
    return {}


def _video_offsets(files: list[Path], fps: float) -> list[float]:
    """Median of (timestamp - frame_index / fps) per episode in the first data files."""
    import pyarrow.parquet as pq

    out = []
    for f in files:
        names = pq.read_schema(f).names
        if not {"timestamp", "frame_index"} <= set(names):
            continue
        cols = ["timestamp", "frame_index"] + (["episode_index"] if "episode_index" in names else [])
        t = pq.ParquetFile(f).read(columns=cols)
        ts = t.column("timestamp").to_numpy().astype(np.float64)
        fi = t.column("frame_index").to_numpy().astype(np.float64)
        ep = t.column("episode_index").to_numpy() if "episode_index" in cols else np.zeros(len(ts))
        for e in np.unique(ep):
            m = ep == e
            out.append(float(np.median(ts[m] - fi[m] / fps)))
    return out


RANGE_FILES = 5  # value ranges in the audit come from the first data files


def _column_range(files: list[Path], column: str) -> dict | None:
    import pyarrow.parquet as pq

    acc = RangeAccumulator()
    for f in files:
        if column in pq.read_schema(f).names:
            col = pq.ParquetFile(f).read(columns=[column]).column(column).combine_chunks()
            acc.add(np.asarray(col.to_pylist(), dtype=np.float64))
    return acc.as_dict()
