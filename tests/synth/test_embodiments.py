"""The corpus's embodiments from their real URDFs (../shared/data/urdf): each robot's synthetic recording
converts to its ground truth, and a corpus of all of them (13 embodiments, 5 to 50 Hz, four formats)
converts, validates, mixes, loads with per-sample masks and trains the tiny model."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from dataengine.core.layout import canonical_layout

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

LAY = canonical_layout()


@pytest.fixture(autouse=True)
def _urdfs(shared_data):
    """The URDFs are in ../shared/data: the shared_data fixture skips with its reason when it is absent."""


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_list_robots_and_wrong_names():
    r = _cli("synth", "--list-robots")
    assert r.returncode == 0, r.stderr
    for name in (
        "piper",
        "yam",
        "agibot_g1",
        "fr3",
        "panda",
        "arx5",
        "rm65",
        "rm75",
        "archer_y6",
        "galaxea_r1",
        "galaxea_r1_pro",
        "unitree_g1",
        "stretch",
        "turtlebot3",
    ):
        assert name in r.stdout
    bad = _cli("synth", "build/x", "--robot", "wall-e")
    assert bad.returncode == 2 and "unknown robot 'wall-e'" in bad.stderr and "Traceback" not in bad.stderr


def _convert(tmp: Path, robot: str) -> tuple[dict, Path]:
    src = tmp / robot
    r = _cli("synth", str(src), "--robot", robot, "--episodes", "1")
    assert r.returncode == 0, r.stderr
    out = tmp / f"{robot}_out"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return json.loads((src / "truth.json").read_text()), out


@pytest.mark.parametrize("robot", ["panda", "fr3", "unitree_g1", "stretch"])
def test_a_robot_converts_to_its_ground_truth(tmp_path, robot):
    """Joints (recorded in degrees for the Panda) back in SI, by name; the EEF by FK from the URDF; the
    Stretch's telescoping arm (m) and wrist (rad) in one segment; the G1's hands."""
    import ondisk

    from dataengine.synth.embodiments import ROBOTS, mapped_joints

    truth, out = _convert(tmp_path, robot)
    (ep,) = truth["episodes"]
    rows = pq.read_table(out / "meta/manifest.parquet").to_pylist()
    a, b = rows[0]["retained_start"], rows[0]["retained_stop"]
    st = ondisk.vectors(ondisk.episode_table(out, 0), "observation.state")
    spec = ROBOTS[robot]
    for arm in spec.arms:
        q = np.array([ep["joints"][j] for j in arm.joints]).T[a:b]
        np.testing.assert_allclose(st[:, LAY.slice(f"{arm.side}.joints")][:, : len(arm.joints)], q, atol=1e-5)
        np.testing.assert_allclose(
            st[:, LAY.slice(f"{arm.side}.eef_pos")], np.array(ep["flange_pos"][arm.side])[a:b], atol=1e-5
        )
        if arm.hand:
            h = np.array([ep["joints"][j] for j in arm.hand]).T[a:b]
            np.testing.assert_allclose(st[:, LAY.slice(f"{arm.side}.hand")][:, : len(arm.hand)], h, atol=1e-5)
    if spec.lift:
        np.testing.assert_allclose(
            st[:, LAY.slice("body.lift")][:, 0], np.array(ep["joints"][spec.lift])[a:b], atol=1e-6
        )
    assert len(mapped_joints(spec)) >= 7


def test_fk_truth_agrees_with_yourdfpy(tmp_path):
    """The generator's flange poses come from pinocchio, like the engine's: check them independently."""
    import yourdfpy

    from dataengine.synth.embodiments import ROBOTS, _child_link, record, urdf_path

    spec = ROBOTS["fr3"]
    rec = record(spec, 0, 0, 2.0)
    robot = yourdfpy.URDF.load(str(urdf_path(spec)), load_meshes=False, build_collision_scene_graph=False)
    arm = spec.arms[0]
    tip = _child_link(urdf_path(spec), arm.joints[-1])
    for k in (0, len(rec.t_ns) // 2, len(rec.t_ns) - 1):
        robot.update_cfg({j: rec.joints[j][k] for j in arm.joints})
        np.testing.assert_allclose(
            robot.get_transform(tip, robot.base_link), rec.flange["right"][k], atol=1e-9
        )


def test_any_urdf_with_urdf_and_arms(shared_data, tmp_path):
    urdf = shared_data / "urdf/realman/rm_65.urdf"
    r = _cli("synth", str(tmp_path / "rm"), "--urdf", str(urdf), "--arms", "1", "--episodes", "1")
    assert r.returncode == 0, r.stderr
    doc = (tmp_path / "rm/contract.yaml").read_text()
    assert "joint1" in doc and "joint6" in doc
    r = _cli("synth", str(tmp_path / "rm2"), "--urdf", str(urdf), "--arms", "2")
    assert r.returncode == 2 and "found 1 arm(s)" in r.stderr


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    d = tmp_path_factory.mktemp("embodiments")
    r = _cli("synth", str(d / "src"), "--robot", "all", "--episodes", "2", "--duration", "6")
    assert r.returncode == 0, r.stderr
    r = _cli("corpus", "build", str(d / "src" / "corpus.yaml"))
    assert r.returncode == 0, r.stdout + r.stderr
    return d / "src" / "corpus"


def test_a_corpus_of_every_embodiment_builds_validates_and_mixes(corpus):
    mix = json.loads((corpus / "mixture.json").read_text())
    profiles = {p["profile"]: p for p in mix["profiles"]}
    assert len(profiles) >= 10 and abs(sum(p["probability"] for p in profiles.values()) - 1) < 1e-9
    rates = {p["control_hz"] for p in profiles.values()}
    assert min(rates) == 5 and max(rates) == 50 and len(rates) >= 5
    for name in profiles:
        rep = json.loads((corpus / "validation" / f"{name}.json").read_text())
        assert rep["ok"], (name, rep.get("failures"))
    g1 = _state_mask(corpus / "synth_unitree_g1")
    arx = _state_mask(corpus / "synth_arx5")
    bot = _state_mask(corpus / "synth_turtlebot3")
    assert g1[LAY.slice("left.hand")][:6].all() and not g1[LAY.slice("left.hand")][6:].any()  # 6 of 12
    assert not arx[LAY.slice("left.joints")].any()
    assert arx[LAY.slice("right.joints")][:6].all() and not arx[LAY.slice("right.joints")][6]
    assert bot[LAY.slice("body.base_vel")].all() and not bot[LAY.slice("right.joints")].any()


def _state_mask(ds: Path) -> np.ndarray:
    import ondisk

    t = ondisk.episode_table(ds, 0)
    return np.array(t.column("observation.state_mask")[0].as_py(), dtype=bool)


def test_the_loader_batches_mixed_embodiments_with_their_own_masks(corpus):
    import torch

    from dataengine.readers.loader import make_dataloader

    torch.set_num_threads(1)
    dl = make_dataloader(corpus, batch_size=24, num_workers=0, image_size=32, seed=3)
    batch = next(iter(dl))
    names = list(batch["embodiment"])
    assert len(set(names)) >= 5, names
    for k, name in enumerate(names):
        expect = _state_mask(corpus / f"synth_{name}")
        assert np.array_equal(batch["state_mask"][k].numpy(), expect), name
        s = batch["state"][k].numpy()
        assert (s[~expect] == 0).all()


def test_the_tiny_model_trains_on_the_mix(corpus, tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "train",
            "--mixture",
            str(corpus / "mixture.json"),
            "--config",
            "tiny",
            "--steps",
            "60",
            "--lr-expert",
            "1e-3",
            "--lr-backbone",
            "3e-4",
            "--out",
            str(tmp_path / "ckpt"),
            "--force",
        ],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "OMP_NUM_THREADS": "1"},
    )
    assert r.returncode == 0, r.stderr[-2000:]
    with open(tmp_path / "ckpt/loss.csv") as f:
        loss = [float(row["loss"]) for row in csv.DictReader(f)]
    assert np.mean(loss[-5:]) < 0.75 * np.mean(loss[:5]), loss  # 0.56 -> 0.38 here (seeded)


def test_the_report_has_the_embodiment_table(corpus):
    """Figure 4(b) of the paper as a table: arms, mobility, control rate, hours per embodiment."""
    import re

    page = (corpus / "report" / "index.html").read_text()
    assert "<h2>Embodiments</h2>" in page
    rows = {
        cells[0]: cells
        for cells in (re.findall(r"<td>(.*?)</td>", tr) for tr in re.findall(r"<tr>(.*?)</tr>", page))
        if len(cells) == 7
    }
    assert rows["unitree_g1"][1:5] == ["bimanual", "mobile", "legged", "30"]
    assert rows["arx5"][1:5] == ["single arm", "fixed", "fixed", "50"]
    assert rows["turtlebot3"][1:5] == ["no arm", "mobile", "differential", "5"]
    assert len(rows) >= 13
