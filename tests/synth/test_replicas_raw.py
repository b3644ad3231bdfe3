"""Raw releases beside their LeRobot ports (issue 34, item 6): DROID's RLDS release and ABC-130k's raw MCAP
are replicas of the same episodes as the ports' replicas (same seed, same numbers), their shipped
contracts convert them to the truth, both paths give the same canonical data, and the contracts that
ignore a quirk of the raw layout fail loudly."""

import glob

import numpy as np
import pyarrow.parquet as pq
import pytest
from replica_checks import EPISODES, assert_all_truth, codes, converted, findings, plan_rows

pytestmark = pytest.mark.slow  # replicas written and converted: make test-fast leaves them out


@pytest.fixture(autouse=True)
def _urdfs(shared_data):
    """The URDFs are in ../shared/data: the shared_data fixture skips with its reason when it is absent."""


def _data(out) -> dict[str, np.ndarray]:
    t = pq.read_table(sorted(glob.glob(str(out / "data/*/*.parquet"))))
    return {c: np.asarray(t[c].to_pylist(), dtype=np.float64) for c in t.column_names}


def _edited(src, old: str, new: str):
    text = (src / "contract.yaml").read_text()
    assert old in text, old
    p = src / f"edited_{abs(hash((old, new)))}.yaml"
    p.write_text(text.replace(old, new))
    return p


@pytest.fixture(scope="module")
def droid_rlds(tmp_path_factory):
    return converted(tmp_path_factory, "droid_rlds", EPISODES, 2)


@pytest.fixture(scope="module")
def droid_port(tmp_path_factory):
    return converted(tmp_path_factory, "droid", EPISODES, 2)


def test_the_droid_rlds_replica_is_a_tfds_directory_of_the_documented_features(droid_rlds):
    from adapters import rlds

    src = droid_rlds[0] / "source/droid/1.0.1"
    feats = rlds.features(src)
    assert feats["steps/observation/joint_position"].shape == (7,)
    assert feats["steps/observation/joint_position"].dtype == "float64"
    assert feats["steps/action_dict/cartesian_velocity"].shape == (6,)
    assert feats["steps/observation/wrist_image_left"].shape == (180, 320, 3)
    assert feats["steps/observation/wrist_image_left"].encoding == "jpeg"
    assert not feats["episode_metadata/file_path"].per_step
    refs = rlds.episodes(src)
    assert [r.episode_id for r in refs] == [f"train-00000-{k:06d}" for k in range(EPISODES)]
    assert rlds.dataset_problems(src) == []


def test_the_shipped_droid_rlds_contract_converts_its_replica_to_the_truth(droid_rlds):
    """Joints and targets from action_dict, the flange pose (extrinsic xyz Euler) agreeing with FK, the
    gripper inverted, the idle first second trimmed, RLDS's steps timed by control_hz."""
    _, out, rows, truth = droid_rlds
    assert [r["status"] for r in rows] == ["retained"] * EPISODES
    for e, row in enumerate(rows):
        idle = truth["episodes"][e]["idle_frames"]
        assert idle - 2 <= row["retained_start"] <= idle + 1, (row["retained_start"], idle)
        assert "t1_fk_disagreement" not in codes(row)
        assert row["language"] == truth["episodes"][e]["task"]
    assert_all_truth(out, rows, truth, atol=2e-5)
    ts = _data(out)["timestamp"][: rows[0]["retained_stop"] - rows[0]["retained_start"]]
    np.testing.assert_allclose(ts, np.arange(len(ts)) / 15, atol=1e-5)  # float32 seconds


def test_droid_through_rlds_and_through_its_lerobot_port_gives_the_same_canonical_data(
    droid_rlds, droid_port
):
    """The same episodes, from TFRecords of JPEG steps and from parquet + AV1: the same frames and the same
    80-D state, action and masks, to the bit (both hold float32 numbers). The port's AV1 views are copied,
    so its start waits for their next keyframe (t3_keyframe_start, one frame at g = 2); the RLDS path,
    re-encoded from JPEG, starts where Tier 3's trim ends."""
    import ondisk

    for r, p in zip(droid_rlds[2], droid_port[2], strict=True):
        assert r["language"] == p["language"] and r["retained_stop"] == p["retained_stop"], (r, p)
        shift = p["retained_start"] - r["retained_start"]
        assert shift == (findings(p, "t3_keyframe_start") or [{"value": 0}])[0]["value"] and 0 <= shift <= 1
        assert not findings(r, "t3_keyframe_start")
        a = ondisk.episode_table(droid_rlds[1], r["episode_index"])
        b = ondisk.episode_table(droid_port[1], p["episode_index"])
        for col in ("observation.state", "action", "observation.state_mask", "action_mask"):
            np.testing.assert_array_equal(ondisk.vectors(a, col)[shift:], ondisk.vectors(b, col), err_msg=col)


