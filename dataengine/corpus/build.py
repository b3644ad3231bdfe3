"""`dataengine corpus build`: every profile of a corpus file planned, written (packed), validated by the
independent validator, then one mixture, one report and one corpus manifest over them.

Resumable as a whole: each step resumes on its own (plan is cheap and rewrites the same manifest; write
resumes per episode and per packed file) and a profile whose inputs are unchanged since it was built and
validated is skipped. Profiles are independent: one that fails is recorded with its error and the others
go on. `OUTPUT/corpus.json` holds each profile's state; `corpus status` compares it with the inputs now.

    OUTPUT/<profile>/            a converted dataset per profile (LeRobot v3, packed)
    OUTPUT/validation/<profile>.json
    OUTPUT/manifest.parquet      every source episode of every profile: what a training job consumes
    OUTPUT/mixture.json          CapNorm over the valid profiles with frames
    OUTPUT/report/index.html
    OUTPUT/corpus.json
"""

from __future__ import annotations

import json
import threading
from dataclasses import asdict, dataclass, field
from pathlib import Path

from dataengine.base.atomic import write_text
from dataengine.base.errors import EngineError
from dataengine.corpus.inputs import changes, profile_inputs, read_record, write_record
from dataengine.corpus.spec import LoadedCorpus, ProfileSpec
from dataengine.dataset import format as fmt

STATE = "corpus.json"
_ONE_VALIDATION = threading.Lock()
MANIFEST = "manifest.parquet"


@dataclass
class ProfileState:
    name: str
    contract: str
    dataset: str
    inputs_sha256: str
    status: str  # done | failed | invalid
    error: str | None = None
    episodes: int = 0
    retained: int = 0
    frames: int = 0
    hours: float = 0.0
    contract_sha256: str = ""
    video_preset: int = 10  # the corpus's `video.preset` it was written with


@dataclass
class CorpusResult:
    profiles: list[ProfileState] = field(default_factory=list)
    mixture: str | None = None
    mixture_error: str | None = None
    ok: bool = True


def read_state(out: Path) -> dict[str, dict]:
    try:
        return json.loads((out / STATE).read_text())["profiles"]
    except (OSError, ValueError, KeyError):
        return {}


def _write_state(out: Path, corpus: LoadedCorpus, states: dict[str, ProfileState]) -> None:
    doc = {"name": corpus.spec.name, "profiles": {k: asdict(v) for k, v in sorted(states.items())}}
    write_text(out / STATE, json.dumps(doc, indent=1, sort_keys=True) + "\n")


def _profile_name(corpus: LoadedCorpus, p: ProfileSpec) -> tuple[object, str]:
    from dataengine.contract import load_contract

    lc = load_contract(corpus.contract_path(p))
    return lc, lc.contract.name


def build(corpus: LoadedCorpus, on_profile=None, on_episode=None) -> CorpusResult:
    """on_profile(name, stage, hours) as each profile advances (hours: its retained hours once known);
    on_episode(name) per episode written. Profiles to build run `executor.profiles_at_once` at a time, on
    one shared executor (executors.shared): the callbacks come from their threads."""
    import os

    spec, out = corpus.spec, corpus.output
    if spec.executor.ray_address:
        os.environ["RAY_ADDRESS"] = spec.executor.ray_address
    out.mkdir(parents=True, exist_ok=True)
    before = read_state(out)
    states: dict[str, ProfileState] = {}
    names, todo, order = [], [], []
    for p in spec.profiles:
        try:
            lc, name = _profile_name(corpus, p)
        except EngineError as e:  # a contract that does not load fails its profile, not the corpus
            name = Path(p.contract).stem
            states[name] = ProfileState(
                name, str(corpus.contract_path(p)), "", "", "failed", str(e).splitlines()[0]
            )
            order.append(name)
            continue
        if name in names:
            raise EngineError(f"{corpus.path}: profile {name!r} appears twice (each contract is one profile)")
        names.append(name)
        order.append(name)
        sources = corpus.sources(p)
        inputs = profile_inputs(lc, sources, read_record(out, name))
        write_record(out, name, inputs)  # the hashes are cached even if this build does not finish
        old = before.get(name)
        final = (out / name / fmt.FINAL).is_file()
        same = (
            old and old["inputs_sha256"] == inputs.digest and old.get("video_preset", 10) == spec.video.preset
        )
        if same and old["status"] == "done" and final:
            states[name] = ProfileState(**old)
            if on_profile:
                on_profile(name, "up to date", states[name].hours)
            continue
        todo.append((p, lc, name, inputs.digest, sources))
    kept = {k: ProfileState(**v) for k, v in before.items() if k in names}
    for name, st in _build_profiles(corpus, todo, on_profile, on_episode):
        states[name] = st
        _write_state(out, corpus, kept | states)  # as each profile ends: a kill keeps what is done
    _write_state(out, corpus, states)
    result = CorpusResult([states[k] for k in order])  # the corpus file's order, whatever ended first
    good = [Path(s.dataset) for s in result.profiles if s.status == "done" and s.frames]
    _corpus_manifest(out, [s for s in result.profiles if s.status == "done"])
    result.mixture, result.mixture_error = _mixture(out, good, spec.mixture.alpha, spec.mixture.cap)
    _report(out, good, result.mixture)
    result.ok = all(s.status == "done" for s in result.profiles) and result.mixture_error is None
    return result


