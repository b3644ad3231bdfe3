"""Interchangeable executors for work units: a local process pool (default) or Ray, a local Ray or an
existing cluster (`RAY_ADDRESS`, or the CLI's `--ray-address`).

Units are plain top-level functions with picklable arguments; results come back in submission order, so
outputs never depend on the executor or the worker count. Units are submitted through a bounded window
(a few per worker), so a million episodes never mean a million pending futures or object refs in the
driver, and the units themselves may come from a generator.

Inside `shared(...)`, every run_units call of that executor, from any thread, submits to one pool (or one
Ray connection) and all of them together keep at most one window in flight, shared fairly between the
calls running at once: `corpus build` builds several profiles at a time this way, so a small profile's
tail or its driver-side steps never leave the workers idle.
"""

from __future__ import annotations

import atexit
import os
import threading
import uuid
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from importlib import import_module
from itertools import islice
from multiprocessing import get_context
from pathlib import Path

from dataengine.base import forksafe  # noqa: F401 - registers its fork hook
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
    if _shared is not None and _shared.executor == executor:  # the pool is busy with other callers' units
        units = _shared.workers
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
    if _shared is not None and _shared.executor == executor:
        yield from _shared.run(fn, units)
        return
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
            lambda u: _pool_submit(pool, fn, u),
            _pool_result,
            _chain(head, units),
            IN_FLIGHT_PER_WORKER * workers,
        )


class SharedExecutor:
    """One local pool or Ray connection for every run_units call inside `shared`, from any thread. All calls
    together hold at most `window` units in flight; a call holds at most its fair share (the window over
    the calls running at once, at least 1), so none starves. A call that cannot take a slot while it holds
    some collects its own oldest result first, so no call ever waits on a slot that only it could free."""

    def __init__(self, executor: str, workers: int | None, preload: tuple[str, ...] = ()):
        self.executor = executor
        self.cancelled: str | None = None
        self._cond = threading.Condition()
        self._used = self._active = 0
        self._pool = None
        if executor == "ray":
            ray = _connect(workers)
            self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
            self.window = _tasks_in_flight(ray, workers)
            self._ray, self._remotes = ray, {}
            return
        self.workers = workers or default_workers()
        self.window = IN_FLIGHT_PER_WORKER * self.workers
        if self.workers <= 1:  # as run_units with one worker: units run in this process, one at a time
            self._inline = threading.Lock()
            return
        for module in preload:
            import_module(module)
        self._pool = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=get_context("fork"), initializer=_die_with_parent
        )
        self._pool.submit(os.getpid).result()  # fork every worker now, before the callers' threads start

    def _submit(self, fn: Callable, unit: tuple):
        if self._pool is not None:
            return _pool_submit(self._pool, fn, unit)
        if self.executor == "local":
            return _run_inline(self._inline, fn, unit)
        remote = self._remotes.get(fn)
        if remote is None:
            remote = self._remotes[fn] = self._ray.remote(max_retries=MAX_RETRIES)(fn)
        return remote.remote(*unit)

    def _result(self, handle):
        return _pool_result(handle) if self.executor == "local" else self._ray.get(handle)

    def _take(self, held: int) -> bool:
        """A slot for one more unit of a call holding `held`; False when it must collect one first."""
        with self._cond:
            while self._used >= self.window or held >= max(1, self.window // max(1, self._active)):
                if held or self.cancelled:
                    return False
                self._cond.wait()
            self._used += 1
            return True

    def _give(self) -> None:
        with self._cond:
            self._used -= 1
            self._cond.notify_all()

    def _collect(self, handle):
        try:
            return self._result(handle)
        finally:
            self._give()

    def run(self, fn: Callable, units: Iterator) -> Iterator:
        with self._cond:
            self._active += 1
        pending: deque = deque()
        try:
            for u in units:
                while not self._take(len(pending)):
                    if self.cancelled:
                        raise EngineError(self.cancelled)
                    yield self._collect(pending.popleft())
                pending.append(self._submit(fn, u))
            while pending:
                yield self._collect(pending.popleft())
        finally:
            for h in pending:  # a caller that stopped early (an error): its units still end, unread
                try:
                    self._collect(h)
                except Exception:  # noqa: BLE001 - the caller is already leaving with its own error
                    pass
            with self._cond:
                self._active -= 1
                self._cond.notify_all()

    def cancel(self, why: str) -> None:
        """Every call raises EngineError(why) at its next submission instead of going on."""
        with self._cond:
            self.cancelled = why
            self._cond.notify_all()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


_shared: SharedExecutor | None = None


@contextmanager
def shared(executor: str, workers: int | None = None, preload: tuple[str, ...] = ()):
    """Within the block, run_units calls of `executor` share one SharedExecutor (see the module's doc).
    `preload`: every caller's worker imports, imported before the local pool forks."""
    global _shared
    check_executor(executor)
    if _shared is not None:
        raise RuntimeError("executors.shared is not reentrant")
    pool = SharedExecutor(executor, workers, preload)
    _shared = pool
    try:
        yield pool
    finally:
        _shared = None
        pool.close()


def _run_inline(lock: threading.Lock, fn: Callable, unit: tuple) -> Future:
    """fn(*unit) run now in the calling thread, one unit at a time whichever thread calls, as a done Future
    (its error, if any, raised where the result is collected, as a pool's would be)."""
    done: Future = Future()
    with lock:
        try:
            done.set_result(fn(*unit))
        except Exception as e:  # noqa: BLE001 - handed to the collector, as a pool future does
            done.set_exception(e)
    return done


WORKER_DIED = (
    "a worker process died abruptly (killed, or out of memory?); what was finished is kept: run the same "
    "command again to resume"
)


def _pool_result(future: Future):
    """A pool unit's result; a worker that died (killed, out of memory) is one line, not a traceback."""
    try:
        return future.result()
    except BrokenProcessPool:
        raise EngineError(WORKER_DIED) from None


def _pool_submit(pool: ProcessPoolExecutor, fn: Callable, unit: tuple) -> Future:
    """pool.submit, where a pool broken by a worker's death since the last result says so in one line."""
    try:
        return pool.submit(fn, *unit)
    except BrokenProcessPool:
        raise EngineError(WORKER_DIED) from None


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
