"""`dataengine-validate DATASET... [--json report.json] [--junit junit.xml] [--sample N] [--workers N] [--strict]`;
`dataengine-validate --list-checks` prints every check.

Exit codes: 0 every check passed, 1 a check failed, 2 usage error (e.g. a path that is not a directory).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .core import validate
from .report import Report

# rich usage-error panels on a terminal only: off one, click's plain one-line error (a panel wraps to COLUMNS)
app = typer.Typer(
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich" if sys.stderr.isatty() else None,
)


def _console(stderr: bool = False) -> Console:
    """Styled and wrapped on a terminal; in a log one line per message and tables at their natural width
    (a path or number is never split, whatever COLUMNS says). The engine's dataengine/base/console.py does the
    same; this package keeps its own copy."""
    if (sys.stderr if stderr else sys.stdout).isatty():
        return Console(stderr=stderr)
    return Console(stderr=stderr, width=100_000, soft_wrap=True)


out = _console()
err = _console(stderr=True)


def _table(rep: Report) -> Table:
    t = Table(title=f"dataengine-validate: {len(rep.datasets)} dataset(s), {rep.episodes_checked} episode(s)")
    for col in ("check", "checked", "failed", "status", "what"):
        t.add_column(col)
    for code, tally in rep.tallies.items():
        status = "failed" if tally.failed else ("skipped" if tally.checked == 0 else "passed")
        status = "warning" if status == "passed" and tally.warned else status
        style = {"failed": "red", "skipped": "yellow", "passed": "green", "warning": "yellow"}[status]
        note = tally.skipped if status == "skipped" and tally.skipped else rep.describe(code)
        failed = f"{tally.failed} (+{tally.warned} warnings)" if tally.warned else str(tally.failed)
        t.add_row(code, str(tally.checked), failed, f"[{style}]{status}[/]", note)
    return t


def _list_checks(value: bool) -> None:
    """Every check code, the kinds of dataset it applies to, where it runs and what it checks: one plain line
    each (never wrapped), from the registry."""
    if not value:
        return
    from .catalog import lines

    for line in lines():
        print(line)
    raise typer.Exit(0)


@app.command()
def main_cmd(
    datasets: Annotated[list[Path], typer.Argument(help="converted dataset directories")],
    json_out: Annotated[Path | None, typer.Option("--json", help="write the report as JSON")] = None,
    junit: Annotated[Path | None, typer.Option("--junit", help="write a JUnit XML report")] = None,
    sample: Annotated[
        int | None, typer.Option("--sample", min=1, help="check N random episodes per dataset")
    ] = None,
    workers: Annotated[int | None, typer.Option("--workers", min=1, help="parallel workers")] = None,
    level: Annotated[
        str,
        typer.Option(
            "--level",
            help="how deep to read: meta (metadata, parquet footers, container headers, file hashes; no row "
            "value, no frame), data (also the rows' values and the statistics) or full (also decodes every "
            "frame)",
        ),
    ] = "full",
    seed: Annotated[int, typer.Option("--seed", help="seed of --sample and of the random seeks")] = 0,
    allow_empty: Annotated[
        bool, typer.Option("--allow-empty", help="a dataset with no episode is valid (default: it fails)")
    ] = False,
    strict: Annotated[
        bool, typer.Option("--strict", help="warnings (e.g. a constant channel) fail the dataset too")
    ] = False,
    shard: Annotated[
        str | None,
        typer.Option(
            "--shard",
            help="I/N: validate shard I of N (episodes with index I mod N) into a partial "
            "--json report; `dataengine-validate merge` gives the verdict",
        ),
    ] = None,
    state_key: Annotated[
        list[str] | None,
        typer.Option(
            "--state-key",
            help="another writer's LeRobot dataset: the feature(s) holding the state, for the motion checks "
            "(repeat it or separate by commas; default observation.state, else one named like a state)",
        ),
    ] = None,
    action_key: Annotated[
        list[str] | None,
        typer.Option("--action-key", help="the same for the action (default action, else actions, *.action)"),
    ] = None,
    list_checks: Annotated[
        bool,
        typer.Option(
            "--list-checks",
            is_eager=True,
            callback=_list_checks,
            help="print every check code with the datasets it applies to (ours, foreign) and what it checks",
        ),
    ] = False,
):
    """Check datasets independently of the engine that wrote them: ours fully, any other LeRobot v2.0, v2.1
    or v3.0 dataset by every check that needs none of our sidecars."""
    for d in datasets:
        if not d.is_dir():
            err.print(f"error: {d}: not a dataset directory")
            raise typer.Exit(2)
    part = _shard(shard, json_out)
    try:
        rep = validate(
            datasets, sample, workers, seed, allow_empty, part, _keys(state_key), _keys(action_key), level
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        raise typer.Exit(2) from None
    _emit(rep, json_out, junit, partial=part is not None, strict=strict)


def _shard(shard: str | None, json_out: Path | None) -> tuple[int, int] | None:
    """--shard I/N as (I, N); a malformed one, or one without --json, is a usage error."""
    if shard is None:
        return None
    try:
        i, n = (int(x) for x in shard.split("/"))
        if not 0 <= i < n:
            raise ValueError
    except ValueError:
        print(f"error: --shard {shard}: expected I/N with 0 <= I < N", file=sys.stderr)
        raise typer.Exit(2) from None
    if json_out is None:
        print("error: --shard needs --json: the partial report is what `merge` reads", file=sys.stderr)
        raise typer.Exit(2)
    return i, n


def _keys(given: list[str] | None) -> list[str] | None:
    """--state-key a --state-key b, or --state-key a,b."""
    keys = [k.strip() for g in given or [] for k in g.split(",") if k.strip()]
    return keys or None


def _emit(
    rep: Report, json_out: Path | None, junit: Path | None, partial: bool = False, strict: bool = False
) -> None:
    if strict:
        rep.harden()
    out.print(_table(rep))
    for text in rep.notes:
        out.print(f"note: {escape(text)}", highlight=False, soft_wrap=True)
    for f in rep.warnings:
        out.print(f"[yellow]WARN[/] {escape(f.line())}", highlight=False, soft_wrap=True)
    for f in rep.failures:
        out.print(f"[red]FAIL[/] {escape(f.line())}", highlight=False, soft_wrap=True)
    for code, n in rep.dropped.items():
        out.print(f"[red]FAIL[/] {code}: ... and {n} more")
    for path, text in (
        (json_out, rep.to_json() if json_out else ""),
        (junit, rep.to_junit() if junit else ""),
    ):
        if path:
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
            except OSError as e:  # an unwritable report path is a usage error, not a failed dataset
                print(f"error: {path}: cannot write the report ({e.strerror or e})", file=sys.stderr)
                raise typer.Exit(2) from None
    if partial:  # not a verdict: stats.match and duplicates need every shard
        out.print(f"partial report of shard {rep.partial['shard'][0]}/{rep.partial['shard'][1]}: {json_out}")
    warned = sum(t.warned for t in rep.tallies.values())
    verdict = "[green]valid[/]" + (f" with {warned} warnings (--strict fails them)" if warned else "")
    out.print(verdict if rep.ok else f"[red]invalid[/]: {', '.join(rep.failed_checks())}")
    raise typer.Exit(0 if rep.ok else 1)


merge_app = typer.Typer(
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich" if sys.stderr.isatty() else None,
)


@merge_app.command()
def merge_cmd(
    reports: Annotated[list[Path], typer.Argument(help="the partial --json reports of shards 0..N-1")],
    json_out: Annotated[Path | None, typer.Option("--json", help="write the merged report as JSON")] = None,
    junit: Annotated[Path | None, typer.Option("--junit", help="write a JUnit XML report")] = None,
    strict: Annotated[bool, typer.Option("--strict", help="warnings fail the dataset too")] = False,
):
    """`dataengine-validate merge REPORT...`: the full verdict from every shard's partial report."""
    import json

    from .core import merge_partials

    docs = []
    for p in reports:
        try:
            docs.append(json.loads(p.read_text()))
        except (OSError, ValueError) as e:
            print(f"error: {p}: cannot read the report ({e})", file=sys.stderr)
            raise typer.Exit(2) from None
    try:
        rep = merge_partials(docs)
    except (ValueError, KeyError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)  # one line, never wrapped
        raise typer.Exit(2) from None
    _emit(rep, json_out, junit, strict=strict)


def main() -> None:
    try:
        if sys.argv[1:2] == ["merge"]:  # a second mode beside the checks, without a subcommand for those
            sys.argv.pop(1)
            merge_app()
        app()
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
        sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    main()
