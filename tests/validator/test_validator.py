"""The validator: passes every dataset `convert` writes, catches every planted defect with the check aimed
at it (and nothing unexpected), reports in JSON and JUnit, exits 0/1/2, and never imports the engine."""

import ast
import json
import shutil
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest
from mutants import MUTANTS

from validator.core import validate
from validator.report import CHECKS

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

REPO = Path(__file__).resolve().parents[2]


def _convert(contract: Path, out: Path, *args: str) -> Path:
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(contract),
            "-o",
            str(out),
            "--workers",
            "2",
            *args,
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def bases(synth_dataset, tmp_path_factory, request):
    """name -> (dataset, what it has). Real fixtures join when ../shared/data is present."""
    synth = {"video", "rotation", "urdf", "gripper", "episodes2", "synthetic", "joints", "encoded"}
    # the default packing (every episode in one file per kind) and one episode per file
    one_each = _convert(
        synth_dataset.parent / "src" / "contract.yaml",
        tmp_path_factory.mktemp("validator_unpacked") / "ds",
        *("--data-file-mb", "0", "--video-file-mb", "0"),
    )
    out = {"synthetic": (synth_dataset, synth | {"packed"}), "unpacked": (one_each, synth | {"unpacked"})}
    from conftest import SHARED_DATA

    if SHARED_DATA.is_dir():
        root = tmp_path_factory.mktemp("validator_real")
        out["g1"] = (
            _convert(REPO / "contracts/unitree_g1_inspire_v21.yaml", root / "g1"),
            {"video", "episodes2", "packed", "joints"},
        )
        out["panda"] = (
            _convert(REPO / "contracts/robosuite_lift_panda.yaml", root / "panda"),
            {"rotation", "urdf", "gripper", "packed"},
        )
    return out


def test_clean_datasets_pass_without_a_single_failure(bases):
    for name, (ds, _) in bases.items():
        rep = validate([ds], workers=2)
        assert rep.ok, (name, [f.line() for f in rep.failures])
        assert rep.episodes_checked >= 1


def test_empty_and_real_datasets_pass(shared_data, tmp_path):
    """SO-101's state never moves, so every episode is rejected: the empty dataset it gives (only with
    --allow-empty) is well-formed, and valid only when an empty one is allowed."""
    ds = _convert(REPO / "contracts/husky_base_odometry.yaml", tmp_path / "husky")
    rep = validate([ds], workers=1)
    assert rep.ok, [f.line() for f in rep.failures]
    ds = _convert(REPO / "contracts/so101_follower_v30.yaml", tmp_path / "so101", "--allow-empty")
    rep = validate([ds], workers=1)
    assert rep.failed_checks() == ["dataset.empty"], [f.line() for f in rep.failures]
    assert validate([ds], workers=1, allow_empty=True).ok


CASES = [(m, base) for m in MUTANTS for base in ("synthetic", "unpacked", "g1", "panda")]


@pytest.mark.parametrize("mutant,base", CASES, ids=[f"{b}-{m.name}" for m, b in CASES])
def test_mutant_is_caught_by_its_check(bases, tmp_path, mutant, base, record_property):
    if base not in bases:
        pytest.skip("real fixtures absent (../shared/data)")
    src, has = bases[base]
    if not set(mutant.needs) <= has:
        pytest.skip(f"{base} has no {', '.join(sorted(set(mutant.needs) - has))}")
    ds = tmp_path / "ds"
    shutil.copytree(src, ds)
    mutant.plant(ds)
    rep = validate([ds], workers=1)
    failed = set(rep.failed_checks())
    # a row of the summary table (conftest.py), carried in the report
    record_property(
        "detection", json.dumps([base, mutant.name, mutant.expect, ", ".join(sorted(failed)) or "NOT CAUGHT"])
    )
    assert mutant.expect in failed, [f.line() for f in rep.failures]
    assert failed <= {mutant.expect, *mutant.also}, [f.line() for f in rep.failures]
    f = next(f for f in rep.failures if f.check == mutant.expect)
    assert f.expected and f.actual and f.where and "\n" not in f.line()


def test_at_least_twenty_defect_kinds():
    assert len({m.name for m in MUTANTS}) >= 20 and len({m.expect for m in MUTANTS}) >= 20


