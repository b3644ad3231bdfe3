"""Static messages: logged at time 0 in a recording whose other messages carry wall-clock times.

Recorders write latched data this way (a calibration, `/tf_static`, a robot description): log time 0 says
"valid from the start", not "recorded in 1970". Taken literally, one such message stretches a 2024 recording
over 55 years. Here they are re-stamped to the first other message and counted, so the span is the real one
and a stream made only of them is known to be static (held over the whole episode).

A recording in simulated time (every log time near 0) has no static messages: its time 0 is its first step.
"""

from __future__ import annotations

import numpy as np

WALL_CLOCK_NS = 946_684_800 * 1_000_000_000  # 2000-01-01: later log times are wall-clock, earlier simulated


def recording_start(log_ns: list[np.ndarray]) -> int | None:
    """The first wall-clock log time when some messages are logged at 0 (they are static), else None."""
    nonzero = [int(a[a > 0].min()) for a in log_ns if len(a) and (a > 0).any()]
    has_zero = any(len(a) and (a == 0).any() for a in log_ns)
    if not has_zero or not nonzero or min(nonzero) < WALL_CLOCK_NS:
        return None
    return min(nonzero)


def restamp(log_ns: np.ndarray, header_ns: np.ndarray | None, start: int) -> tuple[np.ndarray, object, int]:
    """(log, header, count): static messages moved to `start`, their header stamps too where those are not
    wall-clock times either (a latched message stamped 0)."""
    static = log_ns == 0
    n = int(static.sum())
    if not n:
        return log_ns, header_ns, 0
    log_ns = np.where(static, start, log_ns)
    if header_ns is not None:
        header_ns = np.where(static & (header_ns < WALL_CLOCK_NS), start, header_ns)
    return log_ns, header_ns, n


def settle(ep) -> None:
    """Re-stamp the static messages of a RawEpisode's streams and cameras in place; their counts go to
    `ep.metadata["static_messages"]` (topic -> count)."""
    streams = [*ep.streams.values(), *ep.images.values()]
    start = recording_start([np.asarray(s.recv_ns, dtype=np.int64) for s in streams])
    if start is None:
        return
    counts: dict[str, int] = {}
    for s in streams:
        recv, header, n = restamp(np.asarray(s.recv_ns, dtype=np.int64), s.header_ns, start)
        if n:
            s.recv_ns, s.header_ns = recv, header
            counts[s.name] = n
    if counts:
        ep.metadata["static_messages"] = counts
