"""Source provenance: the sha256 of every source file, and the contract's pin `source.sha256` checked
against them before any episode is decided.

The pin is the sha256 of the sorted, newline-terminated hex sha256s of every source file (each file of a
directory source included): content only, so a moved or renamed copy of the same recording keeps its pin.
`dataengine audit` writes it into the draft; `dataengine pin CONTRACT` prints it.

Hashing reads every byte once. The hashes are cached per contract in the user's cache directory
(`$DATAENGINE_CACHE_DIR`, else `$XDG_CACHE_HOME/dataengine` or `~/.cache/dataengine`: path, size, mtime,
sha256), so a rerun reads only files whose size or modification time changed; the uncached files are hashed
on the executor, in work units of whole files up to 256 MB. The cache stays out of the dataset: a dataset's bytes depend on its
sources' content, never on their modification times.
"""

from __future__ import annotations

import hashlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dataengine.base.atomic import sha256_file, write_bytes
from dataengine.base.errors import EngineError
from dataengine.base.paths import cache_root

SCHEMA = pa.schema(
    [("path", pa.string()), ("size", pa.int64()), ("mtime_ns", pa.int64()), ("sha256", pa.string())]
)


class PinMismatch(EngineError):
    """The sources are not the ones the contract is pinned to."""


@dataclass(frozen=True)
class FileHash:
    path: str
    size: int
    mtime_ns: int
    sha256: str


def files_of(source: Path) -> list[Path]:
    """A source file, or every file under a directory source (a rosbag2 directory, a LeRobot dataset)."""
    source = Path(source)
    return [source] if source.is_file() else sorted(p for p in source.rglob("*") if p.is_file())


def links_outside(source: Path) -> list[tuple[Path, Path]]:
    """(link, target) for every symlink under a directory source whose target lies outside it: reading
    through it would read files the contract never named (a dataset's `../../secrets`)."""
    source = Path(source)
    if not source.is_dir():
        return []
    root = source.resolve()
    out = []
    for dirpath, dirnames, filenames in os.walk(source, followlinks=False):
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            if p.is_symlink():
                target = p.resolve()
                if not target.is_relative_to(root):
                    out.append((p, target))
    return out


def cache_path(contract_path: Path) -> Path:
    """Where the hashes of a contract's sources are cached (one file per contract)."""
    key = hashlib.sha256(str(Path(contract_path).resolve()).encode()).hexdigest()[:16]
    return cache_root() / "source_hashes" / f"{key}.parquet"


def read_cache(path: Path) -> dict[str, FileHash]:
    try:
        # ParquetFile, not read_table: the latter imports pyarrow.dataset (0.15 s of a small plan)
        return {r["path"]: FileHash(**r) for r in pq.ParquetFile(path).read().to_pylist()}
    except (OSError, pa.ArrowInvalid, TypeError, KeyError):
        return {}  # no cache or an unreadable one: everything is hashed again


def write_cache(path: Path, hashes: list[FileHash]) -> None:
    """Best effort: an unwritable cache directory costs a rehash next time, never the run."""
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist([vars(h) for h in hashes], schema=SCHEMA), buf)
    try:
        write_bytes(path, buf.getvalue())
    except EngineError:
        pass


UNIT_BYTES = 256 << 20  # files per hashing unit: up to this many bytes (a task per small file is overhead)
UNIT_FILES = 256


def _hash_unit(paths: tuple[str, ...]) -> list[FileHash]:
    out = []
    for path in paths:
        st = Path(path).stat()
        out.append(FileHash(path, st.st_size, st.st_mtime_ns, sha256_file(Path(path))))
    return out


def _batches(files: list[tuple[str, int]]):
    """Work units of whole files, each up to UNIT_BYTES or UNIT_FILES (a big file is a unit of its own)."""
    batch, size = [], 0
    for path, n in files:
        if batch and (size + n > UNIT_BYTES or len(batch) >= UNIT_FILES):
            yield (tuple(batch),)
            batch, size = [], 0
        batch.append(path)
        size += n
    if batch:
        yield (tuple(batch),)


def hash_files(
    files: list[Path], known: dict[str, FileHash], executor: str = "local", workers: int | None = None
) -> list[FileHash]:
    """Every file's hash, in order: a `known` one whose size and mtime still match is reused, the others are
    hashed on the executor."""
    from dataengine.base.executors import run_units

    out: dict[str, FileHash] = {}
    todo = []
    for f in files:
        st = f.stat()
        k = known.get(str(f))
        if k is not None and k.size == st.st_size and k.mtime_ns == st.st_mtime_ns:
            out[str(f)] = k
        else:
            todo.append((str(f), st.st_size))
    for hashes in run_units(_hash_unit, _batches(todo), executor, workers):
        out.update((h.path, h) for h in hashes)
    return [out[str(f)] for f in files]


def pin_of(hashes: list[FileHash]) -> str:
    return hashlib.sha256("".join(f"{h}\n" for h in sorted(x.sha256 for x in hashes)).encode()).hexdigest()


def source_sha256(source: Path, by_path: dict[str, FileHash]) -> str:
    """One source's sha256: its file's, or for a directory the sha256 over its files' relative paths and
    sha256s."""
    files = files_of(source)
    if len(files) == 1 and files[0] == Path(source):
        return by_path[str(files[0])].sha256
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.relative_to(source).as_posix()}\0{by_path[str(f)].sha256}\n".encode())
    return h.hexdigest()


def check_pin(contract_path: Path, pinned: str | None, hashes: list[FileHash]) -> None:
    if pinned and pin_of(hashes) != pinned:
        raise PinMismatch(
            f"{contract_path}: source.sha256 is {pinned[:12]}..., but the {len(hashes)} source file(s) hash to "
            f"{pin_of(hashes)[:12]}... (`dataengine pin {contract_path}` prints the full value): these are not "
            "the pinned sources"
        )
