"""Interchangeable executors for work units: a local process pool (default) or Ray, a local Ray or an
existing cluster (`RAY_ADDRESS`, or the CLI's `--ray-address`).

Units are plain top-level functions with picklable arguments; results come back in submission order, so
outputs never depend on the executor or the worker count. Units are submitted through a bounded window
(a few per worker), so a million episodes never mean a million pending futures or object refs in the
driver, and the units themselves may come from a generator.
"""

from __future__ import annotations

import atexit
import os
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from importlib import import_module
from itertools import islice
from multiprocessing import get_context
from pathlib import Path

from dataengine.base.errors import EngineError
from dataengine.base.extras import require

EXECUTORS = ("local", "ray")
IN_FLIGHT_PER_WORKER = 2  # keeps every worker busy while the driver collects in order
MAX_RETRIES = 3  # a Ray task whose worker process or node dies is run again (units are idempotent)


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def threads_per_unit(executor: str, workers: int | None, units: int) -> int:
    """Threads each unit may use (the AV1 encoder's `lp`, and pass 2's video decoders), so that workers x
    threads fills the machine.

    Locally, the cores are split between the units that run at once: `--workers 1` lets one encoder use
    every core, the default (one worker per core) gives each encoder one thread. Measured here on 2 cores,
    both splits encode at the same rate (benchmarks/convert.py); on 16 cores one encoder per core is the
    choice, because SVT-AV1 at 640x480 keeps few threads busy (a frame has few superblock rows to work on
    at once) while episodes are independent. A decoder on one thread spends less CPU per frame than on
    FFmpeg's automatic threads (dav1d, 640x480: 1.96 against 2.49 ms, benchmarks/copy_check.py), which
    only pays where cores are idle. A Ray task holds one CPU in Ray's accounting, so it gets one.
    """
    if executor == "ray":
        return 1
    running = max(1, min(workers or default_workers(), units))
    return max(1, default_workers() // running)


def check_executor(executor: str) -> None:
    if executor not in EXECUTORS:
        raise EngineError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        require("ray", "--executor ray")


def _windowed(submit: Callable, result: Callable, units: Iterator, window: int) -> Iterator:
    """Results of every unit, in order, with at most `window` submitted and not yet collected."""
    pending: deque = deque()
    for u in units:
        pending.append(submit(u))
        if len(pending) >= window:
            yield result(pending.popleft())
    while pending:
        yield result(pending.popleft())


def run_units(
    fn: Callable,
    units: Iterable[tuple],
    executor: str = "local",
    workers: int | None = None,
    preload: tuple[str, ...] = (),
) -> Iterator:
    """Yield fn(*unit) for every unit, in order. `preload`: modules the units import on first use (the
    video and kinematics libraries), imported in the driver before a local pool forks, so that each
    worker inherits them instead of importing them again (about 0.2 s a worker)."""
    check_executor(executor)
    units = iter(units)
    if executor == "ray":
        yield from _ray(fn, units, workers)
        return
    workers = workers or default_workers()
    head = list(islice(units, 2))
    if workers <= 1 or len(head) <= 1:  # nothing to spread: no pool to start
        for u in _chain(head, units):
            yield fn(*u)
        return
    # fork keeps start-up cheap; each worker imports nothing new
    for module in preload:
        import_module(module)
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("fork"), initializer=_die_with_parent
    ) as pool:
        yield from _windowed(
            lambda u: pool.submit(fn, *u),
            lambda f: f.result(),
            _chain(head, units),
            IN_FLIGHT_PER_WORKER * workers,
        )


def _die_with_parent() -> None:
    """A pool worker exits when its driver dies (kill -9 included) instead of lingering as an orphan that
    holds memory and file handles (Linux: PR_SET_PDEATHSIG; elsewhere nothing)."""
    try:
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _chain(head: list, rest: Iterator) -> Iterator:
    yield from head
    yield from rest


# --- Ray ----------------------------------------------------------------------------------------------


def ray_address() -> str | None:
    return os.environ.get("RAY_ADDRESS") or None


