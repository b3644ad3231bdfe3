"""Pass 2 (`dataengine write`): the retained segments as a LeRobot-v3 dataset with packed files.

Three steps, each resumable (see `corpus.resume`):
1. **Stage.** Each retained episode is one work unit on the executor: its rows and videos go to
   `staging/episodes/<uid>/`, then its done record. Episodes are independent, so any worker count or order
   gives the same staged bytes.
2. **Pack.** Staged episodes are concatenated in episode order into `data/` files of at most
   `data_mb` and `videos/<key>/` files of at most `video_mb` per view (stream copy). Each packed file is a
   work unit with its own pack record.
3. **Finish.** Metadata from the packed files (info.json, meta/episodes, stats, the manifest's outputs),
   then `meta/final.json`, then the staging area and any file the dataset no longer lists are removed.

A finished dataset's file count grows with its hours, not its episodes. A rerun of a finished dataset
verifies its files against `meta/final.json` and rebuilds only a damaged file (staging its episodes again).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from dataengine.base.atomic import DirectoryLock, OutputError, clean_temporaries, write_text
from dataengine.base.errors import EngineError
from dataengine.base.executors import check_shared_output, run_units, threads_per_unit
from dataengine.dataset import format as fmt
from dataengine.dataset.lerobot_meta import write_metadata, write_outputs
from dataengine.dataset.manifest import iter_manifest, read_manifest, rewrite_manifest
from dataengine.dataset.meta import DatasetMeta
from dataengine.dataset.packing import (
    PackPlan,
    PackUnit,
    layout_of,
    pack_file,
    plan_from_layout,
    plan_packing,
    staged_as,
    views_to_encode,
)
from dataengine.dataset.resume import (
    DoneRecord,
    damaged_files,
    fingerprint,
    meta_hashes,
    read_final,
    remove_orphans,
    remove_staging,
    verified_done,
    write_final,
)
from dataengine.dataset.video import probe
from dataengine.episode.pipeline import worker_imports
from dataengine.episode.sources import list_episodes
from dataengine.passes.decisions import summary
from dataengine.passes.episode_writer import EpisodeUnit, Placement, Unreadable, stage_episode
from dataengine.passes.plan import pinned_contract
from dataengine.passes.reuse import Previous, RestageUnit, file_sha, restage_episode, write_listing
from dataengine.passes.stage_keys import wanted

# the manifest columns pass 2 decides by: a full row is about 7 KB (mostly sync diagnostics), so pass 2 never
# holds one; the manifest's other columns are streamed through when it is rewritten
PASS2_COLUMNS = (
    "episode_uid",
    "source",
    "episode_key",
    "status",
    "language",
    "retained_start",
    "retained_stop",
    "source_sha256",
    "stage_keys",  # absent from a manifest planned before incremental rebuilds: then nothing is reused
)
MAX_PRESET = 13  # SVT-AV1's fastest (which 4.x runs as 11, 3.0 as 10: info.json records the effective one)


@dataclass(frozen=True)
class WriteResult:
    written: int  # episodes staged by this run from their source
    reused: int  # episodes staged by this run from the previous output (passes.reuse)
    skipped: int  # episodes whose files were already complete
    episodes: int
    frames: int
    files: int  # data and video files of the finished dataset
    unreadable: tuple[str, ...]  # episodes rejected in pass 2, one message each


def placements_from_manifest(
    rows: list[dict], contract_sha: str
) -> tuple[list[Placement], dict[str, int], dict[str, str]]:
    """Indices from the manifest alone (retained rows in manifest order): independent of workers and order."""
    kept = [r for r in rows if r["status"] == "retained"]
    tasks: dict[str, int] = {}
    placements, start = [], 0
    for i, r in enumerate(kept):
        task = r["language"] or ""
        tasks.setdefault(task, len(tasks))
        r["episode_index"], r["dataset_from_index"] = i, start
        p = Placement(
            uid=r["episode_uid"],
            source=r["source"],
            episode_key=r["episode_key"],
            episode_index=i,
            from_index=start,
            task_index=tasks[task],
            retained=(r["retained_start"], r["retained_stop"]),
            contract_sha256=contract_sha,
        )
        placements.append(p)
        start += p.length
    tasks_of = {r["episode_uid"]: r["language"] or "" for r in kept}
    return placements, tasks, tasks_of


def write(
    out: Path,
    executor: str = "local",
    workers: int | None = None,
    on_episode=None,
    data_mb: float | None = None,
    video_mb: float | None = None,
    video_preset: int | None = None,
) -> WriteResult:
    """`data_mb`/`video_mb`: the packed files' size limits; by default the ones this dataset was packed
    with (meta/final.json), else LeRobot's 100 and 500. 0 gives one file per episode. `video_preset`: the
    SVT-AV1 preset of our encodes (copies are not encoded); by default the one it was written with, else
    the format's 10. Another preset than the staged episodes' stages them again."""
    out = Path(out)
    final = read_final(out) or {}
    packed_with = final.get("sizes") or [fmt.DATA_FILE_MB, fmt.VIDEO_FILE_MB]
    preset = str(final.get("preset", fmt.VIDEO["preset"]) if video_preset is None else video_preset)
    if not preset.isdigit() or not 0 <= int(preset) <= MAX_PRESET:
        raise EngineError(
            f"video preset {preset!r}: SVT-AV1 presets run 0 (slowest) to {MAX_PRESET} (fastest)"
        )
    data_mb = float(packed_with[0] if data_mb is None else data_mb)
    video_mb = float(packed_with[1] if video_mb is None else video_mb)
    if data_mb < 0 or video_mb < 0:
        raise EngineError(f"file sizes must be >= 0 MB (got data {data_mb}, video {video_mb})")
    try:
        plan_info = json.loads((out / fmt.PLAN).read_text())
        rows = read_manifest(out / fmt.MANIFEST, _present(out / fmt.MANIFEST, PASS2_COLUMNS))
    except (OSError, ValueError, EngineError):
        raise OutputError(f"{out}: no plan here (run `dataengine plan` first)") from None
    with DirectoryLock(out):
        clean_temporaries(out)
        check_shared_output(out, executor, workers)
        return _write(out, plan_info, rows, executor, workers, on_episode, (data_mb, video_mb), preset)


def _present(path: Path, columns: tuple[str, ...]) -> tuple[str, ...]:
    import pyarrow.parquet as pq

    names = set(pq.read_schema(path).names)
    return tuple(c for c in columns if c in names)


class _Stager:
    """Stages episodes for one run of pass 2, remembering what is staged and verified, which episodes this
    run staged itself, and which sources changed since pass 1. Called with placements (and the video keys
    to encode per uid, or None: any staging that verifies will do); returns the episodes that failed."""

    def __init__(
        self, out: Path, plan_info: dict, rows: list[dict], lc, executor, workers, on_episode, preset
    ):
        self.out, self.plan_info, self.lc, self.preset = out, plan_info, lc, preset
        self.executor, self.workers, self.on_episode = executor, workers, on_episode
        self.staged: dict[str, object] = {}  # uid -> DoneRecord
        self.fresh: set[str] = set()  # uids staged by this run
        self.refs = None  # listed only when an episode has to be staged
        self.pinned = {r["episode_uid"]: r.get("source_sha256") for r in rows}
        self.keys = {r["episode_uid"]: r.get("stage_keys") for r in rows if r.get("stage_keys")}
        self.previous: Previous | None = None  # the output this run replaces (set by _write)
        self.reused: set[str] = set()  # uids this run staged from the previous output
        self.changed: dict[str, str | None] = {}  # source -> why it is not pass 1's file (None: unchanged)
        self.hash_cache: dict | None = None  # the plan's source hashes (path -> size, mtime, sha256)

    def __call__(
        self, placements: list[Placement], encode: dict[str, set[str]] | None = None
    ) -> list[Unreadable]:
        todo, failed = [], []
        for p in placements:
            if self._reuse(p, encode):
                continue
            why = self._source_changed(p)
            if why is not None:  # only this source's episodes; the others are written
                failed.append(
                    Unreadable(p, f"{p.source}: episode {p.episode_key}: {why}", "t0_source_changed")
                )
                continue
            todo.append(p)
        todo, cut = self._from_previous(todo, encode)
        failed += self._run([(self._ref(p), p) for p in todo], encode, cut)
        return failed

    def _from_previous(self, todo: list[Placement], encode) -> tuple[list[Placement], list]:
        """(the placements to stage from their source, the RestageUnits of those the previous output has
        with every key the plan asks for, in the form `encode` asks for, in files that verify)."""
        if self.previous is None or not todo:
            return todo, []
        fps = self.lc.contract.source.control_hz
        hits = {}
        for p in todo:
            old = self.previous.match(wanted(self.keys.get(p.uid), self.pinned.get(p.uid)), p.length)
            if old is not None and all(self._form_ok(p, v, encode) for v in old.views):
                hits[p.uid] = old
        need = self.previous.unverified(r for old in hits.values() for r in self.previous.files_of(old))
        paths = [(str(self.out / r),) for r in need]
        for rel, sha in zip(need, run_units(file_sha, paths, self.executor, self.workers), strict=True):
            self.previous.record(rel, sha)
        cut = [
            RestageUnit(str(self.out), p, hits[p.uid], json.loads(self.keys[p.uid]), fps)
            for p in todo
            if p.uid in hits and self.previous.intact(hits[p.uid])
        ]
        taken = {u.placement.uid for u in cut}
        return [p for p in todo if p.uid not in taken], cut

    def _form_ok(self, p: Placement, view: tuple, encode) -> bool:
        """An old view is what staging would give now: a copy exactly where staging would copy (`staged_as`),
        an encode at this run's preset."""
        key, _, _, _, copied, copyable, preset = view
        if encode is not None and copied != (copyable is not None and key not in encode.get(p.uid, set())):
            return False
        return bool(copied) or (preset or fmt.VIDEO["preset"]) == self.preset

    def _reuse(self, p: Placement, encode: dict[str, set[str]] | None) -> bool:
        """Whether the episode is already staged, verified, and with the videos `encode` asks for."""
        rec = self.staged.get(p.uid)
        if rec is None or list(rec.placement) != list(DoneRecord.key_of(p)):  # renumbered: not this one
            rec = verified_done(self.out, p)
        if (
            rec is not None
            and (encode is None or staged_as(rec, encode.get(p.uid, set())))
            and self._same_preset(rec)
        ):
            self.staged[p.uid] = rec
            return True
        return False

    def _same_preset(self, rec) -> bool:
        """Its encodes ran at this write's preset (a part staged before presets were options: the default)."""
        return all(
            x.copied or (x.preset or fmt.VIDEO["preset"]) == self.preset for x in rec.parts if x.key != "data"
        )

    def _source_changed(self, p: Placement) -> str | None:
        if p.source not in self.changed:
            if self.hash_cache is None:  # read once: per source, it would be quadratic in the sources
                from dataengine.passes.provenance import cache_path, read_cache

                self.hash_cache = read_cache(cache_path(self.lc.path))
            self.changed[p.source] = source_change(
                Path(p.source), self.pinned.get(p.uid), self.hash_cache, self.executor, self.workers
            )
        return self.changed[p.source]

    def _ref(self, p: Placement):
        if self.refs is None:
            sources = [Path(s) for s in self.plan_info["sources"]] or None
            self.refs = {(str(r.source), r.episode_id): r for r in list_episodes(self.lc, sources).refs}
        ref = self.refs.get((p.source, p.episode_key))
        if ref is None:
            raise OutputError(f"{p.source}: episode {p.episode_key} is no longer in the sources")
        return ref

    def _run(self, todo: list, encode: dict[str, set[str]] | None, cut: list = ()) -> list[Unreadable]:
        """Stage the episodes on the executor, those of `cut` from the previous output (any the old files
        turn out not to hold, from their source after all); the ones that fail to read."""
        threads = threads_per_unit(self.executor, self.workers, len(todo) + len(cut))
        contract_path = self.plan_info["contract_path"]
        units = [
            (
                EpisodeUnit(
                    str(self.out),
                    contract_path,
                    ref,
                    p,
                    threads,
                    tuple(sorted((encode or {}).get(p.uid, ()))),
                    self.preset,
                ),
            )
            for ref, p in todo
        ]
        failed, missed = [], []
        preload = worker_imports(self.lc, with_images=True)
        # the cuts first (reads and a remux each), then the episodes staged from their source
        for result, unit in zip(
            run_units(restage_episode, [(u,) for u in cut], self.executor, self.workers), cut, strict=True
        ):
            if result is None:  # the old files do not hold what the listing says
                missed.append(unit.placement)
            else:
                self._staged(result, reused=True)
        for result in run_units(stage_episode, units, self.executor, self.workers, preload):
            if isinstance(result, Unreadable):
                failed.append(result)
            else:
                self._staged(result, reused=False)
        if missed:
            failed += self._run([(self._ref(p), p) for p in missed], encode)
        return failed

    def _staged(self, result, reused: bool) -> None:
        uid = result.placement.uid
        self.staged[uid] = result.record
        if self.on_episode and uid not in self.fresh:  # a renumbered rewrite is not progress
            self.on_episode(result.placement)
        self.fresh.add(uid)
        if reused:
            self.reused.add(uid)
        else:
            self.reused.discard(uid)


