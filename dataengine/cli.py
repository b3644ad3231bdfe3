"""`dataengine` command line (typer + rich).

Exit codes: 0 ok, 1 the data failed a check, 2 usage or contract error. Expected failures print one line
naming the file and field; they never show a traceback (set DATAENGINE_DEBUG=1 to see one).
"""

from __future__ import annotations

import json
import os
import re
import sys
import threading
from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from dataengine.base.console import console, markup_mode
from dataengine.base.errors import EngineError
from dataengine.base.extras import missing_extra_message, require

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=markup_mode(),
    help="MM-ABC data engine: robot demonstrations to the masked 80-D canonical format.",
)
contract_app = typer.Typer(no_args_is_help=True, help="Check frame contracts and export their schema.")
app.add_typer(contract_app, name="contract")
corpus_app = typer.Typer(
    no_args_is_help=True, help="Build a whole corpus (many profiles) from a corpus file, and see its state."
)
app.add_typer(corpus_app, name="corpus")

out = console()
err = console(stderr=True)


@app.command()
def layout(as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False):
    """Print the canonical 80-D layout."""
    from dataengine.core.layout import canonical_layout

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
    from dataengine.contract import check_contract_file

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
    from dataengine.base.paths import contract_schema_path
    from dataengine.contract.schema import contract_schema_text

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


@contract_app.command("detectors")
def contract_detectors(
    markdown: Annotated[bool, typer.Option("--markdown", help="print the README's table instead")] = False,
):
    """List the quality detectors in judging order: code, tier, what it judges, how to retune it."""
    from dataengine.episode.detectors import listing, markdown_table, plain_lines
    from dataengine.episode.tiers import STAGES

    rows = listing(STAGES)
    if markdown:
        sys.stdout.write(markdown_table(rows))
        return
    for line in plain_lines(rows):  # one line each, never wrapped: codes and threshold names stay whole
        out.print(line, soft_wrap=True, highlight=False, markup=False, emoji=False)


@app.command()
def audit(
    sources: Annotated[
        list[Path], typer.Argument(help="bags, bag directories, .mcap, .hdf5, LeRobot or zarr roots")
    ],
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of tables")] = False,
    draft: Annotated[
        Path | None, typer.Option("--draft-contract", help="write a contract draft here")
    ] = None,
    urdf: Annotated[
        Path | None,
        typer.Option("--urdf", help="the robot's URDF: joint units suggested from its limits, FK frame"),
    ] = None,
):
    """Audit sources before writing a contract: streams, rates, value ranges, joints, cameras, episodes."""
    from dataengine.audit import audit_source, draft_contract, draft_yaml

    results = []
    for src in [*sources, *([urdf] if urdf else [])]:
        if not src.exists():
            print(f"{src}: no such file or directory", file=sys.stderr)
            raise typer.Exit(2)
    for src in sources:
        results.append(_audit_with_progress(audit_source, src))
    if as_json:
        print(json.dumps(results, indent=2, default=str))
    else:
        for a in results:
            _print_audit(a)
    if draft is not None:
        try:
            doc, notes = draft_contract(results[0], draft.parent, urdf)
        except EngineError as e:  # an unreadable URDF
            print(f"error: {e}", file=sys.stderr)
            raise typer.Exit(2) from None
        tmp = draft.with_suffix(draft.suffix + ".tmp")
        tmp.write_text(draft_yaml(doc, notes))
        tmp.replace(draft)
        n_todo = len(re.findall(r"TODO:(?!`)", draft.read_text()))  # the header's `TODO:` is no value
        err.print(
            f"wrote {draft}: {n_todo} TODO value(s) to fill in, then `dataengine contract check {draft}`"
        )


def _audit_with_progress(fn, src: Path) -> dict:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    with Progress(
        TextColumn(f"audit {src.name}"), BarColumn(), MofNCompleteColumn(), transient=True, console=err
    ) as p:
        task = p.add_task("read", total=None)

        def cb(done: int, total: int) -> None:
            p.update(task, completed=done, total=total)

        return fn(src, cb)


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def _print_folder(a: dict) -> None:
    """A folder of recordings: how many, in how many layouts, which one the audit stands on."""
    from dataengine.audit import layout_notes

    lays = a.get("layouts") or []
    audited = Path(lays[0]["files"][0]).name if lays else Path(a["path"]).name
    same = len(lays[0]["files"]) if lays else len(a["recordings"])
    many = len(lays) > 1
    out.print(
        f"{a['folder']}: a folder of {_n(len(a['recordings']), 'recording')} in "
        + (f"{len(lays)} layouts; {audited} stands for the {same} of its layout" if many else "one layout")
        + ("" if many else f"; {audited} stands for them all"),
        highlight=False,
    )
    for n in layout_notes(a):
        out.print(f"[yellow]note:[/] {n}", highlight=False)


def _stream_details(s: dict) -> list[str]:
    """The audit table's details column: joint names, resolution, codec, names, labels, declared count."""
    det = []
    if s.get("joint_names"):
        det.append("joints: " + ", ".join(s["joint_names"]))
    if s.get("resolution"):
        det.append(f"{s['resolution'][0]}x{s['resolution'][1]} {s.get('encoding', '')}")
    if s.get("type") == "video" and s.get("info"):
        i = s["info"]
        said, real = i.get("video.codec"), s.get("codec")  # the dataset's word, and the file's
        codec = said if real is None else real if said in (None, real) else f"{real} (declared {said})"
        det.append(f"{i.get('video.width')}x{i.get('video.height')} {codec}")
    names = s.get("names")
    if isinstance(names, dict):
        names = next(iter(names.values()), None)
    if names and s.get("type") != "video" and not s.get("joint_names"):
        flat = names[0] if isinstance(names[0], list) else names
        det.append("names: " + ", ".join(map(str, flat))[:100])
    if s.get("labels"):  # what a vendor command's numbers are, by its first message
        det.append(", ".join(f"{k}={v}" for k, v in s["labels"].items()))
    if s.get("declared") is not None and s["declared"] != s["count"]:
        det.append(f"declared {s['declared']}")
    return det


