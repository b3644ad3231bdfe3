"""The manifest: one row per source episode with every decision (pass 1) and, after pass 2, where each
retained episode was written and the sha256 of its files. Stored as `meta/manifest.parquet`."""

from __future__ import annotations

import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dataengine.base.atomic import OutputError, commit, tmp_name
from dataengine.base.tables import read_table

SCHEMA = pa.schema(
    [
        ("episode_uid", pa.string()),
        ("source", pa.string()),
        ("episode_key", pa.string()),
        ("profile", pa.string()),
        ("embodiment", pa.string()),
        ("status", pa.string()),
        ("reason", pa.string()),
        ("tier", pa.int8()),
        ("findings", pa.string()),  # JSON list: tier, code, message, threshold, value, intervals
        ("errors", pa.string()),  # JSON list of reader errors (file, episode, field, code, message)
        ("source_frames", pa.int64()),
        ("source_t0_ns", pa.int64()),
        ("video_offset_s", pa.float64()),  # LeRobot: row timestamps minus video time at the same frame_index
        ("segment_start", pa.int64()),
        ("segment_stop", pa.int64()),
        ("retained_start", pa.int64()),
        ("retained_stop", pa.int64()),
        ("trim_prefix", pa.int64()),
        ("trim_suffix", pa.int64()),
        ("defect_intervals", pa.string()),  # JSON [[start, stop), ...] of flagged source frames
        ("duration_s", pa.float64()),
        ("language", pa.string()),
        ("sync_diagnostics", pa.string()),  # JSON list of per-stream diagnostics
        ("contract_sha256", pa.string()),
        ("source_sha256", pa.string()),  # the source file's sha256 (a directory source: over its files)
        ("content_sha256", pa.string()),  # sha256 of the retained state and action: exact duplicates
        ("stage_keys", pa.string()),  # JSON {part: key} of what decides its staged files (passes.reuse)
        ("engine_version", pa.string()),
        # JSON [{feature, slot, name, code}]: slots masked for this episode only (one suspect channel)
        ("masked_slots", pa.string()),
        # tiers.segments: all: the episode_uid of the row of the same source episode's longest segment, for the
        # rows of its other retained segments (each its own output episode); None otherwise
        ("segment_of", pa.string()),
        # pass 2
        ("episode_index", pa.int64()),
        ("dataset_from_index", pa.int64()),
        ("outputs", pa.string()),  # JSON {relative path: sha256}
    ]
)


def to_table(rows: list[dict]) -> pa.Table:
    return pa.Table.from_pylist(rows, schema=SCHEMA)


class ManifestWriter:
    """Streams rows into the manifest in row groups of BATCH_ROWS, so a million-episode plan never holds its
    rows in memory; the file is published whole (temporary sibling, fsync, rename) when the block ends
    without error, and removed otherwise."""

    BATCH_ROWS = 1024  # about 7 MB of rows with their JSON diagnostics

    def __init__(self, path: Path):
        self.path = Path(path)
        self._tmp = tmp_name(self.path)
        self._batch: list[dict] = []
        self._writer: pq.ParquetWriter | None = None
        self.rows = 0

    def __enter__(self) -> ManifestWriter:
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = pq.ParquetWriter(self._tmp, SCHEMA)
        except OSError as e:
            raise OutputError(f"{self.path}: cannot write ({e.strerror})") from None
        return self

    def add(self, row: dict) -> None:
        self._batch.append(row)
        self.rows += 1
        if len(self._batch) >= self.BATCH_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._batch:
            try:
                self._writer.write_table(to_table(self._batch))
            except OSError as e:
                raise OutputError(f"{self.path}: cannot write ({e.strerror or e})") from None
            self._batch = []

    def __exit__(self, exc_type, *exc) -> bool:
        try:
            if exc_type is None:
                self._flush()
            self._writer.close()
            if exc_type is None:
                commit(self._tmp, self.path)
        except OSError as e:
            raise OutputError(f"{self.path}: cannot write ({e.strerror or e})") from None
        finally:
            if self._tmp.exists():
                os.unlink(self._tmp)
        return False


def write_manifest(path: Path, rows) -> None:
    with ManifestWriter(path) as w:
        for r in rows:
            w.add(r)


def read_manifest(path: Path, columns: tuple[str, ...] | None = None) -> list[dict]:
    """Every row as a dict; with `columns`, only those (pass 2 reads the few it decides by: a full row is
    about 7 KB, mostly sync diagnostics, so a million of them would not fit a driver)."""
    return read_table(path, list(columns) if columns else None).to_pylist()


def iter_manifest(path: Path, columns: tuple[str, ...] | None = None):
    """The rows a batch of ManifestWriter.BATCH_ROWS at a time (memory holds one batch)."""
    import pyarrow as pa

    try:
        f = pq.ParquetFile(path)
        for batch in f.iter_batches(batch_size=ManifestWriter.BATCH_ROWS, columns=columns):
            yield from batch.to_pylist()
    except FileNotFoundError:
        raise OutputError(f"{path}: missing") from None
    except (OSError, pa.ArrowException) as e:
        raise OutputError(f"{path}: unreadable parquet ({type(e).__name__}: {e})") from None


def rewrite_manifest(path: Path, update) -> None:
    """The manifest again with `update(row)` applied to each row in place, streamed a batch at a time and
    published whole: the same bytes write_manifest gives for the updated rows."""
    with ManifestWriter(path) as w:
        for r in iter_manifest(path):
            update(r)
            w.add(r)
