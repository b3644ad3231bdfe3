"""Incremental rebuilds: after a re-plan (a contract edit, a subset, a new source file), pass 2 takes each
episode whose staged files would be the same from the previous finished output instead of staging it again
from its source, and only changed or new episodes are read, decoded and encoded.

Whether they would be the same is decided by content keys (`passes.stage_keys`): pass 1 records them in
the manifest, pass 2 in each staged part's done record, and a finished dataset lists every episode's keys
and place in `meta/reuse.parquet`. A later pass 2 for another plan keeps that listing and the old final
record in `staging/previous/` (so a kill -9 does not lose them), and for an episode whose manifest keys
equal an old episode's, in the form this run stages (copy or encode, the preset), cuts the old rows (one
row group, renumbered) and packets (a stream copy) out of the old packed files, which verify against the
old final record first. Staged videos are remuxed once (`video.concat`), so a part cut from a packed file
and one encoded afresh are the same bytes, and so is everything packed from them: the output is
byte-identical to a build from scratch (tests/passes/test_incremental.py).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from dataengine.base.atomic import sha256_file, write_bytes
from dataengine.dataset import format as fmt
from dataengine.dataset.resume import DoneRecord, StagedPart, staged_dir, write_done
from dataengine.dataset.video import clip_from, concat
from dataengine.passes.episode_writer import Staged, write_parquet
from dataengine.passes.stage_keys import data_key, with_source

PREVIOUS = f"{fmt.STAGING}/previous"  # the old final record and reuse listing, while pass 2 runs


# --- the listing a finished dataset keeps ---------------------------------------------------------------------


def write_listing(out: Path, placements, records: dict, slots: dict, source_sha: dict) -> None:
    """meta/reuse.parquet: per episode, its keys and where its rows and each view's packets are."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols: dict[str, list] = {k: [] for k in ("episode_index", "length", "data_key", "data_file", "data_row")}
    cols["views"] = []
    for p in placements:
        rec, where = records[p.uid], slots[p.uid]
        data = rec.part("data")
        views = []
        for part in rec.parts:
            if part.key == "data":
                continue
            s = where[part.key]
            views.append(
                [
                    part.key,
                    with_source(part.content, source_sha.get(p.uid)),
                    s.location.video_path(part.key),
                    s.frames_before,
                    part.copied,
                    part.copyable,
                    part.preset,
                ]
            )
        cols["episode_index"].append(p.episode_index)
        cols["length"].append(p.length)
        cols["data_key"].append(data.content)
        cols["data_file"].append(where["data"].location.data_path())
        cols["data_row"].append(where["data"].frames_before)
        cols["views"].append(json.dumps(views))
    import io

    buf = io.BytesIO()
    pq.write_table(pa.table(cols), buf, row_group_size=50_000)
    write_bytes(out / fmt.REUSE, buf.getvalue())


@dataclass(frozen=True)
class OldEpisode:
    data_file: str
    data_row: int
    data_key: str
    length: int
    views: tuple  # (key, view key, file, frames_before, copied, copyable, preset) per view


class Previous:
    """The previous finished output of this directory, as far as its listing and files still verify."""

    def __init__(self, out: Path, final: dict, listing):
        self.out, self.files = out, final.get("files") or {}
        self._rows = listing
        keys = listing.column("data_key").to_pylist()
        self._by_data = {k: i for i, k in enumerate(keys) if k is not None}
        self._verified: dict[str, bool] = {}

    @classmethod
    def keep(cls, out: Path, final: dict | None) -> Previous | None:
        """Before pass 2 replaces a finished dataset (`final`: its final record): its final record and listing
        copied aside into staging, replacing any older ones, then read. With no final record (a run killed
        after it went), the ones kept aside before. None when there is nothing to reuse."""
        prev = out / PREVIOUS
        if final is not None:
            shutil.rmtree(prev, ignore_errors=True)
            listing = out / fmt.REUSE
            if not listing.is_file() or sha256_file(listing) != (final.get("meta") or {}).get(fmt.REUSE):
                return None  # written before listings, or damaged: everything is staged from source
            tmp = out / fmt.STAGING / ".previous.tmp"
            shutil.rmtree(tmp, ignore_errors=True)
            tmp.mkdir(parents=True)
            shutil.copyfile(listing, tmp / "reuse.parquet")
            shutil.copyfile(out / fmt.FINAL, tmp / "final.json")
            tmp.rename(prev)  # whole or not at all
        import pyarrow.parquet as pq

        try:
            final = json.loads((prev / "final.json").read_text())
            return cls(out, final, pq.read_table(prev / "reuse.parquet"))
        except (OSError, ValueError):  # none kept: nothing to reuse, everything is staged from source
            return None

    def match(self, want: dict[str, str] | None, length: int) -> OldEpisode | None:
        """The old episode whose every part has the keys the new plan asks for."""
        if not want:
            return None
        i = self._by_data.get(want["data"])
        if i is None:
            return None
        row = self._rows.slice(i, 1).to_pylist()[0]
        views = tuple(tuple(v) for v in json.loads(row["views"]))
        if row["length"] != length or {v[0]: v[1] for v in views} != {
            k: v for k, v in want.items() if k != "data"
        }:
            return None
        return OldEpisode(row["data_file"], row["data_row"], row["data_key"], row["length"], views)

    def files_of(self, old: OldEpisode) -> list[str]:
        return [old.data_file, *(v[2] for v in old.views)]

    def unverified(self, rels) -> list[str]:
        return sorted({r for r in rels if r not in self._verified})

    def record(self, rel: str, sha: str | None) -> None:
        self._verified[rel] = sha is not None and sha == self.files.get(rel)

    def intact(self, old: OldEpisode) -> bool:
        return all(self._verified.get(r) for r in self.files_of(old))