def _write(out, plan_info, rows, executor, workers, on_episode, sizes, preset) -> WriteResult:
    contract_sha = plan_info["contract_sha256"]
    lc = pinned_contract(plan_info["contract_path"], contract_sha)
    stage = _Stager(out, plan_info, rows, lc, executor, workers, on_episode, preset)
    unreadable: list[str] = []
    placements, tasks, tasks_of = placements_from_manifest(rows, contract_sha)
    final = read_final(out)
    finished = final is not None and final.get("fingerprint") == fingerprint(placements, *sizes, preset)
    bad = damaged_files(out, final.get("files") or {}) if finished else set()
    plan = _repair(out, bad, placements, stage.staged, stage) if finished else None
    if plan is None:
        finished = False
        stage.previous = Previous.keep(out, final)  # before its final record goes: what it can lend
        (out / fmt.FINAL).unlink(missing_ok=True)
        placements, tasks, tasks_of = _stage_all(
            out, rows, contract_sha, (placements, tasks, tasks_of), stage, unreadable
        )
        records = [stage.staged[p.uid] for p in placements]
        plan = plan_packing(out, records, [p.length for p in placements], *sizes)
    known = {r: h for r, h in (final or {}).get("files", {}).items() if r not in bad} if finished else {}
    shas = _pack(out, plan, lc.contract.source.control_hz, known, executor, workers)
    copied = _copied_files(plan, stage.staged, known, set((final or {}).get("copied", ())))
    meta_intact = finished and bool(final.get("meta")) and not damaged_files(out, final["meta"])
    if meta_intact and not stage.fresh:
        write_outputs(out, placements, plan, shas)  # only the manifest can be stale (planned again)
    else:
        write_metadata(
            out, lc, placements, plan, shas, tasks, tasks_of, sizes, executor, workers, copied, preset
        )
    if not finished:  # every episode is staged now: the listing a later re-plan reuses them by
        write_listing(out, placements, stage.staged, plan.slots, stage.pinned)
    write_final(out, fingerprint(placements, *sizes, preset), shas, meta_hashes(out), sizes, copied, preset)
    remove_staging(out)
    remove_orphans(out, set(shas))
    return WriteResult(
        written=len(stage.fresh - stage.reused),
        reused=len(stage.reused),
        skipped=len(placements) - len(stage.fresh),
        episodes=len(placements),
        frames=sum(p.length for p in placements),
        files=len(shas),
        unreadable=tuple(unreadable),
    )