def test_cli_reports_and_exit_codes(synth_dataset, tmp_path):
    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "validator.cli", *map(str, args)], capture_output=True, text=True
        )

    r = run(synth_dataset, "--json", tmp_path / "r.json", "--junit", tmp_path / "j.xml", "--workers", "2")
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["ok"] and set(rep["checks"]) == set(CHECKS) and rep["episodes_checked"] == 5
    suite = ET.parse(tmp_path / "j.xml").getroot()
    assert suite.tag == "testsuite" and suite.get("failures") == "0" and len(suite) == len(CHECKS)
    bad = tmp_path / "bad"
    shutil.copytree(synth_dataset, bad)
    (bad / "meta/stats.json").write_text(json.dumps({"action": {"count": [1]}}))
    r = run(bad, "--json", tmp_path / "b.json", "--junit", tmp_path / "b.xml")
    assert r.returncode == 1
    assert "FAIL stats.match" in r.stdout
    rep = json.loads((tmp_path / "b.json").read_text())
    assert not rep["ok"] and rep["checks"]["stats.match"]["status"] == "failed"
    case = next(c for c in ET.parse(tmp_path / "b.xml").getroot() if c.get("name") == "stats.match")
    assert case.find("failure") is not None and "stats.json" in case.find("failure").text
    assert run(tmp_path / "nope").returncode == 2
    assert run().returncode == 2
    r = run(synth_dataset, "--sample", "2")
    assert r.returncode == 0 and "needs every episode" in r.stdout


def test_sample_checks_only_that_many_episodes(synth_dataset):
    rep = validate([synth_dataset], sample=2, workers=1, seed=3)
    assert rep.ok and rep.episodes_checked == 2 and rep.sampled
    # stats.json needs every episode; the sampled episodes' own statistics are checked
    assert rep.tallies["stats.match"].skipped and rep.tallies["stats.match"].checked > 0
    assert any("meta/stats.json not compared" in n for n in rep.notes)


def test_validator_imports_nothing_of_ours_even_dynamically():
    ours = {"dataengine", "adapters", "model"}
    for f in sorted((REPO / "validator").rglob("*.py")):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert not {a.name.split(".")[0] for a in node.names} & ours, f
            elif isinstance(node, ast.ImportFrom) and node.module:
                assert node.level or node.module.split(".")[0] not in ours, f
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert node.value.split(".")[0] not in ours, (f, node.value)  # import_module("dataengine")


def _verdict(rep: dict) -> tuple:
    """What must agree between a sharded and an unsharded run: the verdict, every check's counts, and the
    failures (as a multiset: their order follows the shards)."""
    checks = {c: (t["checked"], t["failed"], t["status"]) for c, t in rep["checks"].items()}
    fails = sorted(json.dumps(f, sort_keys=True) for f in rep["failures"])
    return rep["ok"], checks, fails, rep["episodes_checked"]


@pytest.mark.parametrize("defect", [None, "stale stats.json", "nan in an unmasked slot"])
def test_sharded_validation_merges_to_the_unsharded_verdict_exactly(synth_dataset, tmp_path, defect):
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    if defect:
        next(m for m in MUTANTS if m.name == defect).plant(ds)

    def run(*args):
        return subprocess.run(
            [sys.executable, "-m", "validator.cli", *map(str, args)], capture_output=True, text=True
        )

    r = run(ds, "--json", tmp_path / "full.json", "--workers", "1")
    assert r.returncode == (1 if defect else 0), r.stdout[-2000:]
    want = _verdict(json.loads((tmp_path / "full.json").read_text()))
    for n in (1, 3, 7):
        parts = []
        for i in range(n):
            p = tmp_path / f"n{n}_s{i}.json"
            r = run(ds, "--shard", f"{i}/{n}", "--json", p, "--workers", "1")
            assert r.returncode in (0, 1) and "Traceback" not in r.stderr, r.stderr
            parts.append(p)
        r = run("merge", *parts, "--json", tmp_path / f"merged{n}.json")
        assert r.returncode == (1 if defect else 0), r.stdout[-2000:] + r.stderr
        got = _verdict(json.loads((tmp_path / f"merged{n}.json").read_text()))
        assert got == want, (n, got[0], want[0])
    r = run("merge", *parts[:-1])  # a shard missing is refused, not a smaller verdict
    assert r.returncode == 2 and "every shard 0..6 exactly once" in r.stderr


def test_the_shard_workflow_is_valid_yaml_with_a_matrix_and_a_merge():
    import yaml

    doc = yaml.safe_load((REPO / "docs/ci/validate-shards.yml").read_text())
    shard, merge = doc["jobs"]["shard"], doc["jobs"]["merge"]
    n = len(shard["strategy"]["matrix"]["shard"])
    run = " ".join(s.get("run", "") for s in shard["steps"])
    assert f"--shard ${{{{ matrix.shard }}}}/{n}" in run and "--json" in run
    assert merge["needs"] == "shard" and any(
        "dataengine-validate merge" in s.get("run", "") for s in merge["steps"]
    )
