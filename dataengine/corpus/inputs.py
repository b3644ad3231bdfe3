"""What a corpus profile was built from: its contract's sha256 and the sha256 of every source file.

The record of a build is `OUTPUT/inputs/<profile>.parquet` (path, size, mtime_ns, sha256 per source file).
It doubles as a cache: a file whose size and modification time still match its record is not read again,
so `corpus status` on an unchanged corpus costs a stat per file, and a file that was only touched is
hashed, found equal, and not called stale. Each file is hashed once per change, by the driver.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dataengine.base.atomic import write_bytes
from dataengine.passes.provenance import SCHEMA, FileHash, hash_files

INPUTS_DIR = "inputs"


# one source file's record: path, size, mtime_ns, sha256 (pass 1's provenance record, reused)
SourceFile = FileHash


@dataclass(frozen=True)
class ProfileInputs:
    contract_sha256: str
    files: tuple[SourceFile, ...]

    @property
    def digest(self) -> str:
        h = hashlib.sha256(self.contract_sha256.encode())
        for f in self.files:
            h.update(f"{f.path}\0{f.sha256}\n".encode())
        return h.hexdigest()


def record_path(out: Path, profile: str) -> Path:
    return Path(out) / INPUTS_DIR / f"{profile}.parquet"


def read_record(out: Path, profile: str) -> dict[str, SourceFile]:
    try:
        rows = pq.ParquetFile(record_path(out, profile)).read().to_pylist()
    except (OSError, pa.ArrowInvalid):
        return {}
    return {r["path"]: SourceFile(**r) for r in rows}


def write_record(out: Path, profile: str, inputs: ProfileInputs) -> None:
    t = pa.Table.from_pylist([vars(f) for f in inputs.files], schema=SCHEMA)
    buf = io.BytesIO()
    pq.write_table(t, buf)
    write_bytes(record_path(out, profile), buf.getvalue())


def source_files(lc, sources: list[Path] | None) -> list[Path]:
    """Every file the profile's episodes are read from (a directory source, e.g. a LeRobot dataset or a
    ROS 2 bag, stands for every file under it)."""
    from dataengine.episode.sources import list_episodes

    files: set[Path] = set()
    for src in {Path(r.source) for r in list_episodes(lc, sources).refs}:
        files |= {src} if src.is_file() else {p for p in src.rglob("*") if p.is_file()}
    return sorted(files)


def profile_inputs(lc, sources: list[Path] | None, known: dict[str, SourceFile]) -> ProfileInputs:
    """The inputs now; a file whose size and mtime match `known` keeps its recorded sha256."""
    return ProfileInputs(lc.sha256, tuple(hash_files(source_files(lc, sources), known)))


def changes(old_contract_sha: str, old: dict[str, SourceFile], now: ProfileInputs) -> str:
    """One line on what differs from the recorded build; empty when nothing does."""
    parts = []
    if old_contract_sha and old_contract_sha != now.contract_sha256:
        parts.append(f"the contract changed (sha256 {old_contract_sha[:12]} -> {now.contract_sha256[:12]})")
    cur = {f.path: f for f in now.files}
    changed = sorted(p for p in cur.keys() & old.keys() if cur[p].sha256 != old[p].sha256)
    added = sorted(cur.keys() - old.keys())
    removed = sorted(old.keys() - cur.keys())
    for what, paths in (("changed", changed), ("new", added), ("gone", removed)):
        if paths:
            n = len(paths)
            parts.append(f"{n} source file{'s' if n != 1 else ''} {what} (e.g. {paths[0]})")
    return "; ".join(parts)
