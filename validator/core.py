"""Validation of whole datasets: dataset-level checks here, episode checks (validator.episode) in workers."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from . import stats_check
from .contract_view import urdf_limits, view_of
from .dataset import Dataset, load
from .episode import Context, check_episode
from .report import Failure, Report

DEFAULT_GAP_FACTOR = 3.0  # DESIGN.md's Tier 2 default, used when neither canonical.json nor the contract says
SCALARS = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}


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
            import json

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


def _context(ds: Dataset, dims: int, seed: int, rep: Report) -> Context:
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
        quantiles=stats_check.targets(ds.stats or {}),
        seed=seed,
    )


def _run_episode(args):
    ctx, ep, row = args
    return check_episode(ctx, ep, row)


def validate_dataset(root: Path, sample: int | None = None, workers: int = 1, seed: int = 0) -> Report:
    rep = Report(datasets=[str(Path(root).resolve())])  # absolute: read from anywhere
    ds = load(root)
    for f in ds.problems:
        rep.fail(f)
    rep.ran("meta.files", 7)
    if ds.info is None or ds.canonical is None or ds.episodes is None:
        return rep  # nothing further can be located
    dims = int(ds.canonical["layout"]["dims"])
    if not _check_info(ds, rep, dims):
        return rep
    _check_counts(ds, rep)
    rows = _check_manifest(ds, rep) if ds.manifest is not None else {}
    ctx = _context(ds, dims, seed, rep)
    eps = sorted(ds.episodes, key=lambda e: e["episode_index"])
    if sample is not None and sample < len(eps):
        rng = np.random.default_rng(seed)
        eps = [eps[i] for i in sorted(rng.choice(len(eps), sample, replace=False))]
        rep.sampled = True
    units = [(ctx, e, rows.get(int(e["episode_index"]))) for e in eps]
    if workers > 1 and len(units) > 1:  # forkserver: forking a process that already runs threads can hang
        with ProcessPoolExecutor(min(workers, len(units)), mp_context=get_context("forkserver")) as pool:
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
    if rep.sampled:
        rep.skip("stats.match", "needs every episode (run without --sample)")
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
    return rep


def validate(
    paths: list[Path], sample: int | None = None, workers: int | None = None, seed: int = 0
) -> Report:
    workers = workers or min(os.cpu_count() or 1, 8)
    total = Report()
    for p in paths:
        r = validate_dataset(Path(p), sample, workers, seed)
        total.datasets += r.datasets
        total.sampled |= r.sampled
        total.merge(r)
    return total