def _stage_all(
    out: Path, rows: list[dict], contract_sha: str, listing: tuple, stage: _Stager, unreadable: list[str]
):
    """Every retained episode staged, once unless a source fails to read in pass 2: then it is rejected in
    the manifest and the rest staged again, renumbered without it. (placements, tasks, tasks_of) of the
    episodes that made it, starting from `listing`; the messages of the rejected ones go to `unreadable`."""
    placements, tasks, tasks_of = listing
    encode = None
    while True:
        failed = stage(placements, encode)
        if not failed:
            # then once more for the views whose episodes would mix codecs (views_to_encode)
            asked, encode = encode, views_to_encode([stage.staged[p.uid] for p in placements])
            if all(staged_as(stage.staged[p.uid], encode.get(p.uid, set())) for p in placements):
                return placements, tasks, tasks_of
            if encode == asked:  # staging just ran with these: it cannot disagree with them
                raise OutputError(f"{out}: staged videos disagree with the codec chosen for their view")
            continue
        row_of = {r["episode_uid"]: r for r in rows}
        for f in failed:
            row_of[f.placement.uid]["status"] = "rejected"  # left out of the placements from here on
            unreadable.append(f.message)
        _record_rejections(out, {f.placement.uid: f for f in failed})  # before the rewrite
        placements, tasks, tasks_of = placements_from_manifest(rows, contract_sha)