def _streams_table(a: dict) -> Table:
    t = Table(show_edge=False)
    longest = max((len(s["name"]) for s in a["streams"]), default=6)
    t.add_column("stream", no_wrap=True, min_width=min(longest, 60))  # topic names must stay whole
    for col in ("type", "shape", "count", "rate Hz", "dt p5/p95 ms", "span s", "details"):
        t.add_column(col, overflow="fold")
    for s in a["streams"]:
        p5, p95 = s.get("dt_p5_s"), s.get("dt_p95_s")
        t.add_row(
            s["name"],
            str(s.get("type")) + (f" ({s['message_encoding']})" if s.get("message_encoding") else ""),
            str(s.get("shape", "")) if s.get("shape") is not None else "",
            str(s.get("count", "")),
            _rates(s.get("rate_hz"), s.get("header_rate_hz")),
            f"{p5 * 1e3:.1f}/{p95 * 1e3:.1f}" if p5 is not None else "",
            f"{s['span_s']:.1f}" if s.get("span_s") else "",
            "; ".join(_stream_details(s)),
        )
    return t


def _print_audit(a: dict) -> None:
    if a.get("recordings"):
        _print_folder(a)
    head = f"{a['path']}  [bold]{a['format']}[/]"
    if a.get("codebase_version"):
        head += f" {a['codebase_version']}"
    if a.get("fps"):
        head += f"  {a['fps']} fps"
    eps = a.get("episodes")
    dur = a.get("duration_s")
    out.print(
        head
        + f"  episodes {eps}"
        + (f", {dur:.1f} s" if dur else "")
        + (
            f", lengths {a['lengths'][:8]}{'...' if len(a['lengths']) > 8 else ''}"
            if a.get("lengths")
            else ""
        )
    )
    out.print(_streams_table(a))
    if any(s.get("header_rate_hz") for s in a["streams"]):
        out.print(
            "rates: receive clock, and (header) the messages' header.stamp clock where they differ; the engine "
            "uses each field's `timestamp` (header by default), so the draft's control_hz follows the header"
        )
    _print_ranges(a)
    if a.get("layout"):
        out.print(
            f"layout: this is {a['layout']['what']}; {a['layout']['template']} is its template",
            highlight=False,
        )
    for n in a.get("notes", []) + a.get("problems", []):
        out.print(f"[yellow]note:[/] {escape(n)}")
    if a.get("tasks"):
        out.print("tasks: " + "; ".join(a["tasks"][:5]))


def _print_ranges(a: dict) -> None:
    """min..max per column, to judge units (degrees reach past 6.3) and indices (a time column grows)."""
    from adapters.lerobot import feature_names
    from adapters.ranges import format_ranges, saturated_columns
    from dataengine.audit import INDEX_COLUMNS

    lines = []
    for s in a["streams"]:
        groups = list(s.get("ranges") or [])  # ROS: per sub-message or array field
        if s.get("range"):
            names = feature_names(s) if s.get("names") else None
            groups.append({"path": "", "names": names, **s["range"]})
        for g in groups:
            names = g.get("names") or (s.get("joint_names") if g["path"] in JOINT_ARRAYS else None)
            what = f"{s['name']} {g['path']}".rstrip()
            lines.append(f"  {what} ({g['rows']} rows): {format_ranges(g, names, limit=12)}")
            clips = (
                {} if s["name"] in INDEX_COLUMNS else saturated_columns(g)
            )  # episode_index 0..1 is no unit
            for k, clip in list(clips.items())[:12]:  # the signature of normalised units
                label = names[k] if names and k < len(names) else f"column {k}"
                lines.append(
                    f"    {label} {clip}: normalised units or raw counts? a contract must state a calibration"
                )
    if lines:
        out.print("value ranges (min..max):", highlight=False)
        for line in lines:
            out.print(line, highlight=False, soft_wrap=True)


JOINT_ARRAYS = ("position", "velocity", "effort")  # JointState arrays, labelled by joint name


def _rates(receive: float | None, header: float | None) -> str:
    if not receive:
        return ""
    if header and abs(header - receive) > 0.02 * header:
        return f"{receive:.1f} (header {header:.1f})"
    return f"{receive:.1f}"


