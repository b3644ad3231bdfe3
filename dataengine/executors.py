"""Interchangeable executors for per-episode work units: a local process pool (default) or Ray.

Units are plain top-level functions with picklable arguments; results come back in submission order, so
outputs never depend on the executor or the worker count.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from .errors import EngineError

EXECUTORS = ("local", "ray")


def default_workers() -> int:
    return max(1, os.cpu_count() or 1)


def check_executor(executor: str) -> None:
    if executor not in EXECUTORS:
        raise EngineError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")


def run_units(
    fn: Callable,
    units: Iterable[tuple],
    executor: str = "local",
    workers: int | None = None,
) -> Iterator:
    """Yield fn(*unit) for every unit, in order."""
    units = list(units)
    check_executor(executor)
    workers = workers or default_workers()
    if executor == "ray":
        yield from _ray(fn, units, workers)
        return
    if workers <= 1 or len(units) <= 1:
        for u in units:
            yield fn(*u)
        return
    # fork keeps start-up cheap; each worker imports nothing new
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("fork")) as pool:
        futures = [pool.submit(fn, *u) for u in units]
        for f in futures:
            yield f.result()


def _ray(fn: Callable, units: list[tuple], workers: int) -> Iterator:
    try:
        import ray
    except ImportError:
        raise EngineError("--executor ray needs the `ray` package (pip install 'ray==2.61.0')") from None
    started = False
    if not ray.is_initialized():
        # a local cluster unless RAY_ADDRESS points at one; never expose a dashboard
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
        started = True
    try:
        remote = ray.remote(fn)
        refs = [remote.remote(*u) for u in units]
        for r in refs:
            yield ray.get(r)
    finally:
        if started:
            ray.shutdown()
