"""Dataset-level checks every LeRobot v3 layout shares, ours or not: rows per packed data file, episodes
tiling their video files and the codec those hold, and exact duplicate episodes. `ds` is anything with root, name, fps, info and
episodes (the engine's datasets and foreign LeRobot ones alike)."""

from __future__ import annotations

from . import codec
from .registry import check
from .report import Failure, Report, ranges
from .video import PTS_TOL_S


@check("schema.counts", level="file", reads="each data file's row count, its episodes' lengths")
def data_file_offsets(ds, rep: Report, unread: bool = False, foreign: bool = False) -> dict[int, int]:
    """Episodes share data files (LeRobot v3 packing): each file holds its episodes' rows, in episode order.
    Returns each episode's first row inside its file. `unread`: no episode check will open the files
    (--level meta), so a file whose footer does not read is reported here."""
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
        except Exception as e:
            if unread:
                unreadable_file(ds, rep, "schema.parquet", rel, members, e, foreign)
            continue  # else schema.parquet reports it, per episode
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


def check_video_files(ds, rep: Report, foreign: bool = False, unread: bool = False) -> None:
    """Each video file's episodes tile it in episode order, the file holds exactly their frames, and it holds
    the codec info.json states. `foreign`: a dataset someone else wrote, judged by LeRobot's rules: its
    loader seeks an episode from `from_timestamp` and never reads `to_timestamp`, so a `to_timestamp` up to
    one frame off (the file holding the frames) and a misnamed codec are warnings there, failures in ours.
    `unread`: no episode check will decode the files (--level meta or data): one that does not open is
    reported here."""
    import av

    feats = ds.info.get("features") or {}
    for key in sorted(k for k, f in feats.items() if f.get("dtype") == "video"):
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
        codecs: dict[str, str] = {}
        held: dict[str, dict] = {}  # rel -> what the file holds that info.json's video.* states (ours)
        slack: list[tuple[int, float]] = []  # (episode, to_timestamp's error in frames), foreign: a warning
        for rel, members in sorted(by_file.items()):
            frames = sum(int(e["length"]) for e in members)  # what the file must hold, whatever its spans say
            try:
                with av.open(str(ds.root / rel)) as c:
                    n = c.streams.video[0].frames
                    codecs[rel] = codec.of_stream(c.streams.video[0])
                    if not foreign:
                        held[rel] = codec.stream_facts(c, ds.root / rel)
            except Exception as e:
                n = None  # video.open reports it, per episode (--level meta: here)
                if unread:
                    unreadable_file(ds, rep, "video.open", rel, members, e, foreign)
            holds = n is not None and n in (0, frames)  # 0: the container does not say; the decode checks
            slack += _check_span(ds, rep, key, rel, members, foreign and holds)
            if n is not None:
                _check_file_frames(ds, rep, rel, n, frames)
        if slack:
            _warn_slack(ds, rep, key, slack)
        codec.judge(ds.name, key, feats[key], codecs, rep, warn=foreign)
        if not foreign:
            codec.judge_encoder(ds.name, key, feats[key], held, rep)


@check(
    "schema.parquet", "video.open", level="file", reads="each data file's footer, each video file's header"
)
def unreadable_file(
    ds, rep: Report, code: str, rel: str, members: list[dict], err: Exception, foreign: bool
) -> None:
    """A data or video file that does not open, where no episode check will open it (--level meta; for a
    video, data too). A missing file of a foreign dataset is already the dataset level's finding
    (generic._present)."""
    missing = not (ds.root / rel).is_file()
    if missing and foreign:
        return
    rep.ran(code)
    ks = [int(e["episode_index"]) for e in members]
    why = "missing" if missing else f"does not open ({type(err).__name__})"
    rep.fail(Failure(code, ds.name, None, rel, f"the file of episodes {ranges(ks)}", why))


@check("video.frames", level="file", reads="each video file's frame count, its episodes' lengths")
def _check_file_frames(ds, rep: Report, rel: str, n: int, frames: int) -> None:
    """The file holds its episodes' frames (n = 0: the container does not say; the decode checks)."""
    rep.ran("video.frames")
    if n and n != frames:
        rep.fail(Failure("video.frames", ds.name, None, rel, f"{frames} frames (its episodes)", f"{n}"))


def _warn_slack(ds, rep: Report, key: str, slack: list[tuple[int, float]]) -> None:
    """One warning for every foreign episode whose to_timestamp is up to a frame off."""
    ks = [k for k, _ in slack]
    side = {True: "short", False: "long"}
    off = {side[d < 0] for _, d in slack}
    rep.warn(
        Failure(
            "video.span",
            ds.name,
            ks[0] if len(ks) == 1 else None,
            f"meta/episodes videos/{key}/to_timestamp",
            "from_timestamp + length / fps",
            f"up to one frame {' or '.join(sorted(off))} for episodes {ranges(ks)}",
            "LeRobot's loader seeks from from_timestamp and never reads to_timestamp; "
            "the files hold their episodes' frames",
        )
    )


@check("video.span", level="file", reads="the episodes' from/to timestamps in each video file")
def _check_span(
    ds, rep: Report, key: str, rel: str, members: list[dict], lenient: bool
) -> list[tuple[int, float]]:
    """The episodes of one file tile it from 0 by their lengths. `lenient`: a to_timestamp off by at most
    one frame behind a right from_timestamp is returned (for one warning) instead of failing."""
    rep.ran("video.span")
    fps, frames, slack = ds.fps, 0, []
    for e in members:
        a, b = float(e[f"videos/{key}/from_timestamp"]), float(e[f"videos/{key}/to_timestamp"])
        want_a, want_b = frames / fps, (frames + int(e["length"])) / fps
        frames += int(e["length"])
        if abs(a - want_a) <= PTS_TOL_S and abs(b - want_b) <= PTS_TOL_S:
            continue
        if lenient and abs(a - want_a) <= PTS_TOL_S and abs(b - want_b) <= 1 / fps + PTS_TOL_S:
            slack.append((int(e["episode_index"]), (b - want_b) * fps))
            continue
        rep.fail(
            Failure(
                "video.span",
                ds.name,
                int(e["episode_index"]),
                f"{rel} episodes metadata videos/{key}",
                f"[{want_a:.6f}, {want_b:.6f}) s (after {frames - int(e['length'])} frames of earlier episodes)",
                f"[{a:.6f}, {b:.6f}) s",
            )
        )
        break
    return slack


@check("values.duplicate_episode", level="dataset", reads="every episode's digest", depth="data")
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
