"""The quality detectors as a registry. Each detector is a small function declared with `@detector`: the
reason codes it emits, its tier, the thresholds that retune each code and, for a structural verdict no
contract may switch off (its data cannot be written), what it judges; the others say what they judge in
`contract.thresholds.DETECTORS`, which the contract layer validates `tiers.disable` against.

Detectors are judged in `Stage`s, each in the order it lists them: that order is the judging order, and
the first verdict names the episode's reason (the most specific detector comes first). A detector asks for
its inputs by parameter name, from the fields of `Evidence` (`c`, `th`, `lay`, `raw`, `se`, `ce`, ...) and
`found`, the findings of its stage so far; it returns a Finding, a list of them (None entries dropped) or
None.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from dataengine.contract.thresholds import DETECTORS, TierThresholds, how_to_tune
from dataengine.episode.findings import Finding

if TYPE_CHECKING:  # annotations only: the detector modules import this one
    from adapters.types import RawEpisode
    from dataengine.core.layout import Layout
    from dataengine.episode.canonicalize import CanonicalEpisode
    from dataengine.episode.episode_sync import SyncedEpisode


@dataclass(frozen=True)
class Evidence:
    """What the detectors of one episode may read."""

    c: object  # the Contract (tests pass a stub with the few attributes a detector reads)
    th: TierThresholds
    lay: Layout | None = None
    raw: RawEpisode | None = None
    se: SyncedEpisode | None = None
    ce: CanonicalEpisode | None = None
    quanta: dict | None = None  # (feature, slot) -> recorded resolution (stale.channel_quanta)
    skip: np.ndarray | None = None  # frames the consistency detectors do not judge (unsound inputs)
    segment: tuple[int, int] = (0, 0)  # Tier 3: the segment judged, [start, stop)
    trim: tuple[int, int] = (0, 0)  # Tier 3: its stationary prefix and suffix


INPUTS = frozenset(f.name for f in fields(Evidence)) | {"found"}


@dataclass(frozen=True)
class Detector:
    """One detector's declaration, and the call that judges an episode with it."""

    judge: Callable | None  # None: judged elsewhere, declared here so that it is listed
    tier: int
    reads: Mapping[str, tuple[str, ...]]  # each code it emits -> the thresholds that retune it
    structural: str | None = None  # what it judges, when no contract may switch it off
    where: str | None = None  # the module that judges it, when not a stage of this package
    inputs: tuple[str, ...] = ()  # the judge's parameters: the evidence it reads

    @property
    def codes(self) -> tuple[str, ...]:
        return tuple(self.reads)

    @property
    def switchable(self) -> bool:
        return self.structural is None

    def judges(self, code: str) -> str:
        return self.structural if self.structural is not None else DETECTORS[code]

    def __call__(self, ev: Evidence, found: list[Finding]) -> list[Finding]:
        got = self.judge(**{p: tuple(found) if p == "found" else getattr(ev, p) for p in self.inputs})
        if got is None:
            return []
        if isinstance(got, Finding):
            return [got]
        return [f for f in got if f is not None]


def _per_code(codes: tuple[str, ...], reads) -> dict[str, tuple[str, ...]]:
    """`reads` of one code, or a mapping for a detector of several."""
    if isinstance(reads, Mapping):
        if set(reads) - set(codes):
            raise ValueError(f"reads names codes not emitted: {sorted(set(reads) - set(codes))}")
        return {code: tuple(reads.get(code, ())) for code in codes}
    if len(codes) > 1 and reads:
        raise ValueError(f"{codes}: map each code to the thresholds that retune it")
    return {code: tuple(reads) for code in codes}


def detector(*codes: str, tier: int, reads=(), structural: str | None = None):
    """Declares a function a detector of `codes` (the function itself is returned unchanged, with its
    declaration as `fn.detector`). `reads`: the thresholds that retune it (a mapping code -> names for a
    detector of several codes). `structural`: what it judges, for a verdict no contract may switch off."""

    if not codes:
        raise ValueError("a detector emits at least one code")
    per_code = _per_code(codes, reads)

    def declare(fn: Callable) -> Callable:
        inputs = tuple(inspect.signature(fn).parameters)
        unknown = set(inputs) - INPUTS
        if unknown:
            raise TypeError(f"{fn.__name__}: no evidence named {sorted(unknown)}; known: {sorted(INPUTS)}")
        fn.detector = Detector(fn, tier, per_code, structural, inputs=inputs)
        return fn

    return declare


def declared(*codes: str, tier: int, where: str, reads=(), structural: str | None = None) -> Detector:
    """A detector judged outside the episode stages (pass 2's camera checks), listed with them."""
    return Detector(None, tier, _per_code(codes, reads), structural, where)


class Stage:
    """Detectors judged together, in the order given (the judging order)."""

    def __init__(self, name: str, *judges: Callable | Detector):
        self.name = name
        self.detectors = tuple(j if isinstance(j, Detector) else j.detector for j in judges)

    def __call__(self, ev: Evidence) -> list[Finding]:
        """Every detector's findings, in order."""
        found: list[Finding] = []
        for d in self.detectors:
            found += d(ev, found)
        return found

    def first(self, ev: Evidence) -> Finding | None:
        """The first finding; the detectors after the one that gives it are not judged."""
        for d in self.detectors:
            got = d(ev, [])
            if got:
                return got[0]
        return None


# --- the generated list -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Listed:
    """One line of the list of detectors: a code, in judging order."""

    code: str
    tier: int
    judges: str
    tune: str


def listing(stages) -> list[Listed]:
    """Each code once, where it is first judged; a code several detectors emit joins their thresholds."""
    order: list[str] = []
    by_code: dict[str, list[Detector]] = {}
    for stage in stages:
        for d in stage.detectors:
            for code in d.codes:
                if code not in by_code:
                    order.append(code)
                by_code.setdefault(code, []).append(d)
    return [_listed(code, by_code[code]) for code in order]


def code_reads(detectors: list[Detector], code: str) -> tuple[str, ...]:
    """The thresholds that retune a code, over every detector that emits it, in order."""
    return tuple(dict.fromkeys(k for d in detectors for k in d.reads[code]))


def _listed(code: str, ds: list[Detector]) -> Listed:
    judges = "; ".join(dict.fromkeys(d.judges(code) for d in ds))
    where = "; ".join(dict.fromkeys(f"judged in {d.where}" for d in ds if d.where))
    if where:
        judges = f"{judges} ({where})"
    if ds[0].switchable:
        return Listed(code, ds[0].tier, judges, how_to_tune(code))
    keys = code_reads(ds, code)
    retune = f"tiers.{', '.join(keys)} retune{'s' if len(keys) == 1 else ''} it; " if keys else ""
    return Listed(code, ds[0].tier, judges, f"{retune}structural: cannot be switched off")


def plain_lines(rows: list[Listed]) -> list[str]:
    """One line a code: code, tier, what it judges, how to retune it."""
    w = max((len(r.code) for r in rows), default=0)
    return [f"{r.code:<{w}}  tier {r.tier}  {r.judges}  |  {r.tune}" for r in rows]


def markdown_table(rows: list[Listed]) -> str:
    lines = ["| code | tier | what it judges | how to retune it |", "|---|---|---|---|"]
    lines += [f"| `{r.code}` | {r.tier} | {r.judges} | {r.tune} |" for r in rows]
    return "\n".join(lines) + "\n"