@app.command()
def synth(
    out_dir: Annotated[
        Path | None, typer.Argument(help="output directory (source/, contract.yaml, truth.json)")
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", help="ros2-mcap, ros2-sqlite3, ros1, hdf5 or lerobot")
    ] = "ros2-mcap",
    episodes: Annotated[int, typer.Option("--episodes", min=1, max=1000)] = 3,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    defects: Annotated[
        bool,
        typer.Option(
            "--defects",
            help="plant known defects (listed in truth.json); needs --episodes >= 4, --duration >= 10",
        ),
    ] = False,
    duration: Annotated[
        float, typer.Option("--duration", help="seconds per episode", min=2.0, max=600.0)
    ] = 10.0,
    width: Annotated[int, typer.Option("--width", min=32, max=1920)] = 160,
    height: Annotated[int, typer.Option("--height", min=32, max=1080)] = 120,
    force: Annotated[bool, typer.Option("--force", help="replace an existing output directory")] = False,
    robot: Annotated[
        str,
        typer.Option("--robot", help="piper (the default platform), another corpus robot, or all (a corpus)"),
    ] = "piper",
    urdf: Annotated[
        Path | None, typer.Option("--urdf", help="any robot from its URDF (with --arms)", exists=True)
    ] = None,
    arms: Annotated[int, typer.Option("--arms", min=1, max=2, help="arms to find in --urdf")] = 1,
    list_robots: Annotated[bool, typer.Option("--list-robots", help="list the robots and exit")] = False,
    dataset: Annotated[
        str | None,
        typer.Option(
            "--dataset",
            help="a replica of a public corpus dataset in its published layout, with its quirks (see "
            "--list-datasets), converted by its shipped contract in contracts/corpus/; all: every one and a corpus",
        ),
    ] = None,
    list_datasets: Annotated[
        bool, typer.Option("--list-datasets", help="list the dataset replicas and exit")
    ] = False,
):
    """Write synthetic sources with ground truth: the dual-arm mobile platform (with planted defects), a
    corpus robot generated from its URDF (--robot NAME, --robot all, --urdf PATH), or a replica of a public
    dataset of the paper's corpus (--dataset NAME)."""
    from dataengine.synth import SynthConfig, write_synthetic

    if list_robots:
        _list_robots()
        return
    if list_datasets:
        _list_datasets()
        return
    if out_dir is None:
        raise EngineError("synth: give an output directory")
    if dataset is not None:
        _synth_dataset(out_dir, dataset, episodes, seed, duration, force)
        return
    if urdf is not None or robot != "piper":
        _synth_robot(
            out_dir, robot, urdf, arms, fmt if fmt != "ros2-mcap" or urdf else None, episodes, seed, duration
        )
        return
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


def _list_robots() -> None:
    from dataengine.synth.embodiments import ROBOTS, urdf_path

    t = Table(show_edge=False)
    for col in ("robot", "arms", "base", "rate Hz", "format", "unit", "URDF", "what"):
        t.add_column(col)
    t.add_row(
        "piper",
        "2",
        "omni",
        "25-100",
        "any (--format)",
        "deg",
        "built in",
        "dual PiPER on an omni base (MM-30)",
    )
    for r in ROBOTS.values():
        here = "" if urdf_path(r).is_file() else " (absent)"
        t.add_row(
            r.name,
            str(len(r.arms)),
            r.base,
            f"{r.control_hz:g}",
            r.fmt,
            r.unit,
            Path(r.urdf).name + here,
            r.note,
        )
    out.print(t)


def _synth_dataset(
    out_dir: Path, dataset: str, episodes: int, seed: int, duration: float, force: bool
) -> None:
    from dataengine.synth.replicas import corpus_replicas, write_all, write_replica

    if dataset == "all":
        spec = write_all(out_dir, episodes, seed, duration)
        print(
            f"wrote {len(corpus_replicas())} replicas to {out_dir} (one per source release; the raw "
            f"releases of the same episodes are written one by one); corpus {spec} "
            f"(`dataengine corpus build {spec}`)"
        )
        return

    s = write_replica(out_dir, dataset, episodes, seed, duration, force)
    print(
        f"wrote {s['episodes']} episode(s) of the {dataset} replica to {out_dir}/source; contract "
        f"{out_dir}/contract.yaml (the shipped {s['contract']}, pointed here); truth {out_dir}/truth.json"
    )


def _list_datasets() -> None:
    from dataengine.synth.replicas import REPLICAS

    t = Table(show_edge=False)
    for col in ("dataset", "what", "layout of", "contract", "quirks"):
        t.add_column(col)
    for r in REPLICAS.values():
        what = r.title + (f" (the episodes of `{r.release_of}`; not in `all`)" if r.release_of else "")
        t.add_row(r.name, what, r.upstream, f"contracts/corpus/{r.contract}.yaml", ", ".join(r.quirks))
    out.print(t)


def _synth_robot(out_dir, robot, urdf, arms, fmt, episodes, seed, duration) -> None:
    from dataclasses import replace

    from dataengine.synth.embodiments import ROBOTS, robot_from_urdf, write_corpus, write_robot

    if urdf is not None:
        spec = robot_from_urdf(urdf, arms, fmt or "lerobot")
    elif robot == "all":
        spec_path = write_corpus(out_dir, list(ROBOTS), episodes, seed, duration)
        print(
            f"wrote {len(ROBOTS)} robots to {out_dir}; corpus {spec_path} (`dataengine corpus build {spec_path}`)"
        )
        return
    elif robot in ROBOTS:
        spec = ROBOTS[robot] if fmt is None else replace(ROBOTS[robot], fmt=fmt)
    else:
        raise EngineError(f"synth: unknown robot {robot!r}; `dataengine synth --list-robots` lists them")
    s = write_robot(out_dir, spec, episodes, seed, duration)
    print(
        f"wrote {s['episodes']} {s['format']} episode(s) of {spec.name} at {s['control_hz']:g} Hz to "
        f"{out_dir}/source; contract {out_dir}/contract.yaml; truth {out_dir}/truth.json"
    )


