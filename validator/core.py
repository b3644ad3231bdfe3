"""Validation of whole datasets: dataset-level checks here, episode checks (validator.episode) in workers."""

from __future__ import annotations

import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from . import generic, stats_check
from .contract_view import urdf_limits, view_of
from .dataset import Dataset, load
from .episode import Context, check_episode, file_hash
from .files import check_duplicates, check_video_files, data_file_offsets
from .levels import left_out
from .pools import pool_context
from .registry import DEPTHS, OURS, check
from .report import Failure, Report
from .tiers_view import thresholds_of

DEFAULT_GAP_FACTOR = 3.0  # DESIGN.md's Tier 2 default, used when neither canonical.json nor the contract says
SCALARS = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}


@check("schema.info", level="dataset", kinds=(OURS,), reads="meta/info.json, the layout's dims")
def _check_info(ds: Dataset, rep: Report, dims: int) -> bool:
    def fail(where, expected, actual):
        rep.fail(Failure("schema.info", ds.name, None, f"meta/info.json {where}", str(expected), str(actual)))

    rep.ran("schema.info")
    info = ds.info
    before = rep.tallies["schema.info"].failed
    if info.get("codebase_version") != "v3.0":
        fail("codebase_version", "v3.0", info.get("codebase_version"))
    if not isinstance(info.get("fps"), (int, float)) or info["fps"] <= 0:
        fail("fps", "a positive number", info.get("fps"))
    feats = info.get("features") or {}
    for key, dtype in (
        ("observation.state", "float32"),
        ("action", "float32"),
        ("observation.state_mask", "bool"),
        ("action_mask", "bool"),
    ):
        f = feats.get(key)
        if not f:
            fail(f"features.{key}", "declared", "missing")
        elif f.get("dtype") != dtype or f.get("shape") != [dims] or len(f.get("names") or []) != dims:
            fail(
                f"features.{key}", f"{dtype} [{dims}] with {dims} names", f"{f.get('dtype')} {f.get('shape')}"
            )
    for key, dtype in SCALARS.items():
        if (feats.get(key) or {}).get("dtype") != dtype:
            fail(f"features.{key}", dtype, (feats.get(key) or {}).get("dtype"))
    for key, f in feats.items():
        if f.get("dtype") == "video":
            shape = f.get("shape") or []
            vfps = (f.get("info") or {}).get("video.fps")
            if len(shape) != 3 or shape[2] != 3:
                fail(f"features.{key}.shape", "[height, width, 3]", shape)
            if vfps != info.get("fps"):
                fail(f"features.{key}.info.video.fps", info.get("fps"), vfps)
    if any(key.startswith("observation.images.") for key in feats) and not info.get("video_path"):
        fail("video_path", "a path template", info.get("video_path"))
    return rep.tallies["schema.info"].failed == before


@check("schema.counts", level="dataset", kinds=(OURS,), reads="meta/info.json totals, the episodes metadata")
def _check_counts(ds: Dataset, rep: Report) -> None:
    def fail(where, expected, actual):
        rep.fail(Failure("schema.counts", ds.name, None, where, str(expected), str(actual)))

    eps, info = ds.episodes, ds.info
    rep.ran("schema.counts")
    if info.get("total_episodes") != len(eps):
        fail("meta/info.json total_episodes", f"{len(eps)} (episodes metadata)", info.get("total_episodes"))
    total = sum(int(e["length"]) for e in eps)
    if info.get("total_frames") != total:
        fail("meta/info.json total_frames", f"{total} (sum of episode lengths)", info.get("total_frames"))
    if ds.tasks is not None and info.get("total_tasks") != len(ds.tasks):
        fail("meta/info.json total_tasks", f"{len(ds.tasks)} (tasks.parquet)", info.get("total_tasks"))
    start = 0
    for k, e in enumerate(sorted(eps, key=lambda e: e["episode_index"])):
        rep.ran("schema.counts")
        if e["episode_index"] != k:
            fail(f"episodes metadata row {k} episode_index", k, e["episode_index"])
        if e["dataset_from_index"] != start or e["dataset_to_index"] - e["dataset_from_index"] != e["length"]:
            fail(
                f"episodes metadata episode {e['episode_index']} row range",
                f"{start}..{start + e['length']}",
                f"{e['dataset_from_index']}..{e['dataset_to_index']}",
            )
        start += int(e["length"])