def _build_profiles(corpus: LoadedCorpus, todo: list, on_profile, on_episode):
    """(name, state) of each profile to build, as each ends: up to `profiles_at_once` at a time, each in
    a thread of its own, all on one shared executor. A profile's EngineError fails that profile only;
    anything else (or Ctrl-C) cancels the others at their next unit and is raised once they have stopped."""
    from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

    from dataengine.base.executors import shared
    from dataengine.episode.pipeline import worker_imports

    if not todo:
        return
    ex = corpus.spec.executor
    at_once = min(len(todo), ex.profiles_at_once)
    if at_once == 1:  # one at a time: each step spreads over the executor on its own, as it always did
        for p, lc, name, digest, sources in todo:
            yield name, _build_profile(corpus, p, lc, name, digest, sources, on_profile, on_episode)
        return
    preload = tuple(sorted({m for _, lc, *_ in todo for m in worker_imports(lc, with_images=True)}))
    with shared(ex.kind, ex.workers, preload) as pool, ThreadPoolExecutor(at_once) as threads:
        running = {
            threads.submit(_build_profile, corpus, p, lc, name, digest, sources, on_profile, on_episode): name
            for p, lc, name, digest, sources in todo
        }
        try:
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for f in done:
                    yield running.pop(f), f.result()
        except BaseException:
            pool.cancel("cancelled: another profile of the corpus build failed")
            raise


def _build_profile(
    corpus: LoadedCorpus, p: ProfileSpec, lc, name: str, digest: str, sources, on_profile, on_episode
) -> ProfileState:
    """One profile planned, written and validated into OUTPUT/<name>; a failure is recorded in its
    state (status failed, the error's first line) so that the other profiles go on."""
    from dataengine.passes.plan import plan
    from dataengine.passes.writer import write

    spec, out = corpus.spec, corpus.output
    ex = spec.executor
    dataset = out / name
    st = ProfileState(
        name,
        str(corpus.contract_path(p)),
        str(dataset),
        digest,
        "failed",
        contract_sha256=lc.sha256,
        video_preset=spec.video.preset,
    )
    try:
        if on_profile:
            on_profile(name, "plan", 0.0)
        s = plan(corpus.contract_path(p), dataset, sources, ex.kind, ex.workers)
        if not s["retained"]:  # the decisions are in its manifest; an empty dataset is no profile
            reasons = ", ".join(f"{k} x{v}" for k, v in s["rejected_by_reason"].items())
            raise EngineError(
                f"no episode retained of {s['episodes']} ({reasons or 'no episode found'}); every "
                f"reason is in {dataset / fmt.MANIFEST}"
            )
        if s["contract_doubt"]:
            raise EngineError(s["contract_doubt"])
        if on_profile:
            on_profile(name, "write", 0.0)
        w = write(
            dataset,
            ex.kind,
            ex.workers,
            (lambda _placement: on_episode(name)) if on_episode else None,
            spec.packing.data_file_mb,
            spec.packing.video_file_mb,
            spec.video.preset,
        )
        hours = w.frames / lc.contract.source.control_hz / 3600
        if on_profile:
            on_profile(name, "validate", hours)
        report = out / "validation" / f"{name}.json"
        with _ONE_VALIDATION:  # the validator runs its own pool: one at a time, beside the shared one
            valid = _validate(dataset, report, ex.workers)
        st.status = "done" if valid else "invalid"
        st.error = None if valid else f"the validator failed it: {report}"
        st.episodes, st.retained, st.frames = s["episodes"], w.episodes, w.frames
        st.hours = hours
    except EngineError as e:
        st.error = str(e).splitlines()[0]
        if on_profile:
            on_profile(name, "failed", 0.0)
    return st


