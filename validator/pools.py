"""Process pools for validating episodes and hashing files in parallel."""

from __future__ import annotations

import tempfile
from multiprocessing import get_context

# forkserver listens on a Unix socket under the temporary directory (`pymp-XXXX/listener-XXXX`), and such a
# path may hold 107 bytes: under a long TMPDIR (a cluster job's, a test runner's) it cannot start
SOCKET_PATH_MAX = 107 - 40


def pool_context():
    """forkserver (forking a process that already runs threads can hang), or spawn where the temporary
    directory's path is too long for forkserver's socket."""
    return get_context("forkserver" if len(tempfile.gettempdir()) <= SOCKET_PATH_MAX else "spawn")
