"""`dataengine` command line (typer + rich).

Exit codes: 0 ok, 1 the data failed a check, 2 usage or contract error. Expected failures print one line
naming the file and field; they never show a traceback (set DATAENGINE_DEBUG=1 to see one).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from .errors import EngineError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="MM-ABC data engine: robot demonstrations to the masked 80-D canonical format.",
)
contract_app = typer.Typer(no_args_is_help=True, help="Check frame contracts and export their schema.")
app.add_typer(contract_app, name="contract")

out = Console(width=None if sys.stdout.isatty() else 120)
err = Console(stderr=True)


@app.command()
def layout(as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False):
    """Print the canonical 80-D layout."""
    from .layout import canonical_layout

    lay = canonical_layout()
    if as_json:
        print(json.dumps(lay.to_dict(), indent=2))
        return
    t = Table(
        title=f"canonical layout ({lay.dims} dims: "
        + ", ".join(f"{k} {v}" for k, v in lay.blocks.items())
        + ")"
    )
    for col in ("segment", "range", "size", "kind", "group", "unit", "normalization"):
        t.add_column(col)
    for s in lay.segments:
        t.add_row(
            s.name,
            f"{s.start}-{s.stop - 1}",
            str(s.size),
            s.kind,
            s.group,
            ", ".join(s.units),
            s.normalization,
        )
    out.print(t)


@contract_app.command("check")
def contract_check(files: Annotated[list[Path], typer.Argument(help="contract YAML files")]):
    """Validate contracts; print `FILE:LINE: field: message` per problem, exit 2 if any."""
    from .contract import check_contract_file

    bad = 0
    for f in files:
        issues = check_contract_file(f)
        if issues:
            bad += 1
            for i in issues:
                print(str(i), file=sys.stderr)
        else:
            print(f"{f}: ok")
    if bad:
        raise typer.Exit(2)


@contract_app.command("schema")
def contract_schema(
    write: Annotated[bool, typer.Option("--write", help="write contracts/schema.json")] = False,
    check: Annotated[bool, typer.Option("--check", help="exit 1 if contracts/schema.json is stale")] = False,
):
    """Print (or write, or check) the JSON Schema of a contract."""
    from .contract.schema import contract_schema_text
    from .paths import contract_schema_path

    text = contract_schema_text()
    path = contract_schema_path()
    if check:
        if not path.is_file() or path.read_text() != text:
            print(f"{path}: stale; run `dataengine contract schema --write`", file=sys.stderr)
            raise typer.Exit(1)
        print(f"{path}: up to date")
    elif write:
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(text)
        tmp.replace(path)
        print(f"wrote {path}")
    else:
        sys.stdout.write(text)


@app.command()
def synth(
    out_dir: Annotated[Path, typer.Argument(help="output directory (source/, contract.yaml, truth.json)")],
    fmt: Annotated[
        str, typer.Option("--format", help="ros2-mcap, ros2-sqlite3, ros1, hdf5 or lerobot")
    ] = "ros2-mcap",
    episodes: Annotated[int, typer.Option("--episodes", min=1, max=1000)] = 3,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    defects: Annotated[
        bool, typer.Option("--defects", help="plant known defects (listed in truth.json)")
    ] = False,
    duration: Annotated[
        float, typer.Option("--duration", help="seconds per episode", min=2.0, max=600.0)
    ] = 10.0,
    width: Annotated[int, typer.Option("--width", min=32, max=1920)] = 160,
    height: Annotated[int, typer.Option("--height", min=32, max=1080)] = 120,
    force: Annotated[bool, typer.Option("--force", help="replace an existing output directory")] = False,
):
    """Write synthetic sources with ground truth for a dual-arm mobile manipulator."""
    from .synth import SynthConfig, write_synthetic

    cfg = SynthConfig(
        fmt=fmt,
        episodes=episodes,
        seed=seed,
        defects=defects,
        duration_s=duration,
        width=width,
        height=height,
    )
    summary = write_synthetic(out_dir, cfg, force=force, progress=True)
    print(
        f"wrote {summary['episodes']} {fmt} episodes to {out_dir}/source "
        f"({summary['bytes'] / 1e6:.1f} MB); contract {out_dir}/contract.yaml; truth {out_dir}/truth.json"
    )


@app.command()
def demo(
    out_dir: Annotated[Path, typer.Option("--out", help="working directory of the demo")] = Path(
        "build/demo"
    ),
    episodes: Annotated[int, typer.Option("--episodes", min=4)] = 4,
):
    """Run everything that exists end to end on built-in synthetic sources."""
    from .contract import check_contract_file
    from .paths import contracts_dir
    from .synth import FORMATS, SynthConfig, write_synthetic

    out.rule("MM-ABC data engine demo")
    for fmt in FORMATS:
        d = out_dir / fmt
        s = write_synthetic(
            d, SynthConfig(fmt=fmt, episodes=episodes, seed=0, defects=True), force=True, progress=True
        )
        issues = check_contract_file(d / "contract.yaml")
        status = "[green]contract ok[/]" if not issues else "[red]contract invalid[/]"
        out.print(
            f"{fmt:13s} {s['episodes']} episodes, {s['bytes'] / 1e6:6.1f} MB, "
            f"{len(s['defects'])} planted defects  {status}"
        )
        for i in issues:
            err.print(str(i))
        if issues:
            raise typer.Exit(2)
    for f in sorted(contracts_dir().glob("*.yaml")):
        if f.name == "canonical80.yaml":
            continue
        issues = check_contract_file(f)
        out.print(f"shipped contract {f.name}: " + ("[green]ok[/]" if not issues else "[red]invalid[/]"))
        for i in issues:
            err.print(str(i))
    out.print(
        f"\nsources, contracts and ground truth are under {out_dir}/. "
        "Conversion, validation and inspection arrive with their issues."
    )


def main() -> None:
    try:
        app()
    except EngineError as e:
        if os.environ.get("DATAENGINE_DEBUG"):
            raise
        print(f"error: {e}", file=sys.stderr)
        sys.exit(e.exit_code)


if __name__ == "__main__":  # pragma: no cover
    main()
