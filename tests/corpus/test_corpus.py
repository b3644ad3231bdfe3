"""`dataengine corpus build`: a corpus file of several profiles becomes validated, packed datasets, one
mixture, one report and one corpus manifest; a failing profile does not stop the others; reruns skip what
is done, rebuild what is stale, and resume after kill -9 to the same bytes."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest

from dataengine.synth import SynthConfig, tree_digest, write_synthetic

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    for name, fmt in (("a", "ros2-mcap"), ("b", "hdf5")):
        write_synthetic(
            root / name, SynthConfig(fmt=fmt, episodes=4, seed=1, duration_s=6.0, width=64, height=48)
        )
    return root


def _corpus(root: Path, out: str, extra: str = "") -> Path:
    f = root / f"{out}.yaml"
    f.write_text(
        f"name: mini\noutput: {out}\nprofiles:\n  - contract: a/contract.yaml\n  - contract: b/contract.yaml\n"
        f"{extra}mixture: {{alpha: 0.4, cap: 0.6}}\nexecutor: {{kind: local, workers: 2}}\n"
    )
    return f


@pytest.fixture(scope="module")
def built(sources):
    f = _corpus(sources, "out")
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 0, r.stdout + r.stderr
    return sources / "out"


def test_build_gives_validated_profiles_a_mixture_a_report_and_one_manifest(built):
    state = json.loads((built / "corpus.json").read_text())["profiles"]
    assert {k: v["status"] for k, v in state.items()} == {"synth_ros2_mcap": "done", "synth_hdf5": "done"}
    for name in state:
        rep = json.loads((built / "validation" / f"{name}.json").read_text())
        assert rep["ok"] and rep["episodes_checked"] == state[name]["retained"]
        assert len(list((built / name / "data").rglob("*.parquet"))) == 1  # packed
        card = (built / name / "README.md").read_text()  # the dataset card carries the verdict
        assert "## Validation" in card and "**valid**" in card
        assert f"{rep['episodes_checked']} episodes checked" in card
    mix = json.loads((built / "mixture.json").read_text())
    assert {q["profile"] for q in mix["profiles"]} == set(state)
    page = (built / "report" / "index.html").read_text()
    validation = page.split("<h2>Validation</h2>")[1]  # each profile's own verdict, not "none given"
    assert "no validator report given" not in validation
    for name in state:
        assert f"<td>{name}</td><td>valid</td><td>{state[name]['retained']}</td>" in validation, name
    t = pq.read_table(built / "manifest.parquet")
    assert t.num_rows == sum(v["episodes"] for v in state.values())
    assert {
        "profile",
        "embodiment",
        "episode_uid",
        "status",
        "reason",
        "tier",
        "retained_hours",
        "dataset",
    } <= set(t.column_names)
    # the README's pyarrow query: retained hours per embodiment and reason
    kept = t.filter(pc.equal(t["status"], "retained"))
    by = kept.group_by(["embodiment"]).aggregate([("retained_hours", "sum")]).to_pylist()
    assert by[0]["retained_hours_sum"] == pytest.approx(sum(v["hours"] for v in state.values()))
    # a training job reads the corpus directory directly
    from dataengine.readers.loader import make_dataloader

    batch = next(iter(make_dataloader(built, batch_size=2, num_workers=0, limit=2, image_size=32)))
    assert batch["state"].shape == (2, 80)


def test_a_rerun_skips_done_profiles_and_status_sees_a_changed_source(sources, built, tmp_path):
    before = {n: tree_digest(built / n) for n in ("synth_ros2_mcap", "synth_hdf5")}
    r = _cli("corpus", "build", str(sources / "out.yaml"))
    assert r.returncode == 0 and r.stdout.count("done") == 2, r.stdout
    assert {n: tree_digest(built / n) for n in before} == before
    r = _cli("corpus", "status", str(sources / "out.yaml"))
    assert r.returncode == 0 and r.stdout.count(" done ") == 2, r.stdout
    src = sorted((sources / "b" / "source").iterdir())[0]
    original = src.read_bytes()
    os.utime(src, ns=(src.stat().st_atime_ns, src.stat().st_mtime_ns + 10**9))
    r = _cli("corpus", "status", str(sources / "out.yaml"))  # touched, not changed: its sha256 is the same
    assert r.stdout.count(" done ") == 2 and "stale" not in r.stdout, r.stdout
    try:
        src.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))
        r = _cli("corpus", "status", str(sources / "out.yaml"))
        line = next(x for x in r.stdout.splitlines() if "synth_hdf5" in x)
        assert "stale" in line and "1 source file changed" in r.stdout and src.name in r.stdout, r.stdout
        assert "synth_ros2_mcap" in r.stdout and r.stdout.count(" done ") == 1, r.stdout
    finally:
        src.write_bytes(original)
    r = _cli("corpus", "status", str(sources / "out.yaml"))
    assert r.stdout.count(" done ") == 2, r.stdout


def test_the_corpus_video_preset_rebuilds_the_profiles_at_that_preset(sources, built, tmp_path):
    """`video: {preset: N}`: status says a profile written at another preset is stale, a build writes
    it again, and its info.json records the preset SVT-AV1 ran."""
    from dataengine.dataset.encoder_facts import svt_facts

    shutil.copytree(built, sources / "p11")
    f = _corpus(sources, "p11", "video: {preset: 11}\n")
    r = _cli("corpus", "status", str(f))
    assert r.stdout.count("stale") == 2 and "written at video preset 10, the corpus asks for 11" in r.stdout
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 0 and "up to date" not in r.stdout, r.stdout + r.stderr
    for name in ("synth_ros2_mcap", "synth_hdf5"):
        info = json.loads((sources / "p11" / name / "meta/info.json").read_text())
        views = [v["info"] for v in info["features"].values() if v["dtype"] == "video"]
        assert views and all(v["video.preset"] == svt_facts("11")["video.preset"] for v in views), views
    assert _cli("corpus", "status", str(f)).stdout.count(" done ") == 2


def test_a_failing_profile_is_reported_and_the_others_go_on(sources, tmp_path):
    bad = sources / "a" / "broken.yaml"  # beside its URDF
    bad.write_text((sources / "a" / "contract.yaml").read_text().replace("unit: deg", "unit: degs", 1))
    f = _corpus(sources, "with_bad", "  - contract: a/broken.yaml\n")
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    state = json.loads((sources / "with_bad" / "corpus.json").read_text())["profiles"]
    assert state["broken"]["status"] == "failed" and "degs" in state["broken"]["error"]
    assert state["synth_ros2_mcap"]["status"] == state["synth_hdf5"]["status"] == "done"
    assert (sources / "with_bad" / "mixture.json").is_file()


def test_profiles_one_at_a_time_give_the_bytes_of_profiles_built_together(sources, built):
    """`executor.profiles_at_once: 1` (one after another, each step on its own pool) and the default (both
    profiles at once on one shared pool, as `built` was): the same datasets and corpus manifest."""
    f = _corpus(sources, "sequential").read_text().replace("workers: 2}", "workers: 2, profiles_at_once: 1}")
    (sources / "sequential.yaml").write_text(f)
    r = _cli("corpus", "build", str(sources / "sequential.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("synth_ros2_mcap", "synth_hdf5"):
        assert tree_digest(sources / "sequential" / name) == tree_digest(built / name), _differing(
            sources / "sequential" / name, built / name
        )
    a, b = (pq.read_table(d / "manifest.parquet").drop(["dataset"]) for d in (built, sources / "sequential"))
    assert a.equals(b)
    shutil.rmtree(sources / "sequential")


def test_kill_9_during_a_build_then_resume_gives_the_same_datasets(sources, built):
    f = _corpus(sources, "killed")
    proc = subprocess.Popen(
        [sys.executable, "-m", "dataengine.cli", "corpus", "build", str(f)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    staged = sources / "killed" / "synth_hdf5" / "staging" / "done"  # the second profile, mid-write
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not (staged.is_dir() and any(staged.iterdir())):
        time.sleep(0.02)
    import psutil

    workers = []
    if proc.poll() is None:
        workers = psutil.Process(proc.pid).children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    # the pool workers die with their driver: no orphan holds memory or the sources
    gone, alive = psutil.wait_procs(workers, timeout=20)
    assert not alive, [p.pid for p in alive]
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("synth_ros2_mcap", "synth_hdf5"):
        assert tree_digest(sources / "killed" / name) == tree_digest(built / name), _differing(
            sources / "killed" / name, built / name
        )
    a, b = (pq.read_table(d / "manifest.parquet").drop(["dataset"]) for d in (built, sources / "killed"))
    assert a.equals(b)
    shutil.rmtree(sources / "killed")


def _differing(a: Path, b: Path) -> list[str]:
    import hashlib

    def files(d):
        return {
            p.relative_to(d).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in d.rglob("*")
            if p.is_file()
        }

    fa, fb = files(a), files(b)
    return sorted(set(fa) ^ set(fb)) + [k for k in fa if k in fb and fa[k] != fb[k]]


def test_a_bad_corpus_file_is_one_line_per_problem(sources):
    f = sources / "typo.yaml"
    f.write_text(
        "name: x\noutput: o\nprofiles:\n  - contract: a/contract.yaml\n    sorces: [x]\nmixture: {cap: 2}\n"
    )
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "typo.yaml:5: profiles[0].sorces: unknown key 'sorces' (did you mean 'sources'?)" in r.stderr
    assert "typo.yaml:6: mixture.cap:" in r.stderr


def test_corpus_schema_file_is_current_and_the_shipped_corpus_file_loads(repo):
    from dataengine.base.paths import corpus_schema_path
    from dataengine.corpus.spec import corpus_schema_text, load_corpus

    assert corpus_schema_path().read_text() == corpus_schema_text(), "run `make schema`"
    c = load_corpus(repo / "contracts" / "corpora" / "fixtures.yaml")
    assert [p.contract for p in c.spec.profiles] == [
        "../robosuite_lift_panda.yaml",
        "../husky_base_odometry.yaml",
    ]


def test_the_two_fixture_corpus_builds(shared_data, repo, tmp_path):
    """The README's corpus of two real fixtures, built into a temporary output."""
    text = (repo / "contracts" / "corpora" / "fixtures.yaml").read_text()
    text = text.replace("../../build/corpus_fixtures", str(tmp_path / "out")).replace(
        "../", str(repo / "contracts") + "/"
    )
    f = tmp_path / "fixtures.yaml"
    f.write_text(text)
    r = _cli("corpus", "build", str(f))
    assert r.returncode == 0, r.stdout + r.stderr
    t = pq.read_table(tmp_path / "out" / "manifest.parquet")
    assert sorted(set(t.column("embodiment").to_pylist())) == ["husky_base", "panda_robosuite"]
    assert json.loads((tmp_path / "out" / "mixture.json").read_text())["profiles"]
