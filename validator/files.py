"""Dataset-level checks every LeRobot v3 layout shares, ours or not: rows per packed data file, episodes
tiling their video files, and exact duplicate episodes. `ds` is anything with root, name, fps, info and
episodes (the engine's datasets and foreign LeRobot ones alike)."""

from __future__ import annotations

from .report import Failure, Report
from .video import PTS_TOL_S


def data_file_offsets(ds, rep: Report) -> dict[int, int]:
    """Episodes share data files (LeRobot v3 packing): each file holds its episodes' rows, in episode order.
    Returns each episode's first row inside its file."""
    import pyarrow.parquet as pq

    by_file: dict[str, list[dict]] = {}
    for e in sorted(ds.episodes, key=lambda e: e["episode_index"]):
        rel = ds.info.get("data_path", "").format(
            chunk_index=e.get("data/chunk_index", 0), file_index=e.get("data/file_index", 0)
        )
        by_file.setdefault(rel, []).append(e)
    first_row = {}
    for rel, members in sorted(by_file.items()):
        base = members[0]["dataset_from_index"]
        for e in members:
            first_row[int(e["episode_index"])] = int(e["dataset_from_index"]) - base
        rep.ran("schema.counts")
        try:
            rows = pq.ParquetFile(ds.root / rel).metadata.num_rows
        except Exception:
            continue  # schema.parquet reports it, per episode
        want = sum(int(e["length"]) for e in members)
        if rows != want:
            rep.fail(
                Failure(
                    "schema.counts",
                    ds.name,
                    None,
                    rel,
                    f"{want} rows (episodes {members[0]['episode_index']}..{members[-1]['episode_index']})",
                    f"{rows}",
                )
            )
    return first_row


def check_video_files(ds, rep: Report) -> None:
    """Each video file's episodes tile it in episode order, and the file holds exactly their frames."""
    import av

    fps = ds.fps
    keys = sorted(k for k, f in (ds.info.get("features") or {}).items() if f.get("dtype") == "video")
    for key in keys:
        by_file: dict[str, list[dict]] = {}
        for e in sorted(ds.episodes, key=lambda e: e["episode_index"]):
            if e.get(f"videos/{key}/chunk_index") is None:
                continue
            rel = ds.info["video_path"].format(
                video_key=key,
                chunk_index=e[f"videos/{key}/chunk_index"],
                file_index=e[f"videos/{key}/file_index"],
            )
            by_file.setdefault(rel, []).append(e)
        for rel, members in sorted(by_file.items()):
            rep.ran("video.span")
            frames = 0
            for e in members:
                a, b = float(e[f"videos/{key}/from_timestamp"]), float(e[f"videos/{key}/to_timestamp"])
                want_a, want_b = frames / fps, (frames + int(e["length"])) / fps
                if abs(a - want_a) > PTS_TOL_S or abs(b - want_b) > PTS_TOL_S:
                    rep.fail(
                        Failure(
                            "video.span",
                            ds.name,
                            int(e["episode_index"]),
                            f"{rel} episodes metadata videos/{key}",
                            f"[{want_a:.6f}, {want_b:.6f}) s (after {frames} frames of earlier episodes)",
                            f"[{a:.6f}, {b:.6f}) s",
                        )
                    )
                    break
                frames += int(e["length"])
            try:
                with av.open(str(ds.root / rel)) as c:
                    n = c.streams.video[0].frames
            except Exception:
                continue  # video.open reports it, per episode
            rep.ran("video.frames")
            if n and n != frames:
                rep.fail(
                    Failure("video.frames", ds.name, None, rel, f"{frames} frames (its episodes)", f"{n}")
                )


def check_duplicates(ds, rep: Report) -> None:
    """Two episodes with byte-identical state and action: one source episode listed twice, or a copy."""
    rep.ran("values.duplicate_episode", max(len(rep.digests), 1))
    first: dict[str, int] = {}
    for e, h in sorted(rep.digests.items()):
        if h in first:
            rep.fail(
                Failure(
                    "values.duplicate_episode",
                    ds.name,
                    e,
                    "observation.state and action",
                    "data of its own",
                    f"an exact copy of episode {first[h]}",
                )
            )
        else:
            first[h] = e
    rep.digests.clear()  # per dataset: two datasets may hold the same episode