def _progress_bar(label: str, named: bool = False):
    """A progress display on stderr (nothing off a terminal); `named`: each task's description too."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(
        TextColumn(label),
        *([TextColumn("{task.description}")] if named else []),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[note]}"),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
        transient=True,
        console=err,
        redirect_stdout=False,
        redirect_stderr=False,
    )


def _run_plan(
    contract: Path,
    out_dir: Path,
    sources: list[Path] | None,
    executor: str,
    workers: int | None,
    follow_symlinks: bool = False,
) -> dict:
    from dataengine.passes.plan import plan

    counts = {"retained": 0, "rejected": 0, "frames": 0}
    with _progress_bar("pass 1 (plan)") as p:
        task = p.add_task("plan", total=None, note="")

        def on_listed(n: int):
            p.update(task, total=n)

        def on_row(r):
            counts[r["status"]] += 1
            counts["frames"] += r["source_frames"] or 0
            fps = counts["frames"] / max(p.tasks[0].elapsed or 1e-9, 1e-9)
            p.update(
                task,
                advance=1,
                note=f"retained {counts['retained']} rejected {counts['rejected']} {fps:,.0f} frames/s",
            )

        return plan(contract, out_dir, sources, executor, workers, on_row, on_listed, follow_symlinks)


def _run_write(
    out_dir: Path,
    executor: str,
    workers: int | None,
    data_mb: float | None = None,
    video_mb: float | None = None,
    video_preset: int | None = None,
):

    from dataengine.base.atomic import OutputError
    from dataengine.base.tables import read_columns
    from dataengine.dataset import format as fmt
    from dataengine.passes.writer import write

    manifest = out_dir / fmt.MANIFEST
    if not manifest.is_file():
        raise OutputError(f"{out_dir}: no plan here (run `dataengine plan` first)")
    rows = read_columns(manifest, ["status"]).column("status").to_pylist()
    with _progress_bar("pass 2 (write)") as p:
        task = p.add_task("write", total=rows.count("retained"), note="")
        return write(
            out_dir,
            executor,
            workers,
            lambda _: p.update(task, advance=1),
            data_mb=data_mb,
            video_mb=video_mb,
            video_preset=video_preset,
        )


EPISODES_SHOWN = 30


def _print_summary(s: dict) -> None:
    pieces = s.get("segments_as_episodes") or 0
    out.print(
        f"episodes {s['episodes']}: [green]{s['retained']} retained[/], [red]{s['rejected']} rejected[/]"
        + (f" (+{pieces} more segments kept as episodes)" if pieces else "")
        + f"; {s['retained_frames']} of {s.get('source_frames', '?')} source frames kept "
        f"({s['retained_hours'] * 3600:.1f} s), {s['trimmed_frames']} trimmed",
        highlight=False,
    )
    _print_losses(s)
    t = Table(show_edge=False)
    for col in ("episode", "status", "reason", "retained frames"):
        t.add_column(col)
    shown = s["episodes_detail"][:EPISODES_SHOWN]  # a corpus-sized plan is the manifest's to list, not ours
    # sources that each number their episodes from 0 (AgiBot World 2026's shards, ABC-130k's episode.mcap
    # files): name the source too, by the shortest tail of its path that tells the sources apart
    keys = [e["episode"] for e in shown]
    several = len(set(keys)) < len(keys)
    label = _source_labels([e.get("source") or "" for e in shown]) if several else {}
    for e in shown:
        t.add_row(
            f"{label[e['source']]}/{e['episode']}" if several and e.get("source") else e["episode"],
            e["status"],
            e["reason"] or "",
            f"{e['retained'][0]}-{e['retained'][1]}" if e["status"] == "retained" else "",
        )
    out.print(t)
    if s["episodes"] > len(shown):
        out.print(f"... and {s['episodes'] - len(shown)} more episodes (every one: meta/manifest.parquet)")
    for reason, example in s.get("reason_examples", {}).items():
        n = s["rejected_by_reason"].get(reason, 0)
        out.print(
            f"[red]{reason}[/] ({n} episode{'s' if n != 1 else ''}), e.g. {escape(example)}", highlight=False
        )
    for p in s.get("problems", []):
        out.print(f"[yellow]note:[/] {escape(p)}")


def _source_labels(sources: list[str]) -> dict[str, str]:
    """Each source path -> the shortest tail of it (1, 2, ... parts) that no other source shares."""
    parts = {s: Path(s).parts for s in set(sources)}
    for k in range(1, max((len(p) for p in parts.values()), default=1) + 1):
        tails = {s: "/".join(p[-k:]) for s, p in parts.items()}
        if len(set(tails.values())) == len(tails):
            return tails
    return {s: s for s in parts}


def _print_losses(s: dict) -> None:
    """Where the source frames that were not kept went, per reason: a kept 25 s of a 106 s recording says
    why on the console, not only in the manifest."""
    lost = s.get("lost_frames_by_reason") or {}
    if lost:
        parts = [
            f"{n} {'in shorter valid segments (tiers.segments: all keeps them)' if k == 'shorter_segment' else k}"
            for k, n in lost.items()
        ]
        out.print("frames not kept in retained episodes: " + ", ".join(parts), highlight=False)
    rejected = {k: n for k, n in (s.get("rejected_frames_by_reason") or {}).items() if n}
    if rejected:
        out.print(
            "frames of rejected episodes: " + ", ".join(f"{n} {k}" for k, n in rejected.items()),
            highlight=False,
        )
    for code, n in (s.get("masked_by_detector") or {}).items():
        out.print(
            f"{n} episode(s) keep a slot masked by {code} (meta/manifest.parquet masked_slots)",
            highlight=False,
        )


ExecutorOpt = Annotated[str, typer.Option("--executor", help="local (process pool) or ray")]
RayAddressOpt = Annotated[
    str | None,
    typer.Option(
        "--ray-address",
        help="with --executor ray: an existing cluster (as RAY_ADDRESS; the output must be shared storage)",
    ),
]


def _use_ray_address(address: str | None) -> None:
    if address:
        os.environ["RAY_ADDRESS"] = address  # what ray.init reads; our executor connects to it


DataMbOpt = Annotated[
    float | None,
    typer.Option(
        "--data-file-mb",
        min=0,
        help="pack rows into data files of at most this many MB [default: as packed before, else 100]; "
        "0: one file per episode",
        show_default=False,
    ),
]
VideoMbOpt = Annotated[
    float | None,
    typer.Option(
        "--video-file-mb",
        min=0,
        help="pack frames into video files of at most this many MB per view [default: as packed before, "
        "else 500]",
        show_default=False,
    ),
]
VideoPresetOpt = Annotated[
    int | None,
    typer.Option(
        "--video-preset",
        min=0,
        max=13,
        help="SVT-AV1 preset of the AV1 encodes, 0 (slowest) to 13 [default: as written before, else 10]; "
        "the dataset's metadata records the one SVT-AV1 runs (4.x runs 12 and 13 as 11). Copied views are not encoded",
        show_default=False,
    ),
]
FollowSymlinksOpt = Annotated[
    bool,
    typer.Option(
        "--follow-symlinks",
        help="read through symlinks inside a source directory that point outside it (refused by default)",
    ),
]
AllowEmptyOpt = Annotated[
    bool,
    typer.Option(
        "--allow-empty",
        help="exit 0 even when no episode is retained (by default that is an error: a wrong topic, file "
        "type or contract mistake rejects everything)",
    ),
]
WorkersOpt = Annotated[
    int | None, typer.Option("--workers", min=1, help="parallel workers (default: CPU count)")
]


@app.command("plan")
def plan_cmd(
    contract: Annotated[Path, typer.Argument(help="frame contract")],
    sources: Annotated[
        list[Path] | None, typer.Argument(help="source files (default: the contract's)")
    ] = None,
    out_dir: Annotated[Path, typer.Option("-o", "--out", help="output dataset directory")] = Path("out"),
    executor: ExecutorOpt = "local",
    workers: WorkersOpt = None,
    ray_address: RayAddressOpt = None,
    follow_symlinks: FollowSymlinksOpt = False,
    allow_empty: AllowEmptyOpt = False,
):
    """Pass 1: decide every episode (Tier 0-3) and write meta/manifest.parquet; decodes no image."""
    _use_ray_address(ray_address)
    s = _run_plan(contract, out_dir, sources, executor, workers, follow_symlinks)
    _print_summary(s)
    out.print(f"manifest: {out_dir}/meta/manifest.parquet; summary: {out_dir}/meta/plan_summary.json")
    _refuse_unwritable(out_dir, s, allow_empty)


def _refuse_unwritable(out_dir: Path, s: dict, allow_empty: bool) -> None:
    """No retained episode is almost always a mistake (a wrong topic, file type or contract): exit 1 with
    the reasons, after the manifest recorded every decision. So is a plan whose contract-mistake verdicts
    reject more than a few episodes (`tiers.contract_doubt`): its other episodes are not written."""
    if s.get("contract_doubt"):
        from dataengine.base.errors import ContractDoubt

        raise ContractDoubt(f"{out_dir}: {s['contract_doubt']}")
    if s["retained"] or allow_empty:
        return
    from dataengine.dataset import format as fmt

    reasons = ", ".join(f"{k} x{v}" for k, v in s["rejected_by_reason"].items()) or "no episode found"
    from dataengine.base.errors import NothingRetained

    raise NothingRetained(
        f"{out_dir}: no episode retained of {s['episodes']} ({reasons}); every reason is in "
        f"{out_dir / fmt.MANIFEST}; pass --allow-empty to accept an empty dataset"
    )


@app.command("write")
def write_cmd(
    out_dir: Annotated[Path, typer.Argument(help="a directory planned with `dataengine plan`")],
    executor: ExecutorOpt = "local",
    workers: WorkersOpt = None,
    data_mb: DataMbOpt = None,
    video_mb: VideoMbOpt = None,
    video_preset: VideoPresetOpt = None,
    ray_address: RayAddressOpt = None,
    allow_empty: AllowEmptyOpt = False,
):
    """Pass 2: write the retained segments (parquet + AV1 video, packed); resumes where a run stopped."""
    _use_ray_address(ray_address)
    _refuse_unwritable(out_dir, _planned(out_dir), allow_empty)
    r = _run_write(out_dir, executor, workers, data_mb, video_mb, video_preset)
    _print_unreadable(r)
    out.print(
        f"wrote {r.written} episode(s){_reused(r)}, {r.skipped} already done; {r.episodes} episodes, "
        f"{r.frames} frames in {r.files} data and video file(s) in {out_dir}"
    )
    _refuse_emptied(out_dir, r, allow_empty)


def _reused(r) -> str:
    return f" from their source, {r.reused} from the previous output (unchanged)" if r.reused else ""


def _refuse_emptied(out_dir: Path, r, allow_empty: bool) -> None:
    """Pass 2 rejected every episode pass 1 kept (each source failed where pass 1 does not look, e.g. its
    video): as much a mistake as an empty plan, so exit 1 the same way, after the manifest recorded why."""
    if r.episodes or allow_empty or not r.unreadable:
        return
    from dataengine.base.errors import NothingRetained
    from dataengine.dataset import format as fmt

    raise NothingRetained(
        f"{out_dir}: no episode retained: pass 2 rejected all {len(r.unreadable)} (the first: "
        f"{r.unreadable[0][:300]}); every reason is in {out_dir / fmt.MANIFEST}; pass --allow-empty to "
        "accept an empty dataset"
    )


def _planned(out_dir: Path) -> dict:
    """The plan's summary from its manifest (statuses and reasons only), or an empty one when there is no
    plan (`write` then says so itself)."""

    from dataengine.base.tables import read_columns
    from dataengine.dataset import format as fmt

    try:
        rows = read_columns(out_dir / fmt.MANIFEST, ["status", "reason"]).to_pylist()
    except (OSError, ValueError):
        return {"retained": 1}
    counts: dict[str, int] = {}
    for r in rows:
        if r["status"] != "retained":
            counts[r["reason"]] = counts.get(r["reason"], 0) + 1
    retained = sum(r["status"] == "retained" for r in rows)
    try:  # the plan's own verdict on its contract (absent from plans made before it existed)
        doubt = json.loads((out_dir / fmt.PLAN_SUMMARY).read_text()).get("contract_doubt")
    except (OSError, ValueError):
        doubt = None
    return {
        "retained": retained,
        "episodes": len(rows),
        "rejected_by_reason": dict(sorted(counts.items())),
        "contract_doubt": doubt,
    }


def _print_unreadable(r) -> None:
    for message in r.unreadable:
        out.print(f"[red]rejected in pass 2:[/] {escape(message)}", highlight=False)  # the manifest: its code


@app.command()
def convert(
    contract: Annotated[Path, typer.Argument(help="frame contract")],
    sources: Annotated[
        list[Path] | None, typer.Argument(help="source files (default: the contract's)")
    ] = None,
    out_dir: Annotated[Path, typer.Option("-o", "--out", help="output dataset directory")] = Path("out"),
    executor: ExecutorOpt = "local",
    workers: WorkersOpt = None,
    data_mb: DataMbOpt = None,
    video_mb: VideoMbOpt = None,
    video_preset: VideoPresetOpt = None,
    ray_address: RayAddressOpt = None,
    follow_symlinks: FollowSymlinksOpt = False,
    allow_empty: AllowEmptyOpt = False,
):
    """`plan` then `write`."""
    _use_ray_address(ray_address)
    s = _run_plan(contract, out_dir, sources, executor, workers, follow_symlinks)
    _print_summary(s)
    _refuse_unwritable(out_dir, s, allow_empty)  # before pass 2: an empty dataset is written only when asked
    r = _run_write(out_dir, executor, workers, data_mb, video_mb, video_preset)
    _print_unreadable(r)
    out.print(
        f"wrote {r.written} episode(s){_reused(r)}, {r.skipped} already done; {r.frames} frames in {r.files} data and "
        f"video file(s) in {out_dir}"
    )
    _refuse_emptied(out_dir, r, allow_empty)


@app.command()
def pin(contract: Annotated[Path, typer.Argument(help="frame contract")]):
    """Print the sha256 that pins the contract's sources (its `source.sha256`): over every file's sha256."""
    from dataengine.contract import load_contract
    from dataengine.episode.sources import resolve_files
    from dataengine.passes.provenance import files_of, hash_files, pin_of

    lc = load_contract(contract)
    files = sorted({f for s in resolve_files(lc) for f in files_of(s)})
    value = pin_of(hash_files(files, {}))
    state = ""
    if lc.contract.source.sha256:
        state = (
            " (matches source.sha256)" if value == lc.contract.source.sha256 else " (source.sha256 differs)"
        )
    err.print(f"{len(files)} source file(s){state}")
    print(value)


@app.command()
def stats(
    dataset: Annotated[Path, typer.Argument(help="a converted dataset directory")],
):
    """Recompute meta/stats.json and meta/normalization.json from the written parquet."""
    from dataengine.base.atomic import DirectoryLock, clean_temporaries
    from dataengine.dataset import format as fmt
    from dataengine.dataset.stats import compute

    if not (dataset / fmt.INFO).is_file():
        raise EngineError(f"{dataset}: not a converted dataset (no {fmt.INFO})")
    with DirectoryLock(dataset), _progress_bar("statistics") as p:
        clean_temporaries(dataset)  # what a killed run left under temporary names
        task = p.add_task("stats", total=None, note="")
        r = compute(dataset, progress=lambda i, n: p.update(task, completed=i, total=n))
    out.print(
        f"stats of {r['frames']} frames in {r['files']} data file(s), profile {r['profile']}: "
        f"{dataset / fmt.STATS}, {dataset / fmt.NORMALIZATION}"
    )


@app.command()
def mix(
    datasets: Annotated[list[Path], typer.Argument(help="converted datasets, one profile each")],
    out_file: Annotated[Path, typer.Option("-o", "--out", help="mixture file to write")] = Path(
        "mixture.json"
    ),
    alpha: Annotated[float, typer.Option("--alpha", help="duration exponent: weight = hours ** alpha")] = 0.4,
    cap: Annotated[float, typer.Option("--cap", help="largest probability of one profile")] = 0.2,
):
    """The training mixture: p = CapNorm(hours ** alpha; cap), written as mixture.json for the loader."""
    from dataengine.base.atomic import write_text
    from dataengine.corpus.mixture import build

    doc = build(datasets, alpha, cap)
    write_text(out_file, json.dumps(doc, indent=1) + "\n")
    t = Table(title=f"mixture (alpha {alpha}, cap {cap})", show_edge=False)
    for col in ("profile", "embodiment", "hours", "episodes", "weight", "p", ""):
        t.add_column(col)
    for q in sorted(doc["profiles"], key=lambda q: -q["probability"]):
        t.add_row(
            q["profile"],
            str(q["embodiment"]),
            f"{q['hours']:.4f}",
            str(q["episodes"]),
            f"{q['raw_weight']:.4f}",
            f"{q['probability']:.4f}",
            "capped" if q["capped"] else "",
        )
    out.print(t)
    out.print(f"mixture: {out_file} (sha256 {doc['sha256'][:12]})")


@app.command()
def report(
    datasets: Annotated[list[Path], typer.Argument(help="converted datasets")],
    out_dir: Annotated[Path, typer.Option("-o", "--out", help="report directory")] = Path("report"),
    mixture: Annotated[
        Path | None, typer.Option("--mixture", help="mixture.json from `dataengine mix`")
    ] = None,
    validation: Annotated[
        Path | None, typer.Option("--validation", help="JSON report of dataengine-validate")
    ] = None,
):
    """Corpus report: a static HTML page with plots (hours, mixture, rejections, trims, distributions)."""
    require("matplotlib", "dataengine report")
    from dataengine.corpus.report import build

    page = build(datasets, out_dir, mixture, validation)
    out.print(f"report: {page} (open it in a browser)")


@app.command()
def view(
    target: Annotated[Path, typer.Argument(help="a converted dataset, or with --source a frame contract")],
    sources: Annotated[
        list[Path] | None, typer.Argument(help="with --source: source files (default: the contract's)")
    ] = None,
    episode: Annotated[
        int, typer.Option("--episode", min=0, help="episode index (dataset) or position (source)")
    ] = 0,
    source: Annotated[
        bool, typer.Option("--source", help="TARGET is a contract: show a source episode before conversion")
    ] = False,
    save: Annotated[Path | None, typer.Option("--save", help="write a .rrd file")] = None,
    serve: Annotated[
        bool, typer.Option("--serve", help="serve the recording on 127.0.0.1 until Ctrl-C")
    ] = False,
    port: Annotated[int, typer.Option("--port", help="port of --serve")] = 9876,
):
    """Inspect one episode in rerun: cameras, every slot (action over state), 3-D poses, the robot, decisions."""
    require("rerun", "dataengine view")
    from dataengine.readers.view import from_dataset, from_source, record, serve_file

    v = from_source(target, sources, episode) if source else from_dataset(target, episode)
    if not save and not serve:
        raise EngineError("view: give --save FILE.rrd or --serve")
    path = save or Path("build") / "view" / (v.name.replace("/", "_") + ".rrd")
    record(v, path)  # complete (flushed and renamed) when it returns, or not there at all
    for note in v.notes:
        err.print(f"[yellow]note:[/] {escape(note)}", highlight=False)
    out.print(f"recording: {path}  (open it with `rerun {path}`)")
    if serve:
        serve_file(path, port)


@app.command()
def sample(
    source: Annotated[Path, typer.Argument(help="a converted dataset or a mixture.json")],
    n: Annotated[int, typer.Option("--n", min=1, help="samples to draw")] = 4,
    save: Annotated[Path, typer.Option("--save", help="PNG to write")] = Path("samples.png"),
    seed: Annotated[int, typer.Option("--seed")] = 0,
    image_size: Annotated[int, typer.Option("--image-size", min=16, help="frame side in pixels")] = 224,
):
    """Draw training samples as the loader gives them: each view now and at +32/+64, and the action chunk."""
    require("torch", "dataengine sample")
    require("matplotlib", "dataengine sample")
    from dataengine.readers.sample_plot import plot_samples

    plot_samples(source, n, save, seed, image_size)
    out.print(f"samples: {save}")


def _demo_format(out_dir: Path, fmt: str, episodes: int, workers) -> tuple[dict, Path, bool]:
    """One format: synthesise with planted defects, plan and write, check the decisions against the truth
    and validate; one line of result. (plan summary, dataset, valid)"""
    from dataengine.synth import SynthConfig, write_synthetic
    from validator.core import validate

    d = out_dir / fmt
    s = write_synthetic(
        d / "src",
        SynthConfig(fmt=fmt, episodes=episodes, seed=0, defects=True),
        force=True,
        progress=True,
    )
    ds = d / "dataset"
    if ds.exists():
        import shutil

        shutil.rmtree(ds)
    summary = _run_plan(d / "src" / "contract.yaml", ds, None, "local", workers)
    w = _run_write(ds, "local", workers)
    truth = json.loads((d / "src" / "truth.json").read_text())
    agree = sum(
        (e["status"], e["reason"]) == (t["expected"]["status"], t["expected"]["reason"])
        for e, t in zip(summary["episodes_detail"], truth["episodes"], strict=True)
    )
    reasons = ", ".join(f"{k} x{v}" for k, v in summary["rejected_by_reason"].items()) or "none"
    rep = validate([ds], workers=workers)  # the independent checker, as a CI job would run it
    checked = sum(t.checked for t in rep.tallies.values())
    verdict = (
        f"[green]valid[/] ({checked} checks)"
        if rep.ok
        else f"[red]INVALID[/]: {'; '.join(f.line() for f in rep.failures[:3])}"
    )
    out.print(
        f"{fmt:13s} {s['episodes']} episodes, {len(s['defects'])} planted defects -> "
        f"[green]{summary['retained']} retained[/] ({w.frames} frames), "
        f"[red]{summary['rejected']} rejected[/] ({reasons}); decisions = truth in {agree}/{episodes}; "
        f"{verdict}"
    )
    return summary, ds, rep.ok


def _print_shipped_contracts() -> None:
    from dataengine.base.paths import contracts_dir
    from dataengine.contract import check_contract_file

    for f in sorted(contracts_dir().glob("*.yaml")):
        if f.name == "canonical80.yaml":
            continue
        issues = check_contract_file(f)
        out.print(
            f"shipped contract {f.name}: "
            + ("[green]ok[/]" if not issues else f"[yellow]not checkable here[/] ({issues[0].message})")
        )


def _demo_outputs(out_dir: Path, datasets: list[Path], workers, fmt: str) -> bool:
    """validate -> mix -> report -> view over every format's dataset, as a training team would run them;
    whether all are valid. `fmt`: the format the closing hint names."""
    from dataengine.base.atomic import write_text
    from dataengine.corpus.mixture import MixtureError
    from dataengine.corpus.mixture import build as build_mixture
    from dataengine.corpus.report import build as build_report
    from dataengine.dataset.meta import DatasetMeta
    from dataengine.readers.view import from_dataset, record
    from validator.core import validate

    rep = validate(datasets, workers=workers)
    write_text(out_dir / "validation.json", rep.to_json())
    with_frames = [d for d in datasets if DatasetMeta(d).total_frames]
    try:
        mixture = build_mixture(with_frames)
        write_text(out_dir / "mixture.json", json.dumps(mixture, indent=1) + "\n")
    except MixtureError as e:  # e.g. too few datasets with retained frames for the cap
        mixture = None
        out.print(f"[yellow]no mixture[/]: {escape(str(e))}")
    page = build_report(
        datasets,
        out_dir / "report",
        out_dir / "mixture.json" if mixture else None,
        out_dir / "validation.json",
    )
    rrd = out_dir / "episode.rrd"
    if with_frames:
        record(from_dataset(with_frames[0], 0), rrd)
    out.rule("outputs")
    out.print(
        f"validation of all {len(datasets)} datasets: {'[green]valid[/]' if rep.ok else '[red]INVALID[/]'} -> {out_dir}/validation.json"
    )
    if mixture:
        out.print(
            "mixture (CapNorm(h^0.4; 0.2)): "
            + ", ".join(f"{q['profile']} {q['probability']:.1%}" for q in mixture["profiles"])
            + f" -> {out_dir}/mixture.json"
        )
    out.print(f"corpus report: {page} (open it in a browser)")
    if with_frames:
        out.print(f"episode 0 of {with_frames[0].parent.name} in rerun: {rrd} (open it with `rerun {rrd}`)")
    out.print(
        f"\ndatasets (LeRobot v3 layout, masked 80-D) are under {out_dir}/<format>/dataset; "
        f"check one yourself with `dataengine-validate {out_dir}/{fmt}/dataset`."
    )
    return rep.ok


@app.command()
def demo(
    out_dir: Annotated[Path, typer.Option("--out", help="working directory of the demo")] = Path(
        "build/demo"
    ),
    episodes: Annotated[
        int, typer.Option("--episodes", min=6, help="per format; the first 4 carry planted defects")
    ] = 9,
    workers: WorkersOpt = None,
):
    """Synthetic sources in every format -> convert (plan + write) -> decisions checked against the truth."""
    from dataengine.synth import FORMATS

    out.rule("MM-ABC data engine demo")
    first = None
    failures = 0
    for fmt in FORMATS:
        summary, ds, ok = _demo_format(out_dir, fmt, episodes, workers)
        failures += not ok
        first = first or (fmt, summary, ds)
    fmt, summary, ds = first
    out.rule(f"plan summary, {fmt}")
    _print_summary(summary)
    _print_shipped_contracts()
    all_valid = _demo_outputs(out_dir, [out_dir / f / "dataset" for f in FORMATS], workers, fmt)
    if failures or not all_valid:
        raise typer.Exit(1)


@corpus_app.command("build")
def corpus_build(corpus: Annotated[Path, typer.Argument(help="corpus file (YAML)")]):
    """Plan, write (packed), validate every profile, then mix, report and write the corpus manifest;
    resumes as a whole; exit 1 if a profile failed or is invalid."""
    require("matplotlib", "dataengine corpus build (its report)")
    from dataengine.corpus.build import build
    from dataengine.corpus.spec import load_corpus

    lc = load_corpus(corpus)
    done = {"episodes": 0, "hours": 0.0}
    lock = threading.Lock()  # profiles build in threads of their own: their callbacks come from there
    with _progress_bar("corpus", named=True) as p:
        task = p.add_task("all profiles", total=len(lc.spec.profiles), note="")
        rows: dict[str, object] = {}  # one line per profile, from its first event

        def on_profile(name, stage, hours):
            with lock:
                if name not in rows:
                    rows[name] = p.add_task(name, total=None, note="")
                if stage in ("up to date", "validate", "failed"):
                    done["hours"] += hours
                    p.update(task, advance=1)
                p.update(rows[name], note=stage)
                p.update(task, note=f"{done['episodes']} episodes written, {done['hours']:.2f} h built")

        def on_episode(name):
            with lock:
                done["episodes"] += 1
                p.update(rows[name], advance=1)

        r = build(lc, on_profile, on_episode)
    t = Table(show_edge=False)
    for col in ("profile", "status", "retained", "hours", "note"):
        t.add_column(col)
    for s in r.profiles:
        t.add_row(s.name, s.status, str(s.retained), f"{s.hours:.4f}", s.error or "")
    out.print(t)
    out.print(f"corpus manifest: {lc.output / 'manifest.parquet'}; mixture: {r.mixture or r.mixture_error}")
    if not r.ok:
        raise typer.Exit(1)


@corpus_app.command("status")
def corpus_status(corpus: Annotated[Path, typer.Argument(help="corpus file (YAML)")]):
    """Each profile: done, stale (its contract or sources changed), running, failed, invalid or not built."""
    from dataengine.corpus.build import status
    from dataengine.corpus.spec import load_corpus

    rows = status(load_corpus(corpus))
    w = max([len("profile")] + [len(n) for n, _, _ in rows])
    colour = {"done": "green", "stale": "yellow", "running": "cyan", "failed": "red", "invalid": "red"}
    out.print(f"[bold]{'profile':<{w}}  {'state':<9}  detail[/]")
    for name, state, detail in rows:  # one line each, never wrapped: the detail names files
        c = colour.get(state, "white")
        out.print(f"{name:<{w}}  [{c}]{state:<9}[/]  {escape(str(detail))}", soft_wrap=True, highlight=False)


@corpus_app.command("schema")
def corpus_schema(
    write: Annotated[bool, typer.Option("--write", help="write contracts/corpus.schema.json")] = False,
):
    """Print (or write) the JSON Schema of a corpus file."""
    from dataengine.base.paths import corpus_schema_path
    from dataengine.corpus.spec import corpus_schema_text

    if write:
        from dataengine.base.atomic import write_text

        write_text(corpus_schema_path(), corpus_schema_text())
        print(f"wrote {corpus_schema_path()}")
    else:
        sys.stdout.write(corpus_schema_text())


def main() -> None:
    try:
        app()
    except EngineError as e:
        if os.environ.get("DATAENGINE_DEBUG"):
            raise
        print(f"error: {e}", file=sys.stderr)
        sys.exit(e.exit_code)
    except ImportError as e:  # an optional module a command reached without asking `require` first
        message = missing_extra_message(e)
        if message is None or os.environ.get("DATAENGINE_DEBUG"):
            raise
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