@check(
    "manifest.episodes",
    level="dataset",
    kinds=(OURS,),
    reads="meta/manifest.parquet, the episodes, data/ and videos/",
)
def _check_manifest(ds: Dataset, rep: Report) -> dict[int, dict]:
    """Retained rows vs episodes on disk; returns retained rows by episode_index."""

    def fail(where, expected, actual, episode=None):
        rep.fail(Failure("manifest.episodes", ds.name, episode, where, str(expected), str(actual)))

    kept = [r for r in ds.manifest if r.get("status") == "retained"]
    by_index: dict[int, dict] = {}
    rep.ran("manifest.episodes")
    for r in kept:
        i = r.get("episode_index")
        if i is None or i in by_index:
            fail(f"manifest row {r.get('episode_uid')}", "a unique episode_index", i)
            continue
        by_index[int(i)] = r
    on_disk = {int(e["episode_index"]): e for e in ds.episodes}
    for i in sorted(set(on_disk) | set(by_index)):
        rep.ran("manifest.episodes")
        r, e = by_index.get(i), on_disk.get(i)
        if r is None:
            fail("meta/manifest.parquet", "a retained row for the episode on disk", "none", i)
        elif e is None:
            fail("meta/episodes", f"episode {i} of manifest row {r.get('episode_uid')}", "none", i)
        else:
            n = r["retained_stop"] - r["retained_start"]
            if n != e["length"] or r.get("dataset_from_index") != e["dataset_from_index"]:
                fail(
                    "manifest retained range",
                    f"{e['length']} frames from {e['dataset_from_index']}",
                    f"{n} frames from {r.get('dataset_from_index')}",
                    i,
                )
    # every data and video file is some retained episode's output
    referenced = set()
    for r in kept:
        try:
            referenced |= set(json.loads(r.get("outputs") or "{}"))
        except ValueError:
            pass
    for sub in ("data", "videos"):
        for p in sorted((ds.root / sub).rglob("*")) if (ds.root / sub).is_dir() else []:
            if p.is_file():
                rel = p.relative_to(ds.root).as_posix()
                rep.ran("manifest.episodes")
                if rel not in referenced:
                    fail(rel, "a file the manifest records", "an unrecorded file")
    return by_index


@check(
    "manifest.sha256", level="dataset", kinds=(OURS,), reads="the manifest's outputs, every file they name"
)
def _check_hashes(
    ds: Dataset, rows: dict[int, dict], episodes: list[dict], rep: Report, workers: int
) -> None:
    """Every file a checked episode's manifest row records, hashed once however many episodes it packs;
    episodes sharing a file must record the same hash."""
    want: dict[str, tuple[str, int]] = {}

    def fail(episode: int, where: str, expected: str, actual: str) -> None:
        rep.ran("manifest.sha256")
        rep.fail(Failure("manifest.sha256", ds.name, episode, where, expected, actual))

    for e in episodes:
        k = int(e["episode_index"])
        r = rows.get(k)
        if r is None or not r.get("outputs"):
            continue
        try:
            outputs = json.loads(r["outputs"])
        except ValueError:
            fail(k, "manifest outputs", "JSON {file: sha256}", repr(r["outputs"])[:80])
            continue
        for f, sha in outputs.items():
            if f in want and want[f][0] != sha:
                fail(k, f, f"{want[f][0]} (as episode {want[f][1]} records)", sha)
            want.setdefault(f, (sha, k))
    files = sorted(want)
    paths = [ds.root / f for f in files]
    if workers > 1 and len(paths) > 1:
        with ProcessPoolExecutor(min(workers, len(paths)), mp_context=pool_context()) as pool:
            got = list(pool.map(file_hash, paths))
    else:
        got = [file_hash(p) for p in paths]
    for f, h in zip(files, got, strict=True):
        if h != want[f][0]:
            fail(want[f][1], f, want[f][0], h)
        else:
            rep.ran("manifest.sha256")