@pytest.mark.parametrize(
    "old, new, code",
    [
        ("frame: extrinsic", "frame: intrinsic", "t1_fk_disagreement"),  # the Euler angles as intrinsic XYZ
        ("link: panda_link8", "link: panda_link7", "t1_fk_disagreement"),  # the pose at the last joint's link
        # `steps/action` (Cartesian velocity + gripper, whatever its docs say) read as the joint targets
        ("stream: steps/action_dict/joint_position", "stream: steps/action", "t1_joint_limits"),
    ],
)
def test_a_droid_rlds_contract_that_ignores_a_quirk_is_loud(droid_rlds, tmp_path, old, new, code):
    rows = plan_rows(_edited(droid_rlds[0], old, new), tmp_path / "o")
    assert all(r["status"] == "rejected" for r in rows), [codes(r) for r in rows]
    assert all(findings(r, code) for r in rows), (code, [codes(r) for r in rows])


# --- ABC-130k: raw MCAP (protobuf, each topic at its own rate, H.264 chunks) against the LeRobot port ------


@pytest.fixture(scope="module")
def abc_raw(tmp_path_factory):
    return converted(tmp_path_factory, "abc130k_mcap", EPISODES, 1)


@pytest.fixture(scope="module")
def abc_port(tmp_path_factory):
    return converted(tmp_path_factory, "abc130k", EPISODES, 1)


def _in_truth_order(rows: list[dict], truth: dict) -> list[dict]:
    """Manifest rows (in file order) in the order of the truth's episodes (the port's order)."""
    return [next(r for r in rows if r["source"].endswith(ep["file"])) for ep in truth["episodes"]]


def test_the_abc_raw_replica_is_the_documented_release_layout(abc_raw):
    from mcap.reader import make_reader

    from adapters import mcap_msgs

    src, _, _, truth = abc_raw
    files = sorted((src / "source/data/train").glob("task=*/episode_*/episode.mcap"))
    assert len(files) == EPISODES and all((f.parent / "annotation.mcap").is_file() for f in files)
    found, _ = mcap_msgs.topics(files[0])
    assert found["/left-arm-state"].msgtype == "abc.JointState"
    assert found["/top-camera"].msgtype == "foxglove.CompressedVideo"
    span = (found["/left-arm-state"].log_ns[-1] - found["/left-arm-state"].log_ns[0]) / 1e9
    assert 85 < len(found["/left-arm-state"].log_ns) / span < 95  # each topic at its own rate: 90 Hz
    assert 29 < len(found["/top-camera"].log_ns) / span < 31
    with open(files[0], "rb") as f:
        assert [m.name for m in make_reader(f).iter_metadata()] == ["session-metadata"]
    assert set(mcap_msgs.topics(files[0].parent / "annotation.mcap")[0]) == {
        "/instruction",
        "/subtask-annotation",
    }
    missing = [ep for ep in truth["episodes"] if ep["missing_topic"]]
    assert (
        len(missing) == 1
        and "/right-arm-state" not in mcap_msgs.topics(src / "source" / missing[0]["file"])[0]
    )


def test_the_shipped_abc_raw_contract_converts_its_replica_to_the_truth(abc_raw):
    """Each field as-of on the 30 Hz grid, the language from annotation.mcap, the cameras decoded from
    their H.264 chunks frame by frame; the episode without /right-arm-state rejected, naming it."""
    import ondisk

    from dataengine.synth.pattern import decode_frame

    _, out, rows, truth = abc_raw
    rows = _in_truth_order(rows, truth)
    for ep, row in zip(truth["episodes"], rows, strict=True):
        if ep["missing_topic"]:
            assert row["status"] == "rejected" and row["reason"] == "t0_field_missing", row
            (f,) = findings(row, "t0_field_missing")
            assert "/right-arm-state" in f["message"] and "episode.mcap" in f["message"], f["message"]
            continue
        assert row["status"] == "retained" and row["language"] == ep["task"], row
    assert_all_truth(out, rows, truth, atol=2e-5)
    kept = next(r for r in rows if r["status"] == "retained")
    for view in ("primary", "wrist_left", "wrist_right"):
        frames, _ = ondisk.episode_frames(out, kept["episode_index"], view)
        assert [decode_frame(f.to_ndarray(format="rgb24")) for f in frames] == list(range(len(frames))), view


def test_abc_raw_and_its_lerobot_port_give_the_same_canonical_data(abc_raw, abc_port):
    """The exporter's fixed causal 30 Hz clock, reproduced by as-of reads of the raw topics: the port's
    numbers (the EEF from FK of float64 joints against float32 ones: 1e-6). Where the port zero-fills a
    missing topic (t1_zero_filled masks it), the raw release rejects the episode instead."""
    import ondisk

    truth = abc_raw[3]
    raw_rows = _in_truth_order(abc_raw[2], truth)
    for ep, r, p in zip(truth["episodes"], raw_rows, abc_port[2], strict=True):
        if ep["missing_topic"]:
            assert r["status"] == "rejected" and p["status"] == "retained" and findings(p, "t1_zero_filled")
            continue
        assert (r["retained_start"], r["retained_stop"], r["language"]) == (
            p["retained_start"], p["retained_stop"], p["language"],
        )  # fmt: skip
        a = ondisk.episode_table(abc_raw[1], r["episode_index"])
        b = ondisk.episode_table(abc_port[1], p["episode_index"])
        for col, atol in (("observation.state", 1e-6), ("action", 0.0)):
            np.testing.assert_allclose(ondisk.vectors(a, col), ondisk.vectors(b, col), atol=atol, err_msg=col)
        for col in ("observation.state_mask", "action_mask"):
            np.testing.assert_array_equal(ondisk.vectors(a, col), ondisk.vectors(b, col), err_msg=col)