def _validate(dataset: Path, report: Path, workers: int | None) -> bool:
    """The independent validator, through its importable entry point (it imports nothing of ours)."""
    from dataengine.dataset.lerobot_meta import write_card_verdict
    from validator.core import validate

    rep = validate([dataset], workers=workers)
    write_text(report, rep.to_json())
    write_card_verdict(dataset, rep.to_dict())  # the dataset card says what the validator found
    return rep.ok


def _corpus_manifest(out: Path, states: list[ProfileState]) -> None:
    """Every profile's manifest rows (they name their profile and embodiment) with the dataset and the
    retained hours per episode: one parquet, streamed a row group at a time (never the whole corpus's rows
    in memory), published whole."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    from dataengine.base.atomic import OutputError, commit, tmp_name
    from dataengine.dataset.manifest import SCHEMA
    from dataengine.dataset.meta import DatasetMeta

    schema = SCHEMA.append(pa.field("dataset", pa.string())).append(pa.field("retained_hours", pa.float64()))
    target = out / MANIFEST
    tmp = tmp_name(target)
    try:
        with pq.ParquetWriter(tmp, schema) as w:
            for s in sorted(states, key=lambda s: s.name):
                ds = DatasetMeta(Path(s.dataset))
                for batch in pq.ParquetFile(ds.path(fmt.MANIFEST)).iter_batches(batch_size=8192):
                    t = pa.Table.from_batches([batch]).cast(SCHEMA)
                    frames = pc.subtract(t["retained_stop"], t["retained_start"]).fill_null(0)
                    t = t.append_column("dataset", pa.array([s.dataset] * t.num_rows, pa.string()))
                    t = t.append_column(
                        "retained_hours", pc.divide(pc.cast(frames, pa.float64()), ds.fps * 3600.0)
                    )
                    w.write_table(t)
        commit(tmp, target)
    except OSError as e:
        raise OutputError(f"{target}: cannot write ({e.strerror or e})") from None
    finally:
        tmp.unlink(missing_ok=True)


def _mixture(out: Path, datasets: list[Path], alpha: float, cap: float) -> tuple[str | None, str | None]:
    from dataengine.corpus.mixture import MixtureError
    from dataengine.corpus.mixture import build as build_mixture

    if not datasets:
        return None, "no valid profile with retained frames"
    try:
        doc = build_mixture(datasets, alpha, cap)
    except MixtureError as e:
        return None, str(e)
    write_text(out / "mixture.json", json.dumps(doc, indent=1) + "\n")
    return str(out / "mixture.json"), None


def _report(out: Path, datasets: list[Path], mixture: str | None) -> None:
    from dataengine.corpus.report import build as build_report

    if datasets:
        checked = [out / "validation" / f"{Path(d).name}.json" for d in datasets]
        build_report(
            datasets,
            out / "report",
            Path(mixture) if mixture else None,
            profile_validations=[f for f in checked if f.is_file()] or None,
        )


def status(corpus: LoadedCorpus) -> list[tuple[str, str, str]]:
    """(profile, state, detail) per profile: done, stale (contract or sources changed since it was built),
    running (a live writer holds its lock), failed, invalid, or not built."""
    from dataengine.base.atomic import DirectoryLock

    state = read_state(corpus.output)
    out = []
    for p in corpus.spec.profiles:
        lc, name = _profile_name(corpus, p)
        dataset = corpus.output / name
        old = state.get(name)
        record = read_record(corpus.output, name)
        lock = DirectoryLock(dataset)
        holder = lock.holder_alive() if (dataset / fmt.LOCK).is_file() else None
        if holder:
            out.append((name, "running", f"pid {holder}"))
        elif old is None:
            out.append((name, "not built", str(dataset)))
        elif old["inputs_sha256"] != (now := profile_inputs(lc, corpus.sources(p), record)).digest:
            why = changes(old.get("contract_sha256", ""), record, now)
            out.append((name, "stale", why or "its contract or sources changed since it was built"))
        elif old.get("video_preset", 10) != corpus.spec.video.preset:
            out.append((name, "stale", f"written at video preset {old.get('video_preset', 10)}, the corpus asks "
                        f"for {corpus.spec.video.preset}"))  # fmt: skip
        elif old["status"] == "done":
            out.append((name, "done", f"{old['retained']} episodes, {old['hours'] * 3600:.1f} s"))
        else:
            out.append((name, old["status"], old.get("error") or ""))
    return out