def _context(ds: Dataset, dims: int, seed: int, rep: Report, depth: str = "full") -> Context:
    prof = ds.profile or {}
    masks = {}
    for key, name in (("observation.state", "state_mask"), ("action", "action_mask")):
        if prof.get(name) is not None:
            masks[key] = np.asarray(prof[name], dtype=bool)
    cv = view_of(ds.contract or {}, ds.canonical["layout"])
    gap = (prof.get("thresholds") or {}).get("gap_factor") or cv.gap_factor or DEFAULT_GAP_FACTOR
    limits = {}
    urdf = prof.get("urdf")
    if urdf and (ds.root / urdf["file"]).is_file():
        limits = urdf_limits(ds.root / urdf["file"])
    else:
        rep.skip("contract.joint_limits", "the dataset carries no URDF")
    feats = ds.info.get("features") or {}
    shapes = {k: tuple(f["shape"][:2]) for k, f in feats.items() if f.get("dtype") == "video"}
    source = (ds.contract or {}).get("source") or {}
    synthetic = str(source.get("revision", "")).startswith("synthetic")
    if not synthetic:
        rep.skip("video.content", "not a synthetic source")
    return Context(
        root=ds.root,
        dataset=ds.name,
        fps=ds.fps,
        dims=dims,
        data_path=ds.info.get("data_path", ""),
        video_path=ds.info.get("video_path"),
        video_shapes=shapes,
        layout=ds.canonical["layout"],
        profile_masks=masks,
        contract=cv,
        limits=limits,
        tasks=ds.tasks or {},
        gap_factor=float(gap),
        synthetic=synthetic,
        quantiles=stats_check.targets(ds.stats or {}, dims),
        seed=seed,
        thresholds=thresholds_of(prof),
        depth=depth,
    )


def _with_masked(ep: dict, rows: dict[int, dict]) -> dict:
    """The episode with the slots its manifest row says were masked for it alone (one suspect channel)."""
    r = rows.get(int(ep["episode_index"])) or {}
    try:
        masked = [(m["feature"], int(m["slot"])) for m in json.loads(r.get("masked_slots") or "[]")]
    except (ValueError, KeyError, TypeError):
        masked = []
    return {**ep, "masked_slots": masked} if masked else ep


def _run_episode(args):
    ctx, ep, first_row = args
    return check_episode(ctx, ep, first_row)