def test_an_abc_raw_contract_without_the_annotation_sidecar_has_no_language(abc_raw, tmp_path):
    rows = plan_rows(_edited(abc_raw[0], "  sidecars:\n    topics: annotation.mcap\n", ""), tmp_path / "o")
    assert all(
        r["status"] == "rejected" and r["reason"] in ("t0_language_missing", "t0_field_missing") for r in rows
    )
    assert sum(bool(findings(r, "t0_language_missing")) for r in rows) >= EPISODES - 1, [
        codes(r) for r in rows
    ]


def test_an_abc_raw_contract_without_the_overshoot_tolerance_flags_the_open_gripper(abc_raw, tmp_path):
    rows = plan_rows(_edited(abc_raw[0], "  tolerance: 0.05\n", ""), tmp_path / "o")
    hit = [r for r in rows if findings(r, "t1_gripper_range")]
    assert len(hit) == EPISODES and "1.03" in findings(hit[0], "t1_gripper_range")[0]["message"]


def _copy_mcap(src, dst, keep):
    """An MCAP copied message by message, keeping those `keep(topic, index in topic)` accepts."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    seen: dict[str, int] = {}
    with open(src, "rb") as f, open(dst, "wb") as g:
        w = Writer(g)
        w.start()
        schemas, channels = {}, {}
        for sc, ch, m in make_reader(f).iter_messages(log_time_order=True):
            k = seen[ch.topic] = seen.get(ch.topic, -1) + 1
            if not keep(ch.topic, k):
                continue
            if sc.id not in schemas:
                schemas[sc.id] = w.register_schema(sc.name, sc.encoding, sc.data)
            if ch.id not in channels:
                channels[ch.id] = w.register_channel(ch.topic, ch.message_encoding, schemas[sc.id])
            w.add_message(channels[ch.id], log_time=m.log_time, publish_time=m.publish_time, data=m.data)
        w.finish()


def test_a_compressed_video_topic_that_starts_between_keyframes_is_refused_in_one_line(abc_raw, tmp_path):
    """H.264 chunks decode only from a parameter set: a recording cut mid-GOP is the camera's error in pass 1
    (named, with why), never a crash or a shifted video in pass 2."""
    from adapters import mcap_msgs
    from adapters.types import ReadOptions, StreamRequest

    src = next((abc_raw[0] / "source/data/train").glob("task=*/episode_*/episode.mcap"))
    cut = tmp_path / "episode_cut" / "episode.mcap"
    cut.parent.mkdir()
    _copy_mcap(src, cut, lambda topic, k: topic != "/top-camera" or k >= 5)
    ref = mcap_msgs.episodes(cut, "mcap")[0]
    ep = mcap_msgs.read(ref, [StreamRequest("/top-camera", (), image=True)], ReadOptions())
    (err,) = ep.errors
    assert err.code == "unsupported_encoding" and "/top-camera" in err.message, err
    assert "h264 chunk has no parameter set" in err.message, err.message
    whole = mcap_msgs.read(mcap_msgs.episodes(src, "mcap")[0], [StreamRequest("/top-camera", (), image=True)],
                           ReadOptions(keep_image_bytes=True))  # fmt: skip
    assert not whole.errors and [f.encoding for f in whole.images["/top-camera"].frames[:1]] == ["h264"]


def test_a_download_folder_passed_as_the_source_is_searched_for_the_contracts_episode_files(
    abc_raw, tmp_path
):
    """`dataengine plan CONTRACT DOWNLOAD`: the episode.mcap files below it, never annotation.mcap (a
    sidecar); a folder with none is one line, exit 2, not a broken recording."""
    from replica_checks import cli

    from dataengine.base.paths import contracts_dir

    contract = contracts_dir() / "corpus" / "abc130k_raw_mcap.yaml"
    src = abc_raw[0] / "source"
    r = cli("plan", str(contract), str(src), "-o", str(tmp_path / "all"))
    assert r.returncode == 0, r.stdout + r.stderr
    rows = pq.read_table(tmp_path / "all/meta/manifest.parquet").to_pylist()
    assert len(rows) == EPISODES and all(r["source"].endswith("/episode.mcap") for r in rows)
    one = next(src.glob("data/train/task=*/episode_*"))
    r = cli("plan", str(contract), str(one), "-o", str(tmp_path / "one"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert len(pq.read_table(tmp_path / "one/meta/manifest.parquet")) == 1
    (tmp_path / "empty").mkdir()
    r = cli("plan", str(contract), str(tmp_path / "empty"), "-o", str(tmp_path / "none"))
    assert r.returncode == 2 and "no mcap recording in this folder or below it" in r.stderr, r.stderr
    assert not (tmp_path / "none").exists()
