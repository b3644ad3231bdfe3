"""The shared executor (`executors.shared`): several callers in threads submit to one local pool; each gets
its own results in order, all of them together never hold more than one window of units in flight, a
caller that fails or is cancelled stops alone, and a small caller among large ones finishes (no
starvation, no deadlock)."""

import os
import threading
import time

import pytest

from dataengine.base import executors
from dataengine.base.errors import EngineError


def slow_square(x: int, delay: float) -> tuple[int, int]:
    time.sleep(delay)
    return x * x, os.getpid()


def fails_on(x: int, bad: int) -> int:
    if x == bad:
        raise ValueError(f"unit {x} fails")
    return x


def _threads(targets) -> dict:
    out: dict = {}

    def run(name, fn):
        try:
            out[name] = fn()
        except Exception as e:  # noqa: BLE001 - the test inspects it
            out[name] = e

    ts = [threading.Thread(target=run, args=(n, f), name=n) for n, f in targets.items()]
    for t in ts:
        t.start()
    for t in ts:
        t.join(timeout=60)
        assert not t.is_alive(), "a caller of the shared executor never finished"
    return out


def test_callers_in_threads_share_one_pool_and_one_window(monkeypatch):
    peak, order = {"used": 0}, []
    take = executors.SharedExecutor._take

    def counting(self, held):
        ok = take(self, held)
        if ok:
            peak["used"] = max(peak["used"], self._used)
            order.append(threading.current_thread().name)
        return ok

    monkeypatch.setattr(executors.SharedExecutor, "_take", counting)
    with executors.shared("local", 2) as pool:
        assert pool.window == 2 * executors.IN_FLIGHT_PER_WORKER
        assert executors.threads_per_unit("local", 2, 1) == max(1, executors.default_workers() // 2)

        def caller(n):
            return lambda: list(executors.run_units(slow_square, ((i, 0.02) for i in range(n)), "local", 2))

        got = _threads({"a": caller(12), "b": caller(12), "small": caller(1)})
        pids = {p for r in got.values() for _, p in r}
    for name, n in (("a", 12), ("b", 12), ("small", 1)):
        assert [x for x, _ in got[name]] == [i * i for i in range(n)]  # each caller's own, in order
    assert pids and os.getpid() not in pids and len(pids) <= 2  # one pool of 2 workers for all callers
    assert peak["used"] <= pool.window
    # the callers' submissions interleave: no caller had the window to itself until it was done
    firsts = [order.index(n) for n in ("a", "b")]
    lasts = [len(order) - 1 - order[::-1].index(n) for n in ("a", "b")]
    assert max(firsts) < min(lasts)


def test_a_failing_unit_fails_its_caller_only():
    with executors.shared("local", 2):
        got = _threads(
            {
                "bad": lambda: list(executors.run_units(fails_on, ((i, 3) for i in range(8)), "local", 2)),
                "good": lambda: list(executors.run_units(fails_on, ((i, -1) for i in range(8)), "local", 2)),
            }
        )
    assert isinstance(got["bad"], ValueError) and "unit 3 fails" in str(got["bad"])
    assert got["good"] == list(range(8))


def test_cancel_stops_every_caller_at_its_next_unit():
    with executors.shared("local", 2) as pool:
        seen = []

        def caller():
            for x in executors.run_units(slow_square, ((i, 0.05) for i in range(200)), "local", 2):
                seen.append(x)
                if len(seen) == 3:
                    pool.cancel("cancelled: a test")

        got = _threads({"c": caller})
    assert isinstance(got["c"], EngineError) and "cancelled: a test" in str(got["c"])
    assert 3 <= len(seen) < 200


def test_shared_is_not_reentrant_and_names_a_bad_executor():
    with pytest.raises(EngineError, match="unknown executor"):
        with executors.shared("threads"):
            pass
    with executors.shared("local", 2):
        with pytest.raises(RuntimeError, match="not reentrant"):
            with executors.shared("local", 2):
                pass
    assert executors._shared is None


def test_one_worker_runs_every_callers_units_in_this_process_one_at_a_time():
    """As run_units with `--workers 1`: no pool, so a unit sees the driver's state (the crash tests count
    the driver's file publishes) and units of concurrent callers never overlap."""
    running, overlap = [0], [0]
    guard = threading.Lock()

    def tracked(x):
        with guard:
            running[0] += 1
            overlap[0] = max(overlap[0], running[0])
        time.sleep(0.005)
        with guard:
            running[0] -= 1
        return slow_square(x, 0)

    with executors.shared("local", 1):
        got = _threads(
            {
                n: (lambda: list(executors.run_units(tracked, ((i,) for i in range(6)), "local", 1)))
                for n in "ab"
            }
        )
    for name in "ab":
        assert got[name] == [(i * i, os.getpid()) for i in range(6)]
    assert overlap[0] == 1


def dies(x: int) -> int:
    if x == 2:
        os.kill(os.getpid(), 9)
    return x


def test_a_worker_killed_mid_unit_is_one_line_naming_the_resume():
    for shared in (True, False):
        with pytest.raises(EngineError, match="worker process died abruptly") as e:
            if shared:
                with executors.shared("local", 2):
                    list(executors.run_units(dies, ((i,) for i in range(6)), "local", 2))
            else:
                list(executors.run_units(dies, ((i,) for i in range(6)), "local", 2))
        assert "\n" not in str(e.value) and "run the same command again" in str(e.value)
