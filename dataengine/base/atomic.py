"""Crash safety: files appear whole or not at all, and one writer owns an output directory at a time."""

from __future__ import annotations

import errno
import hashlib
import os
from pathlib import Path

from dataengine.base.errors import EngineError


class OutputError(EngineError):
    """The output directory cannot be used (unwritable, locked by another writer, disk full)."""


# Fault injection for the crash tests (tests/test_faults.py): DATAENGINE_FAULT_AT=N kills this process with
# SIGKILL, as `kill -9` would, just after its N-th file publish (the rename); N:before kills just before it,
# the bytes written under their temporary name; N:enospc and N:erofs make that publish fail as a full disk
# or a read-only file system would. DATAENGINE_FAULT_LOG=FILE appends "pid path" per publish, so a test can
# count the points. Unset, each publish costs one comparison.
_FAULT_AT = os.environ.get("DATAENGINE_FAULT_AT")
_FAULT_LOG = os.environ.get("DATAENGINE_FAULT_LOG")
_published = 0
_ERRORS = {"enospc": errno.ENOSPC, "erofs": errno.EROFS}


def _fault_point(path: Path, before: bool) -> None:
    global _published
    if _FAULT_AT is None and _FAULT_LOG is None:
        return
    n, _, mode = (_FAULT_AT or "").partition(":")
    if before:
        if n and _published + 1 == int(n):
            if mode == "before":
                os.kill(os.getpid(), 9)
            if mode in _ERRORS:
                raise OSError(_ERRORS[mode], os.strerror(_ERRORS[mode]), str(path))
        return
    _published += 1
    if _FAULT_LOG:
        with open(_FAULT_LOG, "a") as f:
            f.write(f"{os.getpid()} {path}\n")
    if n and not mode and _published == int(n):
        os.kill(os.getpid(), 9)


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
        _fault_point(path, before=True)
        os.replace(tmp, path)
        _fault_point(path, before=False)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write ({e.strerror})") from None


def write_text(path: Path, text: str) -> None:
    write_bytes(path, text.encode("utf-8"))


def commit(tmp: Path, path: Path) -> None:
    """Publish a file written elsewhere under a temporary name (e.g. by a video muxer)."""
    try:
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        _fault_point(path, before=True)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write ({e.strerror})") from None
    _fault_point(path, before=False)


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