def file_sha(path: str) -> str | None:
    """Runs in a worker: an old packed file's sha256, None when it is gone."""
    try:
        return sha256_file(Path(path))
    except OSError:
        return None


def drop_previous(out: Path) -> None:
    shutil.rmtree(out / PREVIOUS, ignore_errors=True)


# --- cutting an episode out of the old files ------------------------------------------------------------------


@dataclass(frozen=True)
class RestageUnit:
    out: str
    placement: object  # episode_writer.Placement
    old: OldEpisode
    keys: dict  # the manifest's stage keys (the views' before the source's sha256 is mixed in)
    fps: float


def restage_episode(unit: RestageUnit):
    """Runs in a worker: stage the episode from the old packed files. None when they do not hold what the
    listing says (then it is staged from its source)."""
    import pyarrow as pa

    out, p, old = Path(unit.out), unit.placement, unit.old
    table = _row_group_at(out / old.data_file, old.data_row, old.length)
    if table is None or data_key(table) != old.data_key:
        return None
    n = table.num_rows
    numbering = {
        "episode_index": np.full(n, p.episode_index, dtype=np.int64),
        "index": p.from_index + np.arange(n, dtype=np.int64),
        "task_index": np.full(n, p.task_index, dtype=np.int64),
    }
    columns = {}
    for name in table.column_names:
        col = pa.array(numbering[name]) if name in numbering else table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(col.type):  # read back, its child is parquet's "element": as staged
            col = pa.FixedSizeListArray.from_arrays(col.flatten(), col.type.list_size)
        columns[name] = col
    table = pa.table(columns)
    folder = staged_dir(p.uid)
    rel = f"{folder}/data.parquet"
    write_parquet([table], out / rel)
    parts = [
        StagedPart("data", rel, sha256_file(out / rel), (out / rel).stat().st_size, content=old.data_key)
    ]
    keys = unit.keys
    for key, _, file, before, copied, copyable, preset in old.views:
        vrel = f"{folder}/{key}.mp4"
        cut = out / f"{folder}/.{key}.cut.mp4"
        write_bytes(
            cut, clip_from(_opened_video(*_version(out / file)), before / unit.fps, old.length, unit.fps)
        )
        concat([(cut, old.length)], unit.fps, out / vrel)  # as staging leaves every video (see above)
        cut.unlink()
        size = (out / vrel).stat().st_size
        parts.append(
            StagedPart(key, vrel, sha256_file(out / vrel), size, copied, copyable, preset, keys[key])
        )
    record = DoneRecord.of(p, parts)
    write_done(out, record)
    return Staged(p, record)


def _version(path: Path) -> tuple[str, int, int]:
    st = path.stat()
    return str(path), st.st_size, st.st_mtime_ns


@lru_cache(maxsize=4)
def _row_groups(path: str, size: int, mtime_ns: int):
    """An old packed data file opened once per worker, and where each row group starts: cutting each of its
    episodes from a fresh open would parse its footer (a row group per episode) every time: quadratic."""
    import pyarrow.parquet as pq

    f = pq.ParquetFile(path)
    starts, start = {}, 0
    for i in range(f.metadata.num_row_groups):
        n = f.metadata.row_group(i).num_rows
        starts[start] = (i, n)
        start += n
    return f, starts


@lru_cache(maxsize=4)
def _opened_video(path: str, size: int, mtime_ns: int):
    """An old packed video opened once per worker (opening parses its whole sample table)."""
    import av

    return av.open(path)


def _row_group_at(path: Path, row: int, length: int):
    """The row group that starts at `row` with `length` rows (a packed data file has one per episode)."""
    f, starts = _row_groups(*_version(path))
    i, n = starts.get(row, (None, None))
    return f.read_row_group(i) if i is not None and n == length else None
