"""Every check code as the registry holds it: what it checks (report.CHECKS), the kinds of dataset it applies
to and the levels it runs at. `dataengine-validate --list-checks` prints it; README.md carries it as a
table between the markers below (a test keeps the two equal)."""

from __future__ import annotations

from . import (
    codec,
    core,
    dataset,
    episode,
    files,
    generic,
    generic_episode,
    generic_meta,
    generic_stats,
    stats_check,
    video,
)
from .registry import DEPTHS, KINDS, LEVELS, REGISTRY, Check
from .report import CHECKS

README_BEGIN = "<!-- checks: generated from the registry by validator.catalog.markdown(); do not edit -->"
README_END = "<!-- checks: end -->"
# every module that registers checks: imported for that (a test holds this to the @check users)
MODULES = (
    codec,
    core,
    dataset,
    episode,
    files,
    generic,
    generic_episode,
    generic_meta,
    generic_stats,
    stats_check,
    video,
)


def by_code() -> dict[str, list[Check]]:
    """Each code, in the report's order, with the registered functions that report it."""
    out: dict[str, list[Check]] = {code: [] for code in CHECKS}
    for c in REGISTRY:
        for code in c.codes:
            out.setdefault(code, []).append(c)
    return out


def mismatches() -> list[str]:
    """What keeps the registry from matching CHECKS: a code nothing reports, or one CHECKS lacks."""
    found = by_code()
    return [f"{code}: no registered check reports it" for code in CHECKS if not found[code]] + [
        f"{code}: registered ({found[code][0].fn.__module__}.{found[code][0].fn.__qualname__}) but not in CHECKS"
        for code in found
        if code not in CHECKS
    ]


def kinds_of(code: str) -> list[str]:
    return [k for k in KINDS if any(k in c.kinds for c in by_code()[code])]


def levels_of(code: str) -> list[str]:
    return [lv for lv in LEVELS if any(c.level == lv for c in by_code()[code])]


def depths_of(code: str) -> list[str]:
    """The --level depths its parts run from (a part of depth meta runs at every level)."""
    return [d for d in DEPTHS if any(c.depth == d for c in by_code()[code])]


def _rows() -> list[tuple[str, str, str, str, str]]:
    problems = mismatches()
    if problems:
        raise AssertionError("the registry does not match report.CHECKS: " + "; ".join(problems))
    return [
        (code, ", ".join(kinds_of(code)), ", ".join(levels_of(code)), ", ".join(depths_of(code)), what)
        for code, what in CHECKS.items()
    ]


def lines() -> list[str]:
    """One line per check: code, the kinds it applies to, where it runs, from which --level, what it checks
    (never wrapped)."""
    rows = [("check", "applies to", "runs per", "--level", "what")] + _rows()
    w = [max(len(r[k]) for r in rows) for k in range(4)]
    return [f"{a:<{w[0]}}  {b:<{w[1]}}  {c:<{w[2]}}  {d:<{w[3]}}  {e}" for a, b, c, d, e in rows]


def markdown() -> str:
    """The README's table, between its markers."""
    out = [README_BEGIN, "", "| check | applies to | runs per | `--level` | what |", "|---|---|---|---|---|"]
    out += [f"| `{a}` | {b} | {c} | {d} | {_cell(e)} |" for a, b, c, d, e in _rows()]
    return "\n".join([*out, "", README_END])


def _cell(text: str) -> str:
    return text.replace("|", "\\|")