def _connect(workers: int | None):
    """Ray, initialised once per process: connected to the cluster RAY_ADDRESS names (its resources are
    its own: none are passed), or a local one of `workers` CPUs. Shut down when the process exits."""
    require("ray", "--executor ray")
    import ray

    if ray.is_initialized():
        return ray
    address = ray_address()
    quiet = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    if address:
        _reachable(address)
    try:
        if address:
            ray.init(address=address, **quiet)
        else:  # "local": a new cluster even when one started by `ray start` runs on this machine
            _short_ray_tmpdir()
            ray.init(address="local", num_cpus=workers or default_workers(), **quiet)
    except (ConnectionError, RuntimeError, ValueError) as e:
        where = f"the Ray cluster at {address}" if address else "a local Ray cluster"
        raise EngineError(f"cannot start or connect to {where}: {str(e).splitlines()[0]}") from None
    atexit.register(ray.shutdown)
    return ray


RAY_SOCKET_ROOM = 107 - 70  # AF_UNIX paths hold 107 bytes; a session's plasma socket adds about 70


def _short_ray_tmpdir() -> None:
    """A local Ray cluster keeps its sockets under RAY_TMPDIR, else the temporary directory: under a long
    TMPDIR (a cluster job's, a test runner's) they would not fit, so Ray gets /tmp unless RAY_TMPDIR says."""
    import tempfile

    if not os.environ.get("RAY_TMPDIR") and len(tempfile.gettempdir()) > RAY_SOCKET_ROOM:
        os.environ["RAY_TMPDIR"] = "/tmp"


def _reachable(address: str) -> None:
    """A cluster address that does not answer is refused in a second, not after Ray's minute of retries."""
    import socket

    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return  # "auto" and other forms: Ray resolves them
    try:
        socket.create_connection((host, int(port)), timeout=3).close()
    except OSError as e:
        raise EngineError(
            f"cannot start or connect to the Ray cluster at {address}: {e.strerror or e} "
            "(is it running? `ray start --head` prints its address)"
        ) from None


def _tasks_in_flight(ray, workers: int | None) -> int:
    """--workers with a cluster is the number of tasks in flight; by default, twice its CPUs."""
    if workers:
        return workers if ray_address() else IN_FLIGHT_PER_WORKER * workers
    return IN_FLIGHT_PER_WORKER * max(1, int(ray.cluster_resources().get("CPU", 1)))


def _ray(fn: Callable, units: Iterator, workers: int | None) -> Iterator:
    ray = _connect(workers)
    remote = ray.remote(max_retries=MAX_RETRIES)(fn)
    yield from _windowed(lambda u: remote.remote(*u), ray.get, units, _tasks_in_flight(ray, workers))


def _probe(root: str, name: str) -> str:
    """Runs on one node: write a file into the output directory (which must be shared storage)."""
    import socket

    p = Path(root) / name
    p.write_text(socket.gethostname())
    return socket.gethostname()


def check_shared_output(out: Path, executor: str, workers: int | None = None) -> None:
    """With Ray, every node must see the output directory: a task on each node writes a probe file there,
    and the driver must find it. Refused in one line otherwise, before any work is sent."""
    if executor != "ray":
        return
    ray = _connect(workers)
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    nodes = [n for n in ray.nodes() if n.get("Alive") and (n.get("Resources") or {}).get("CPU")]
    probe = ray.remote(max_retries=0)(_probe)
    token = uuid.uuid4().hex[:12]
    for n in nodes:
        name = f".probe-{token}-{n['NodeID'][:12]}"
        ref = probe.options(
            scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)
        ).remote(str(Path(out).resolve()), name)
        try:
            host = ray.get(ref)
        except Exception as e:  # the task's OSError, wrapped by Ray
            cause = str(e).strip().splitlines()[-1]
            raise EngineError(
                f"{out}: node {n.get('NodeManagerAddress')} cannot write the output directory ({cause}); "
                "with --executor ray it must be shared storage that every node sees"
            ) from None
        p = Path(out) / name
        if not p.is_file():
            raise EngineError(
                f"{out}: a file written there by node {host} ({n.get('NodeManagerAddress')}) is not visible "
                "here; with --executor ray the output must be shared storage that every node sees"
            )
        p.unlink()