def _repair(out: Path, bad: set[str], placements: list[Placement], staged: dict, stage) -> PackPlan | None:
    """A dataset finished for this very plan: its packing stands. Files that no longer verify are rebuilt
    from their members, staged again from the sources (or found in staging when a kill interrupted).
    None when its metadata cannot say where the episodes are: then it is written as a new one."""
    try:
        layout = layout_of(DatasetMeta(out))
    except (EngineError, KeyError, ValueError, IndexError):
        return None
    uid_of = {p.episode_index: p.uid for p in placements}
    if sorted(uid_of) != [e[0] for e in layout]:
        return None
    if bad:
        plan = plan_from_layout(layout, uid_of, {})
        need = {m.uid for f in plan.files if f.rel in bad for m in f.members}
        again = [p for p in placements if p.uid in need]
        failed = stage(again)
        if not failed:  # the codec each view has stands: decided as the first run did (views_to_encode)
            known: dict[str, set[str]] = {}
            for f in plan.files:
                if f.key != "data" and f.rel not in bad:
                    known.setdefault(f.key, set()).add(probe(out / f.rel).codec)
            encode = views_to_encode([staged[p.uid] for p in again], known)
            failed = stage(again, encode)
        if failed:
            raise OutputError(f"{failed[0].message}; the finished dataset needs it to rebuild: plan again")
    return plan_from_layout(layout, uid_of, staged)


