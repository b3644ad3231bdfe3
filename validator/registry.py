"""The checks, registered: each function that reports a check code, with the code(s) it reports, where it
runs, the kinds of dataset it applies to and what it reads. `validator.catalog` lists them (`--list-checks`,
the README table) and holds them to report.CHECKS.

Levels: `dataset` (once per dataset), `file` (per data or video file), `episode` (per episode, in a worker)
and `video` (per episode and view, on one decode of its file). The episode and video levels run as loops
over their registered checks (`run`), in the order they are defined: that order is the report's order.
The dataset and file levels are called where their flow needs them (validator.core, validator.generic).

Depths: what a check reads, for `--level`. `meta` reads metadata, parquet footers and container headers
(and hashes files); `data` also reads the rows' values; `full` also decodes video frames. By default the
dataset and file levels are `meta`, the episode level `data` and the video level `full`; a check that
reads more than its level suggests says so (`depth=`)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from itertools import groupby

OURS, FOREIGN = "ours", "foreign"  # written by this engine (canonical 80-D), or any other LeRobot dataset
KINDS = (OURS, FOREIGN)
LEVELS = ("dataset", "file", "episode", "video")
DEPTHS = ("meta", "data", "full")  # --level: each reads what the one before it reads, and more
DEFAULT_DEPTH = {"dataset": "meta", "file": "meta", "episode": "data", "video": "full"}


@dataclass(frozen=True)
class Check:
    codes: tuple[str, ...]
    level: str
    kinds: tuple[str, ...]
    reads: str  # what the check reads, in a few words
    fn: Callable
    each: str | None  # the context attribute listing what the check runs once for (a feature, a view)
    depth: str = "full"  # the shallowest --level that runs it (DEPTHS)


REGISTRY: list[Check] = []


def check(
    *codes: str,
    level: str,
    reads: str,
    kinds: tuple[str, ...] = KINDS,
    each: str | None = None,
    depth: str | None = None,
):
    """Register the decorated function as the one that reports `codes` at `level`."""
    depth = depth or DEFAULT_DEPTH[level]
    assert codes and level in LEVELS and set(kinds) <= set(KINDS) and depth in DEPTHS, (codes, level, kinds)

    def register(fn: Callable) -> Callable:
        REGISTRY.append(Check(tuple(codes), level, tuple(kinds), reads, fn, each, depth))
        return fn

    return register


def within(depth: str, limit: str) -> bool:
    """Whether a check of `depth` runs at `--level limit`."""
    return DEPTHS.index(depth) <= DEPTHS.index(limit)


def checks(level: str, kind: str, limit: str = "full") -> list[Check]:
    """The registered checks of one level and kind of dataset that run at `--level limit`, in their order."""
    return [c for c in REGISTRY if c.level == level and kind in c.kinds and within(c.depth, limit)]


def beyond(limit: str, kind: str) -> list[Check]:
    """The checks of this kind of dataset that `--level limit` leaves out."""
    return [c for c in REGISTRY if kind in c.kinds and not within(c.depth, limit)]


def run(suite: list[Check], ctx) -> bool:
    """Every check of `suite` on `ctx`. Consecutive checks with the same `each` go item by item (all of them
    for the state, then all for the action), so findings come in that order. A check returning False ends
    its item's checks, or, outside an `each` run, every check after it: run returns False then."""
    for each, group in groupby(suite, key=lambda c: c.each):
        members = list(group)
        if each is None:
            for c in members:
                if c.fn(ctx) is False:
                    return False
            continue
        for item in getattr(ctx, each):
            for c in members:
                if c.fn(ctx, item) is False:
                    break
    return True
