"""Pass 1 (`dataengine plan`): decide every episode and record it in the manifest, decoding no image."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from adapters.types import EpisodeRef
from dataengine.base.atomic import DirectoryLock, OutputError, clean_temporaries, write_text
from dataengine.base.errors import EngineError
from dataengine.base.executors import check_executor, check_shared_output, run_units
from dataengine.contract import LoadedContract, load_contract
from dataengine.dataset import format as fmt
from dataengine.dataset.manifest import ManifestWriter
from dataengine.episode.canonicalize import fk_notes
from dataengine.episode.pipeline import failed_outcome, process, worker_imports
from dataengine.episode.saturation import SaturationNote
from dataengine.episode.sources import list_episodes, resolve_files
from dataengine.episode.tiers import contract_doubt
from dataengine.passes.decisions import PlanSummary, reject_duplicate, rows_from_outcome
from dataengine.passes.provenance import (
    cache_path,
    check_pin,
    files_of,
    hash_files,
    links_outside,
    read_cache,
    source_sha256,
    write_cache,
)
from dataengine.passes.stage_keys import stage_keys

_CHECKED: dict[tuple[str, str], LoadedContract] = {}  # loaded in full by this process (or its fork parent)


@lru_cache(maxsize=4)
def pinned_contract(path: str, sha: str) -> LoadedContract:
    """A contract checked in full when the plan was made, pinned by its sha256: schema-checked only (or
    the very contract this process checked in full: parsing it again would be pass 1's largest cost)."""
    if (path, sha) in _CHECKED:
        return _CHECKED[(path, sha)]
    lc = load_contract(path, semantic=False)
    if lc.sha256 != sha:
        raise OutputError(
            f"{path}: the contract changed since the plan was made (sha256 differs); plan again"
        )
    return lc


@dataclass(frozen=True)
class PlanUnit:
    """A worker's task in pass 1: decide one episode."""

    contract_path: str
    contract_sha256: str
    ref: EpisodeRef


def plan_unit(unit: PlanUnit) -> list[dict]:
    """The episode's manifest rows: one, or one per retained segment (tiers.segments: all)."""
    ref = unit.ref
    lc = pinned_contract(unit.contract_path, unit.contract_sha256)
    c = lc.contract
    try:
        o = process(lc, ref, with_images=False)
    except EngineError:
        raise
    except Exception as e:  # one pathological episode must not stop a corpus-sized run: record it
        o = failed_outcome(ref, f"{type(e).__name__}: {e}")
    rows = rows_from_outcome(o, c.name, c.source.robot.embodiment, lc.sha256, c.source.control_hz)
    for r in rows:
        if r["status"] == "retained":
            r["stage_keys"] = stage_keys(lc, o, (r["retained_start"], r["retained_stop"]))
    return rows


class StreamRates:
    """Timing the plan says once rather than per episode. The fastest rate each mapped stream showed relative to the control grid, over every episode. A stream a
        little faster than the grid (50 Hz on 43.5 Hz: a control_hz read off the receive clock) is resampled,
        its samples between grid points dropped: the plan says so once instead of doing it silently. Streams
        several times faster (joint states at 500 Hz, control at 30 Hz) are downsampled on purpose. And the
    largest offset between a LeRobot dataset's row timestamps and its videos, with the pairing rule used."""

    FASTER = 1.05  # 5 % above the grid: more than clock jitter
    ON_PURPOSE = 2.0
    SLOWER = 0.95  # 5 % below: every grid point not a sample (a 30 fps subset read at 50 Hz)
    OFFSET_TOL_S = 1e-3  # float32 timestamps round to about 1 us

    def __init__(self, lc: LoadedContract):
        self.hz = lc.contract.source.control_hz
        self.cameras = {cam.stream for cam in lc.contract.cameras}
        self.ratio: dict[str, float] = {}
        self.slowest: dict[str, float] = {}
        self.offset: float | None = None  # the largest row-to-video offset of any episode
        self.pairing = lc.contract.source.video_pairing

    def add(self, row: dict) -> None:
        for d in json.loads(row.get("sync_diagnostics") or "[]"):
            if d["stream"] in self.cameras or d.get("grid_points", 0) < 10:
                continue
            r = d["samples"] / d["grid_points"]
            if r > self.ratio.get(d["stream"], 0.0):
                self.ratio[d["stream"]] = r
            covered = d["grid_points"] - d.get("before_first", 0)  # a stream that starts late is not slow
            slow = d["samples"] / covered if covered >= 10 else 1.0
            if slow < self.slowest.get(d["stream"], float("inf")):
                self.slowest[d["stream"]] = slow

    def add_offset(self, row: dict) -> None:
        off = row.get("video_offset_s")
        if off is not None and abs(off) > abs(self.offset or 0.0):
            self.offset = off

    def notes(self) -> list[str]:
        out = []
        if self.offset is not None and abs(self.offset) > self.OFFSET_TOL_S:
            how = (
                "rows are paired with the video frame at their timestamp (`source.video_pairing: "
                "timestamp`, LeRobot's loader rule)"
                if self.pairing == "timestamp"
                else "rows are paired with frames by frame_index (the order LeRobot writes them; "
                "`source.video_pairing: timestamp` follows LeRobot's loader, which pairs by timestamp)"
            )
            out.append(
                f"video: row timestamps are up to {self.offset:+.3f} s off the video clock at the same "
                f"frame_index (manifest column video_offset_s); {how}"
            )
        return (
            out
            + [
                f"{s}: about {r * self.hz:.1f} Hz on the {self.hz:g} Hz control grid ({r:.2f}x): it is resampled, "
                "and samples between grid points are not used; if it is the control stream, control_hz should be "
                "its rate (`dataengine audit` shows its header-clock rate)"
                for s, r in sorted(self.ratio.items())
                if self.FASTER < r < self.ON_PURPOSE
            ]
            + [
                f"{s}: about {r * self.hz:.1f} Hz on the {self.hz:g} Hz control grid ({r:.2f}x): the grid has points "
                "between its samples, filled by its sync mode (interpolated or held); if it is the control stream, "
                "control_hz should be its rate (`dataengine audit` shows it)"
                for s, r in sorted(self.slowest.items())
                if 1 / self.ON_PURPOSE < r < self.SLOWER
            ]
        )


def _refuse_foreign_directory(out: Path) -> None:
    """A dataset directory may be planned again (its stale files are replaced or removed by the writer);
    any other non-empty directory is somebody's files, which the writer must not touch."""
    if not out.exists():
        return
    if not out.is_dir():
        raise EngineError(f"{out}: exists and is not a directory")
    ours = (out / fmt.PLAN).is_file() or (out / fmt.MANIFEST).is_file()
    # a plan that failed on its first file leaves empty directories and its lock: nobody's files
    if not ours and any(  # stops at the first file: a foreign directory may be large
        not p.is_dir() and p.name != fmt.LOCK and ".tmp-" not in p.name for p in out.rglob("*")
    ):
        raise EngineError(f"{out}: not empty and not a dataset of ours; choose a new output directory")


def plan(
    contract_path: Path,
    out: Path,
    sources: list[Path] | None = None,
    executor: str = "local",
    workers: int | None = None,
    on_row=None,
    on_listed=None,
    follow_symlinks: bool = False,
) -> dict:
    """Decide every episode. Rows stream from the executor into the manifest and a running summary, so the
    driver's memory does not grow with the number of episodes (only the listing's small refs are held)."""
    # checked before the output directory is created, so a bad call leaves nothing behind
    check_executor(executor)
    lc = load_contract(contract_path)
    out = Path(out)
    _CHECKED[(str(lc.path.resolve()), lc.sha256)] = lc
    for src in sources or []:
        if not Path(src).exists():
            raise EngineError(f"{src}: no such source file or directory")
    _refuse_foreign_directory(out)
    listing = list_episodes(lc, [Path(s).resolve() for s in sources] if sources else None)
    if not listing.refs and listing.problems:  # nothing to decide: the sources themselves are bad
        raise EngineError(str(listing.problems[0]))
    if not follow_symlinks:
        _refuse_links_outside(listing)
    _refuse_crops_off_the_frame(lc, listing)
    _refuse_mixed_frame_sizes(lc, listing)
    notes = fk_notes(lc)  # contract-wide, so said once here rather than per episode
    hashes, source_sha = _hash_sources(lc, listing, sources, executor, workers, notes)
    if on_listed:
        on_listed(len(listing.refs))
    with DirectoryLock(out):
        clean_temporaries(out)  # what a killed plan or write left under temporary names
        check_shared_output(out, executor, workers)
        write_cache(cache_path(lc.path), hashes)
        acc, rates, clipped = _decide_all(out, lc, listing, source_sha, executor, workers, on_row)
        s = acc.as_dict()
        s["problems"] = notes + rates.notes() + clipped.notes() + [str(p) for p in listing.problems]
        s["contract"] = {"path": str(lc.path.resolve()), "sha256": lc.sha256, "name": lc.contract.name}
        s["contract_doubt"] = contract_doubt(s, lc.contract.tiers)
        write_text(out / fmt.PLAN_SUMMARY, json.dumps(s, indent=2) + "\n")
        write_text(
            out / fmt.PLAN,
            json.dumps(
                {
                    "contract_path": str(lc.path.resolve()),
                    "contract_sha256": lc.sha256,
                    # absolute: pass 2 may run from another directory, and matches sources by path
                    "sources": [str(Path(p).resolve()) for p in (sources or [])],
                },
                indent=2,
            )
            + "\n",
        )
    return s


def _refuse_crops_off_the_frame(lc: LoadedContract, listing) -> None:
    """A camera crop that leaves the frame, refused before anything is written where the frame size is
    declared (a LeRobot dataset's info.json); other sources find it when pass 2 decodes the frames."""
    crops = [(k, cam) for k, cam in enumerate(lc.contract.cameras) if cam.crop is not None]
    if not crops or lc.contract.source.format != "lerobot":
        return
    from adapters.lerobot import frame_shape

    for root in sorted({Path(ref.source) for ref in listing.refs}):
        for k, cam in crops:
            shape, r = frame_shape(root, cam.stream), cam.crop
            if shape is not None and (r.x + r.width > shape[1] or r.y + r.height > shape[0]):
                raise EngineError(
                    f"{lc.path}: cameras[{k}].crop x {r.x}..{r.x + r.width}, y {r.y}..{r.y + r.height} leaves "
                    f"{cam.stream}'s {shape[1]} x {shape[0]} frames (as the LeRobot dataset {root} declares them)"
                )


def _refuse_mixed_frame_sizes(lc: LoadedContract, listing) -> None:
    """A view whose LeRobot sources declare different frame sizes (AgiBot World 2026's archives), refused
    before anything is written unless the contract scales it (`cameras[].size`) or crops it to one size:
    one dataset holds one size per view. Other sources meet the same rule when pass 2 packs the view."""
    if lc.contract.source.format != "lerobot":
        return
    from adapters.lerobot import frame_shape

    roots = sorted({Path(ref.source) for ref in listing.refs})
    for k, cam in enumerate(lc.contract.cameras):
        if cam.size is not None or cam.crop is not None:
            continue
        seen: dict[tuple[int, int], Path] = {}
        for root in roots:
            shape = frame_shape(root, cam.stream)
            if shape is not None:
                seen.setdefault(shape, root)
        if len(seen) > 1:
            (a, ra), (b, rb) = list(seen.items())[:2]
            raise EngineError(
                f"{lc.path}: cameras[{k}] ({cam.stream}) is {a[1]} x {a[0]} in {ra} but {b[1]} x {b[0]} in {rb}, "
                f"and one dataset holds one size per view: set cameras[{k}].size, e.g. "
                f"{{width: {a[1]}, height: {a[0]}}}, to scale every episode to it"
            )


def _refuse_links_outside(listing) -> None:
    for s in sorted({Path(r.source) for r in listing.refs}):
        outside = links_outside(s)
        if outside:
            link, target = outside[0]
            raise EngineError(
                f"{link}: a symlink to {target}, outside the source {s}; pass --follow-symlinks to read it"
            )


def _hash_sources(lc: LoadedContract, listing, sources, executor, workers, notes: list[str]):
    """Every source file hashed (cached by size and mtime), and the contract's pin checked, before any
    decision: (the hashes, source -> its sha256). A pin left unchecked is said in `notes`."""
    sources_of = sorted({Path(r.source) for r in listing.refs})
    planned = sorted({f for s in sources_of for f in files_of(s)})
    if sources:
        pinned_files: list[Path] | None = None  # sources given on the command line: not the pinned set
    else:
        pinned_files = sorted({f for s in resolve_files(lc) for f in files_of(s)})
    cache = read_cache(cache_path(lc.path))
    hashes = hash_files(sorted(set(planned) | set(pinned_files or [])), cache, executor, workers)
    by_path = {h.path: h for h in hashes}
    if pinned_files is not None:
        check_pin(lc.path, lc.contract.source.sha256, [by_path[str(f)] for f in pinned_files])
    elif lc.contract.source.sha256:
        notes.append("sources given on the command line: source.sha256 (the contract's pin) not checked")
    return hashes, {str(s): source_sha256(s, by_path) for s in sources_of}


def _decide_all(
    out: Path, lc: LoadedContract, listing, source_sha: dict[str, str], executor, workers, on_row
):
    """Every episode decided on the executor, its rows streamed into the manifest (a later copy of a
    retained episode's content rejected as a duplicate) and into the summaries said once per plan."""
    units = ((PlanUnit(str(lc.path.resolve()), lc.sha256, ref),) for ref in listing.refs)
    acc, rates, clipped = PlanSummary(), StreamRates(lc), SaturationNote()
    first_of: dict[str, tuple[str, str]] = {}  # content sha256 -> the first episode that has it
    with ManifestWriter(out / fmt.MANIFEST) as manifest:
        for row in (
            r
            for rows in run_units(plan_unit, units, executor, workers, worker_imports(lc, False))
            for r in rows
        ):
            row["source_sha256"] = source_sha[row["source"]]
            digest = row.get("content_sha256")
            if row["status"] == "retained" and digest:  # listing order: the first copy stays
                if digest in first_of:
                    reject_duplicate(row, first_of[digest])
                else:
                    first_of[digest] = (row["source"], row["episode_key"])
            manifest.add(row)
            acc.add(row)
            rates.add(row)
            rates.add_offset(row)
            clipped.add(row)
            if on_row:
                on_row(row)
    return acc, rates, clipped
