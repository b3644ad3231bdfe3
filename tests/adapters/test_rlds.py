"""RLDS/TFDS sources: Octo's BridgeData debug fixture (real WidowX episodes) read without TensorFlow, its
quirks, TFRecord framing checks, sharded datasets, and the shipped contract converting and validating."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from adapters import rlds
from adapters.tf_example import build_example, parse_example
from adapters.tfrecord import list_records, read_record, write_records
from adapters.types import FieldRequest, ReadOptions, StreamRequest

BRIDGE = "rlds/octo_bridge_debug/bridge_dataset/1.0.0"
STATE = StreamRequest("steps/observation/state", (FieldRequest("s", "", indices=tuple(range(7))),))
OPTS = ReadOptions(control_hz=5.0)


@pytest.fixture(scope="module")
def bridge(shared_data):
    return shared_data / BRIDGE


def test_episodes_of_both_splits_with_shapes_from_features_json(bridge):
    refs = rlds.episodes(bridge)
    assert len(refs) == 50 and {r.episode_id.split("-")[0] for r in refs} == {"train", "val"}
    f = rlds.features(bridge)
    assert f["steps/observation/state"].shape == (7,) and f["steps/observation/state"].dtype == "float32"
    assert (
        f["steps/observation/image_0"].kind == "image" and f["steps/observation/image_0"].encoding == "jpeg"
    )
    assert f["steps/language_embedding"].shape == (512,) and f["episode_metadata/file_path"].kind == "text"
    assert rlds.dataset_problems(bridge) == []


def test_an_episode_reads_its_steps_without_decoding_images(bridge, monkeypatch):
    import cv2

    monkeypatch.setattr(cv2, "imdecode", lambda *a, **k: pytest.fail("pass 1 decoded an image"))
    ref = rlds.episodes(bridge)[0]
    img = StreamRequest("steps/observation/image_0", image=True)
    ep = rlds.read(ref, [STATE, img], OPTS)
    assert ep.errors == []
    s = ep.streams["steps/observation/state"].values["s"]
    assert s.shape == (10, 7)  # the fixture's episodes are cut to 10 steps; is_last is never true
    assert np.allclose(np.diff(ep.streams["steps/observation/state"].header_ns), 2e8)  # 5 Hz, no stored time
    frames = ep.images["steps/observation/image_0"].frames
    assert len(frames) == 10 and all(f.data is None for f in frames)  # bytes only when pass 2 asks
    assert ep.metadata["episode_metadata/has_image_0"] == 0  # the quirk: images are there anyway
    assert ep.metadata["episode_metadata/file_path"].startswith(
        "/nfs/kun2/users/homer/datasets/bridge_data_all"
    )
    ep2 = rlds.read(ref, [img], ReadOptions(control_hz=5.0, keep_image_bytes=True))
    assert ep2.images["steps/observation/image_0"].frames[0].data[:3] == b"\xff\xd8\xff"


def test_image_3_is_black_and_image_0_is_not(bridge):
    import cv2

    ref = rlds.episodes(bridge)[0]
    reqs = [StreamRequest(f"steps/observation/image_{k}", image=True) for k in (0, 3)]
    ep = rlds.read(ref, reqs, ReadOptions(control_hz=5.0, keep_image_bytes=True))
    px = {
        k: cv2.imdecode(np.frombuffer(ep.images[f"steps/observation/image_{k}"].frames[0].data, np.uint8), 1)
        for k in (0, 3)
    }
    assert px[0].shape == (64, 64, 3) and px[0].max() > 100 and px[3].max() == 0


def _copy(bridge: Path, tmp: Path) -> Path:
    d = tmp / "bridge_dataset" / "1.0.0"
    shutil.copytree(bridge, d)
    for f in d.iterdir():
        f.chmod(0o644)
    return d


def test_a_corrupted_record_is_an_error_for_that_episode_only(bridge, tmp_path):
    d = _copy(bridge, tmp_path)
    shard = d / "bridge_dataset-train.tfrecord-00000-of-00001"
    spans, _ = list_records(shard)
    raw = bytearray(shard.read_bytes())
    raw[spans[3].offset + 12 + 100] ^= 0xFF  # a byte inside record 3's data
    shard.write_bytes(bytes(raw))
    refs = rlds.episodes(d)
    assert len(refs) == 50  # the length headers still hold: every record is listed
    out = {r.episode_id: rlds.read(r, [STATE], OPTS) for r in refs if r.episode_id.startswith("train")}
    bad = {k for k, e in out.items() if e.errors}
    assert bad == {"train-00000-000003"}
    (err,) = out["train-00000-000003"].errors
    assert err.code == "unreadable" and "record 3" in err.message and shard.name in err.message
    assert "data checksum mismatch" in err.message


def test_a_broken_length_header_stops_the_shard_and_says_where(bridge, tmp_path):
    d = _copy(bridge, tmp_path)
    shard = d / "bridge_dataset-val.tfrecord-00000-of-00001"
    spans, _ = list_records(shard)
    raw = bytearray(shard.read_bytes())
    raw[spans[7].offset + 2] ^= 0x01  # record 7's length
    shard.write_bytes(bytes(raw))
    refs = rlds.episodes(d)
    assert len([r for r in refs if r.episode_id.startswith("val")]) == 7
    (p,) = rlds.dataset_problems(d)
    assert (
        "record 7" in p.message
        and "length checksum mismatch" in p.message
        and "7 records before it" in p.message
    )


def test_a_sharded_dataset_reads_every_shard(bridge, tmp_path):
    """Real datasets come in shards (-00000-of-00016): the train split re-framed into three."""
    src = bridge / "bridge_dataset-train.tfrecord-00000-of-00001"
    spans, _ = list_records(src)
    records = [read_record(src, s) for s in spans]
    d = tmp_path / "bridge_dataset" / "1.0.0"
    d.mkdir(parents=True)
    shutil.copy(bridge / "features.json", d)
    parts = [records[:9], records[9:17], records[17:]]
    for k, part in enumerate(parts):
        write_records(d / f"bridge_dataset-train.tfrecord-{k:05d}-of-00003", part)
    info = json.loads((bridge / "dataset_info.json").read_text())
    info["splits"] = [{**info["splits"][0], "shardLengths": [str(len(p)) for p in parts]}]
    (d / "dataset_info.json").write_text(json.dumps(info))
    refs = rlds.episodes(d)
    assert [r.episode_id for r in refs][8:10] == ["train-00000-000008", "train-00001-000000"]
    assert len(refs) == 25 and rlds.dataset_problems(d) == []
    a = rlds.read(refs[9], [STATE], OPTS).streams["steps/observation/state"].values["s"]
    b = parse_example(records[9])["steps/observation/state"].reshape(-1, 7)
    assert np.array_equal(a, b)
    # one shard listed but absent, one whose count disagrees: both said, the rest read
    (d / "bridge_dataset-train.tfrecord-00002-of-00003").unlink()
    info["splits"][0]["shardLengths"][0] = "10"
    (d / "dataset_info.json").write_text(json.dumps(info))
    msgs = sorted(p.message for p in rlds.dataset_problems(d))
    assert msgs == [
        "bridge_dataset-train.tfrecord-00002-of-00003: shard listed but missing",
        "dataset_info.json lists 10 records, the shard has 9",
    ]
    assert len(rlds.episodes(d)) == 17


def test_steps_that_disagree_on_their_count_are_one_error(tmp_path):
    d = tmp_path / "ds" / "1.0.0"
    d.mkdir(parents=True)
    feats = {
        "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
        "featuresDict": {
            "features": {
                "steps": {
                    "sequence": {
                        "feature": {
                            "featuresDict": {
                                "features": {
                                    "state": {"tensor": {"shape": {"dimensions": ["3"]}, "dtype": "float32"}},
                                    "is_first": {"tensor": {"shape": {}, "dtype": "bool"}},
                                }
                            }
                        }
                    }
                }
            }
        },
    }
    (d / "features.json").write_text(json.dumps(feats))
    (d / "dataset_info.json").write_text(
        json.dumps({"name": "ds", "splits": [{"name": "train", "shardLengths": ["1"]}]})
    )
    rec = build_example({"steps/state": np.zeros(12), "steps/is_first": np.array([1, 0, 0], dtype=np.int64)})
    write_records(d / "ds-train.tfrecord-00000-of-00001", [rec])
    (ref,) = rlds.episodes(d)
    ep = rlds.read(ref, [StreamRequest("steps/state", (FieldRequest("s", "", indices=(0,)),))], OPTS)
    (err,) = ep.errors
    assert err.code == "count_mismatch" and "steps/state" in err.message and "record 0" in err.message


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


def test_audit_lists_splits_features_and_ranges(bridge):
    r = _cli("audit", str(bridge), "--json")
    assert r.returncode == 0, r.stderr
    (a,) = json.loads(r.stdout)
    assert a["format"] == "rlds" and a["splits"] == {"train": 25, "val": 25} and set(a["lengths"]) == {10}
    s = {x["name"]: x for x in a["streams"]}
    assert s["steps/observation/image_0"]["resolution"] == [64, 64]
    lo, hi = s["steps/observation/state"]["range"]["min"], s["steps/observation/state"]["range"]["max"]
    assert 0.9 < hi[6] < 1.1 and lo[6] < 0.2  # the gripper column
    assert any("put cup from counter or drying rack into sink" == t for t in a["tasks"])


@pytest.mark.slow
def test_bridge_converts_with_the_shipped_contract_and_validates(shared_data, tmp_path):
    from dataengine.base.paths import contracts_dir

    out = tmp_path / "bridge"
    r = _cli("convert", str(contracts_dir() / "bridge_widowx_rlds.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    rows = pq.read_table(out / "meta" / "manifest.parquet").to_pylist()
    kept = [x for x in rows if x["status"] == "retained"]
    assert len(rows) == 25 and len(kept) == 25, [x["reason"] for x in rows]  # the train split
    v = subprocess.run([sys.executable, "-m", "validator.cli", str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    import ondisk

    data = ondisk.episode_table(out, 0)
    st = ondisk.vectors(data, "observation.state")
    from dataengine.core.layout import canonical_layout

    lay = canonical_layout()
    k = kept[0]
    src = [r for r in rlds.episodes(shared_data / BRIDGE) if r.episode_id == k["episode_key"]][0]
    raw = rlds.read(src, [STATE], OPTS).streams["steps/observation/state"].values["s"]
    a = k["retained_start"]
    np.testing.assert_allclose(st[:, lay.slice("right.eef_pos")], raw[a : a + len(st), :3], atol=1e-6)
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_euler("xyz", raw[a : a + len(st), 3:6]).as_matrix()
    np.testing.assert_allclose(st[:, lay.slice("right.eef_rot6d")][:, :3], rot[:, :, 0], atol=1e-5)


def test_the_bridge_draft_is_its_template_and_converts_as_written(bridge, tmp_path):
    d = tmp_path / "d.yaml"
    r = _cli("audit", str(bridge), "--draft-contract", str(d))
    assert r.returncode == 0, r.stderr
    assert "bridge_widowx_rlds.yaml is its template" in " ".join(r.stdout.split())
    assert "TODO:" not in d.read_text().split("\n", 2)[2]
    from dataengine.passes.plan import plan

    plan(d, tmp_path / "out", workers=1)
    rows = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    # the draft reads both splits: val repeats train, and pass 1 keeps each episode once
    assert sum(x["status"] == "retained" for x in rows) == 25
    assert sum(x["reason"] == "t0_duplicate_episode" for x in rows) == 25


def test_an_unknown_rlds_dataset_drafts_cameras_language_and_state(bridge, tmp_path):
    import drafts
    import yaml

    d = _copy(bridge, tmp_path)
    info = json.loads((d / "dataset_info.json").read_text())
    (d / "dataset_info.json").write_text(json.dumps({**info, "name": "my_robot"}))
    for f in d.glob("bridge_dataset-*"):
        f.rename(d / f.name.replace("bridge_dataset", "my_robot"))
    r = _cli("audit", str(d), "--draft-contract", str(tmp_path / "draft.yaml"))
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "draft.yaml").read_text()
    doc = yaml.safe_load(text)
    assert [c["stream"] for c in doc["cameras"]] == [f"steps/observation/image_{k}" for k in range(4)]
    assert doc["language"] == {"source": "stream", "stream": "steps/language_instruction"}
    assert [f["stream"] for f in doc["fields"]] == ["steps/action", "steps/observation/state"]
    views = iter(["primary", "wrist_left", "wrist_right"])
    filled = drafts.fill(
        text,
        [
            (r"control rate", "5"),
            (r"robot name|profile id", "widowx"),
            (r"^primary", lambda: next(views, "x")),
        ],
    )
    doc = yaml.safe_load(filled)
    doc["cameras"] = doc["cameras"][:3]  # three views at most
    p = tmp_path / "filled.yaml"
    p.write_text(yaml.safe_dump(doc))
    from dataengine.contract import check_contract_file

    assert [str(i) for i in check_contract_file(p)] == []


@pytest.mark.slow
def test_bridge_delta_actions_become_absolute_targets(shared_data, tmp_path):
    """action = state + delta: the written action's EEF position is the state's plus the recorded delta,
    and its rotation the world-frame delta applied to the state's (the convention the contract declares)."""
    import ondisk
    from scipy.spatial.transform import Rotation

    from dataengine.base.paths import contracts_dir
    from dataengine.core.layout import canonical_layout

    out = tmp_path / "b"
    r = _cli("convert", str(contracts_dir() / "bridge_widowx_rlds.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    lay = canonical_layout()
    row = pq.read_table(out / "meta/manifest.parquet").to_pylist()[3]
    k = row["episode_index"]
    t = ondisk.episode_table(out, k)
    st, ac = ondisk.vectors(t, "observation.state"), ondisk.vectors(t, "action")
    src = next(x for x in rlds.episodes(shared_data / BRIDGE) if x.episode_id == row["episode_key"])
    act = StreamRequest("steps/action", (FieldRequest("a", "", indices=tuple(range(7))),))
    raw = rlds.read(src, [act], OPTS).streams["steps/action"].values["a"][row["retained_start"] :][: len(st)]
    np.testing.assert_allclose(
        ac[:, lay.slice("right.eef_pos")], st[:, lay.slice("right.eef_pos")] + raw[:, :3], atol=1e-5
    )
    r6 = st[:, lay.slice("right.eef_rot6d")]
    x, y = r6[:, :3], r6[:, 3:]
    R = np.stack([x, y, np.cross(x, y)], axis=2)
    expect = Rotation.from_euler("xyz", raw[:, 3:6]).as_matrix() @ R
    np.testing.assert_allclose(ac[:, lay.slice("right.eef_rot6d")][:, :3], expect[:, :, 0], atol=1e-5)
    assert np.allclose(ac[:, lay.slice("right.gripper")][:, 0], raw[:, 6], atol=1e-6)  # 1 open, 0 closed


@pytest.mark.slow
def test_the_fixtures_val_split_is_a_copy_of_train_and_pass_1_rejects_it(shared_data, tmp_path):
    """A real finding: Octo's debug fixture holds every train episode again, reordered, as val. Read both
    splits and pass 1 rejects each of the 25 copies as t0_duplicate_episode, naming the episode it copies;
    the written dataset has no duplicate left (the validator's values.duplicate_episode agrees)."""
    import pyarrow.parquet as pq

    from dataengine.base.paths import contracts_dir

    text = (contracts_dir() / "bridge_widowx_rlds.yaml").read_text()
    both = text.replace("/bridge_dataset-train.tfrecord-*", "").replace(
        "../../shared/data", str((contracts_dir() / "../../shared/data").resolve())
    )
    c = tmp_path / "both.yaml"
    c.write_text(both)
    out = tmp_path / "both"
    assert _cli("convert", str(c), "-o", str(out), "--workers", "1").returncode == 0
    rows = pq.read_table(out / "meta/manifest.parquet").to_pylist()
    dup = [r for r in rows if r["reason"] == "t0_duplicate_episode"]
    assert len(rows) == 50 and len(dup) == 25
    kept = {(r["source"], r["episode_key"]) for r in rows if r["status"] == "retained"}
    for r in dup:
        (f,) = [f for f in json.loads(r["findings"]) if f["code"] == "t0_duplicate_episode"]
        assert "exact copy of episode" in f["message"] and r["retained_stop"] == 0
        src, key = (
            f["message"].rsplit(" of ", 1)[1],
            f["message"].split("exact copy of episode ")[1].split(" of ")[0],
        )
        assert (src, key) in kept  # the copy names the episode that stays
    assert len({r["content_sha256"] for r in rows if r["status"] == "retained"}) == 25
    v = subprocess.run(
        [sys.executable, "-m", "validator.cli", str(out), "--json", str(tmp_path / "r.json")],
        capture_output=True,
        text=True,
    )
    assert v.returncode == 0, v.stdout[-2000:]
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["checks"]["values.duplicate_episode"]["checked"] == 25
