"""Crash safety: files appear whole or not at all, and one writer owns an output directory at a time."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .errors import EngineError


class OutputError(EngineError):
    """The output directory cannot be used (unwritable, locked by another writer, disk full)."""


def tmp_name(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def write_bytes(path: Path, data: bytes) -> None:
    """Write to a hidden temporary sibling, fsync, then rename over `path` (atomic on POSIX)."""
    tmp = tmp_name(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write ({e.strerror})") from None


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def commit(tmp: Path, path: Path) -> None:
    """Publish a file written elsewhere under a temporary name (e.g. by a video muxer)."""
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def clean_temporaries(root: Path) -> int:
    """Remove temporary files a killed run left behind (they were never visible under a final name)."""
    n = 0
    for p in root.rglob(".*.tmp-*"):
        if p.is_file():
            p.unlink(missing_ok=True)
            n += 1
    return n


class DirectoryLock:
    """An exclusive lock file in the output directory. A second writer refuses with the holder's pid; a lock
    whose process has died is taken over."""

    def __init__(self, root: Path):
        self.path = root / ".dataengine.lock"
        self.held = False

    def __enter__(self):
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(
                f"{self.path.parent}: cannot create the output directory ({e.strerror})"
            ) from None
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pid = self._holder()
                if pid is not None and _alive(pid):
                    raise OutputError(
                        f"{self.path.parent}: another writer (pid {pid}) is using this output "
                        f"directory; wait for it or remove {self.path} if it is gone"
                    ) from None
                self.path.unlink(missing_ok=True)  # stale: its process is gone
                continue
            except OSError as e:
                raise OutputError(
                    f"{self.path.parent}: cannot write the output directory ({e.strerror})"
                ) from None
            with os.fdopen(fd, "w") as f:
                f.write(str(os.getpid()))
            self.held = True
            return self
        raise OutputError(f"{self.path}: cannot take the lock")

    def holder_alive(self) -> int | None:
        """The pid of a live process holding this lock, else None."""
        pid = self._holder()
        return pid if pid is not None and _alive(pid) else None

    def _holder(self) -> int | None:
        try:
            return int(self.path.read_text().strip() or "0") or None
        except (OSError, ValueError):
            return None

    def __exit__(self, *exc):
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False
        return False


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