def validate_dataset(
    root: Path,
    sample: int | None = None,
    workers: int = 1,
    seed: int = 0,
    allow_empty: bool = False,
    shard: tuple[int, int] | None = None,
    state_keys: list[str] | None = None,
    action_keys: list[str] | None = None,
    level: str = "full",
) -> Report:
    """Every check of one dataset that `level` reads (registry.DEPTHS: meta, data or full). With `shard=(i, n)`, only the episodes whose index is i modulo n, and the
    dataset-level checks (metadata, counts, manifest, file hashes) only on shard 0; the statistics and the
    duplicate digests are kept as mergeable partials (`merge_partials`) instead of being judged.
    `state_keys`, `action_keys`: the features another writer's dataset keeps its state and action in."""
    if generic.applies(root):
        if shard is not None:
            raise ValueError(
                f"--shard: {root} was not written by this engine (no meta/canonical.json): validate it whole"
            )
        return generic.validate(
            Path(root), sample, workers, seed, allow_empty, state_keys, action_keys, level
        )
    i, n = shard or (0, 1)
    rep = Report(datasets=[str(Path(root).resolve())])  # absolute: read from anywhere
    _note_unused_keys(rep, Path(root), state_keys, action_keys)
    rep.skip("time.sync", "engine datasets: time.timestamp checks each timestamp exactly")
    rep.skip("values.constant", "engine datasets: the masks say which channels exist")
    meta = rep if i == 0 else Report()  # dataset-level findings belong to shard 0 alone
    ds = load(root)
    for f in ds.problems:
        meta.fail(f)
    meta.ran("meta.files", 7)
    if ds.info is None or ds.canonical is None or ds.episodes is None:
        return _as_partial(rep, shard, None, True, ds) if shard else rep
    dims = int(ds.canonical["layout"]["dims"])
    if not _check_info(ds, meta, dims):
        return _as_partial(rep, shard, None, True, ds) if shard else rep
    _check_counts(ds, meta)
    _check_not_empty(ds, meta, allow_empty)
    rows = _check_manifest(ds, meta) if ds.manifest is not None else {}
    first_row = data_file_offsets(ds, meta, unread=level == "meta")
    check_video_files(ds, meta, unread=level != "full")  # the episodes open the videos at full only
    ctx = _context(ds, dims, seed, meta, level)
    eps = sorted(ds.episodes, key=lambda e: e["episode_index"])
    if sample is not None and sample < len(eps):
        rng = np.random.default_rng(seed)
        eps = [eps[k] for k in sorted(rng.choice(len(eps), sample, replace=False))]
        rep.sampled = True
    if i == 0:
        _check_hashes(ds, rows, eps, rep, workers)
    if level == "meta":  # no episode's rows or frames are read
        stats_check.shapes(ds.stats, ds.info.get("features") or {}, meta, ds.name)
        return left_out(rep, level, OURS)
    mine = [e for e in eps if int(e["episode_index"]) % n == i]
    units = [(ctx, _with_masked(e, rows), first_row.get(int(e["episode_index"]), 0)) for e in mine]
    total, complete = _check_episodes(rep, units, workers)
    if shard is not None:
        return _as_partial(left_out(rep, level, OURS), shard, total, complete, ds)
    check_duplicates(ds, rep)
    _judge_stats(ds, rep, total, complete)
    return left_out(rep, level, OURS)


def _note_unused_keys(rep: Report, root: Path, state_keys, action_keys) -> None:
    for flag, given, ours in (
        ("--state-key", state_keys, "observation.state"),
        ("--action-key", action_keys, "action"),
    ):
        if given and list(given) != [ours]:
            rep.note(f"{root.name}: {flag} not used: a dataset of this engine keeps it in {ours}")


@check("dataset.empty", level="dataset", kinds=(OURS,), reads="the episodes metadata")
def _check_not_empty(ds: Dataset, rep: Report, allow_empty: bool) -> None:
    rep.ran("dataset.empty")
    if not ds.episodes and not allow_empty:  # a CI job must not go green with no data
        rep.fail(
            Failure(
                "dataset.empty",
                ds.name,
                None,
                "meta/episodes",
                "at least one episode",
                "0",
                "every source episode was rejected: see meta/manifest.parquet; --allow-empty accepts it",
            )
        )


def _check_episodes(rep: Report, units: list, workers: int):
    """Every episode's checks (validator.episode), in workers; their reports merged into `rep`. Returns
    the merged partial statistics, and whether every episode's rows read."""
    if workers > 1 and len(units) > 1:  # forkserver: forking a process that already runs threads can hang
        with ProcessPoolExecutor(min(workers, len(units)), mp_context=pool_context()) as pool:
            results = list(pool.map(_run_episode, units))
    else:
        results = [_run_episode(u) for u in units]
    total = None
    complete = True
    for r, partial in results:
        rep.merge(r)
        if partial is None:
            complete = False
        else:
            total = partial if total is None else total.merge(partial)
    return total, complete