def _copied_files(plan: PackPlan, staged: dict, known: dict[str, str], copied_before: set[str]) -> set[str]:
    """The packed video files that hold a source's packets (a stream copy) rather than our encode: from
    their staged parts, or for a finished dataset's files kept as they are, from its final record."""
    out = set()
    for f in plan.files:
        if f.key == "data":
            continue
        if f.rel in known:
            if f.rel in copied_before:
                out.add(f.rel)
        elif all(staged[m.uid].part(f.key).copied for m in f.members):
            out.add(f.rel)
    return out


def _pack(out: Path, plan: PackPlan, fps: float, known: dict[str, str], executor, workers) -> dict[str, str]:
    """Every packed file's sha256: `known` ones (verified files of a finished dataset whose members are not
    staged) as they are, the rest packed on the executor."""
    shas, units = {}, []
    for f in plan.files:
        if f.rel in known:
            shas[f.rel] = known[f.rel]
        elif all(m.staged for m in f.members):
            units.append((PackUnit(str(out), f, fps),))
        else:
            raise OutputError(f"{out / f.rel}: cannot be rebuilt: not every episode of it is staged")
    for packed in run_units(pack_file, units, executor, workers):
        shas[packed.rel] = packed.sha256
    return {f.rel: shas[f.rel] for f in plan.files}


def source_change(source: Path, pinned: str | None, cache: dict, executor: str, workers) -> str | None:
    """Why a source is not the file pass 1 decided on, or None. Its files are hashed through the plan's
    `cache` (by size and mtime), so an unchanged source costs a stat per file; a file that is gone says so."""
    from dataengine.passes.provenance import files_of, hash_files, source_sha256

    if pinned is None:  # planned before sources were hashed
        return None
    if not source.exists():
        return f"{source} is gone since pass 1"
    hashes = hash_files(files_of(source), cache, executor, workers)
    now = source_sha256(source, {h.path: h for h in hashes})
    if now != pinned:
        return f"the source changed since pass 1 (sha256 {pinned[:12]}... -> {now[:12]}...)"
    return None


def _record_rejections(out: Path, rejected: dict[str, Unreadable]) -> None:
    """The episodes pass 2 could not read, rejected in the manifest (streamed) and in the plan summary."""

    def reject(r: dict) -> None:
        f = rejected.get(r["episode_uid"])
        if f is not None:
            _reject_in_pass2(r, f.message, f.code)

    rewrite_manifest(out / fmt.MANIFEST, reject)
    _update_plan_summary(out)


def _update_plan_summary(out: Path) -> None:
    try:
        old = json.loads((out / fmt.PLAN_SUMMARY).read_text())
    except (OSError, ValueError):
        old = {}
    new = summary(iter_manifest(out / fmt.MANIFEST))
    new.update({k: old[k] for k in ("problems", "contract") if k in old})
    write_text(out / fmt.PLAN_SUMMARY, json.dumps(new, indent=2) + "\n")


def _reject_in_pass2(row: dict, message: str, code: str = "t0_unreadable") -> None:
    findings = json.loads(row.get("findings") or "[]")
    again = (
        "plan again to decide it on the new file"
        if code == "t0_source_changed"
        else ("once the source is repaired, plan again to retry it")
    )
    findings.append({"tier": 0, "code": code, "message": f"{message} (found in pass 2; {again})"})
    row.update(
        status="rejected",
        reason=code,
        tier=0,
        findings=json.dumps(findings),
        retained_start=None,
        retained_stop=None,
        episode_index=None,
        dataset_from_index=None,
        outputs=None,
    )