@check(
    "stats.match",
    level="dataset",
    kinds=(OURS,),
    reads="meta/stats.json, every episode's partial statistics",
    depth="data",
)
def _judge_stats(ds, rep: Report, total, complete: bool) -> None:
    if rep.sampled:
        rep.skip("stats.match", "needs every episode (run without --sample)")
        rep.note(
            "meta/stats.json not compared: it needs every episode (run without --sample); each sampled "
            "episode's own statistics in meta/episodes were"
        )
    elif ds.stats is None:
        pass  # meta.files reported it
    elif not complete:
        rep.skip("stats.match", "some data files do not read")
    elif total is not None:
        stats_check.compare(ds.stats, total, rep, ds.name)
    elif ds.stats:
        rep.ran("stats.match")
        rep.fail(
            Failure(
                "stats.match", ds.name, None, "meta/stats.json", "no statistics (no frames)", "statistics"
            )
        )


def _as_partial(rep: Report, shard, total, complete: bool, ds) -> Report:
    i, n = shard
    rep.partial = {
        "shard": [i, n],
        "dataset": ds.name,
        "complete": complete,
        "stats": stats_check.partial_to_dict(total) if total is not None else None,
        "stats_json": ds.stats if i == 0 else None,
        "digests": {str(k): v for k, v in rep.digests.items()},
    }
    rep.digests = {}
    return rep


def merge_partials(docs: list[dict]) -> Report:
    """The full verdict from the partial reports of shards 0..n-1 of one dataset: their tallies and failures
    added, then the duplicate and statistics checks over the merged digests and moments."""
    if not docs:
        raise ValueError("no partial reports to merge")
    parts = [d.get("partial") for d in docs]
    if any(p is None for p in parts):
        raise ValueError("a report to merge is not a partial one (run with --shard I/N)")
    n = parts[0]["shard"][1]
    got = sorted(p["shard"][0] for p in parts)
    if {p["shard"][1] for p in parts} != {n} or got != list(range(n)):
        raise ValueError(f"the reports are shards {got} of {n}: every shard 0..{n - 1} exactly once")
    if len({p["dataset"] for p in parts}) != 1:
        raise ValueError(f"the reports are of different datasets: {sorted({p['dataset'] for p in parts})}")
    rep = Report(datasets=docs[0]["datasets"])
    for d in docs:
        rep.merge(Report.from_dict(d))
    first = next(p for p in parts if p["shard"][0] == 0)
    rep.digests = {int(k): v for p in parts for k, v in p["digests"].items()}

    class _DS:  # what the dataset-level judges read
        name = first["dataset"]
        stats = first["stats_json"]

    totals = [stats_check.partial_from_dict(p["stats"]) for p in parts if p["stats"] is not None]
    total = None
    for t in totals:
        total = t if total is None else total.merge(t)
    check_duplicates(_DS, rep)
    _judge_stats(_DS, rep, total, all(p["complete"] for p in parts))
    return rep


def validate(
    paths: list[Path],
    sample: int | None = None,
    workers: int | None = None,
    seed: int = 0,
    allow_empty: bool = False,
    shard: tuple[int, int] | None = None,
    state_keys: list[str] | None = None,
    action_keys: list[str] | None = None,
    level: str = "full",
) -> Report:
    workers = workers or min(os.cpu_count() or 1, 8)
    if level not in DEPTHS:
        raise ValueError(f"--level {level}: choose one of {', '.join(DEPTHS)}")
    if shard is not None:
        if len(paths) != 1 or sample is not None:
            raise ValueError("--shard validates one dataset, every episode of its shard (not with --sample)")
        if level == "meta":
            raise ValueError(
                "--shard splits the episodes, which --level meta does not read: validate it whole"
            )
        return validate_dataset(
            Path(paths[0]), None, workers, seed, allow_empty, shard, state_keys, action_keys, level
        )
    total = Report()
    for p in paths:
        r = validate_dataset(
            Path(p), sample, workers, seed, allow_empty, None, state_keys, action_keys, level
        )
        total.datasets += r.datasets
        total.sampled |= r.sampled
        total.merge(r)
    return total
