"""Video of LeRobot sets written by others: the codec is read from the files (audit, plan), a stream copy
carries only what LeRobot and rerun decode (MPEG-4 Part 2 is re-encoded to AV1, H.264 without B-frames is
copied), every view holds one codec, info.json says what each file holds, `source.video_path` finds files
that are not where info.json says, and `view` leaves no partial .rrd."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import av
import ondisk
import pyarrow.parquet as pq
import pytest
import yaml
from exact_starts import exact_starts

from dataengine.audit import audit_source
from dataengine.contract import check_contract_file
from dataengine.synth import SynthConfig, write_synthetic
from dataengine.synth.pattern import decode_frame
from validator.core import validate

VIEWS = ("primary", "wrist_left", "wrist_right")


def _cli(*args, **kw):
    return subprocess.run(
        [sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True, **kw
    )


def _packets(path: Path) -> list[bytes]:
    with av.open(str(path)) as c:
        return [bytes(p) for p in c.demux(c.streams.video[0]) if p.size]


def _codec(path: Path) -> str:
    with av.open(str(path)) as c:
        return c.streams.video[0].codec_context.codec.canonical_name


def transcode(root: Path, codec: str, **options: str) -> None:
    """Every mp4 under `root` again in another codec: the same pictures, count and rate. info.json is left
    as it was (it says h264)."""
    for f in sorted(root.rglob("*.mp4")):
        with av.open(str(f)) as c:
            s = c.streams.video[0]
            rate, (w, h) = s.average_rate, (s.codec_context.width, s.codec_context.height)
            frames = [fr.to_ndarray(format="rgb24") for fr in c.decode(s)]
        tmp = f.with_name("new.mp4")
        with av.open(str(tmp), "w", format="mp4") as c:
            s = c.add_stream(codec, rate=rate)
            s.width, s.height, s.pix_fmt = w, h, "yuv420p"
            s.codec_context.gop_size = 10
            s.bit_rate = 4_000_000  # near-lossless at 64x48: the frame codes must survive
            s.options = options
            for img in frames:
                for p in s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                    c.mux(p)
            for p in s.encode():
                c.mux(p)
        tmp.replace(f)


@pytest.fixture(scope="module")
def lerobot_src(tmp_path_factory) -> Path:
    """A LeRobot v2.1 set of two 4 s episodes, 64x48 H.264 (no B-frames, keyframe every 10): every episode
    is retained from its first frame, so every view can be copied."""
    d = tmp_path_factory.mktemp("lr") / "h264"
    write_synthetic(d, SynthConfig(fmt="lerobot", episodes=2, seed=0, duration_s=4.0, width=64, height=48))
    return d


@pytest.fixture(scope="module")
def mpeg4_src(lerobot_src, tmp_path_factory) -> Path:
    """The same set with MPEG-4 Part 2 files under an info.json that still says h264."""
    d = tmp_path_factory.mktemp("lr") / "mpeg4"
    shutil.copytree(lerobot_src, d)
    transcode(d / "source" / "videos", "mpeg4")
    assert {_codec(f) for f in (d / "source" / "videos").rglob("*.mp4")} == {"mpeg4"}
    return d


@pytest.fixture(scope="module")
def mpeg4_converted(mpeg4_src, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lr") / "mpeg4_out"
    r = _cli("convert", str(mpeg4_src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    return out


def _frame_codes(out: Path, src: Path, view: str) -> None:
    """Each episode's decoded frames carry the source frame indices the ground truth says."""
    truth = json.loads((src / "truth.json").read_text())
    for r in pq.read_table(out / "meta" / "manifest.parquet").to_pylist():
        if r["status"] != "retained":
            continue
        a = r["retained_start"]
        e = truth["episodes"][int(r["episode_key"].split("_")[-1])]
        frames, _ = ondisk.episode_frames(out, r["episode_index"], view)
        got = [decode_frame(f.to_ndarray(format="bgr24")) for f in frames]
        assert got == e["camera_frame"][view][a : a + len(frames)] and len(frames) == r["retained_stop"] - a


# --- the codec from the file ---------------------------------------------------------------------------


def test_audit_reports_the_files_codec_and_the_disagreement(mpeg4_src):
    a = audit_source(mpeg4_src / "source")
    feats = {f["name"]: f for f in a["streams"]}
    v = feats["observation.images.primary"]
    assert v["codec"] == "mpeg4" and v["info"]["video.codec"] == "h264" and v["pix_fmt"] == "yuv420p"
    said = [p for p in a["problems"] if "info.json says video.codec h264" in p]
    assert len(said) == 3, a["problems"]  # one per view
    assert any(
        "videos/chunk-000/observation.images.primary/episode_000000.mp4 holds mpeg4 (MPEG-4 part 2)" in p
        for p in said
    )
    table = _cli("audit", str(mpeg4_src / "source"))
    assert table.returncode == 0 and "mpeg4 (declared h264)" in table.stdout, table.stdout
    assert "note:" in table.stdout and "holds mpeg4" in table.stdout


def test_a_codec_info_json_gets_right_has_no_note(lerobot_src):
    a = audit_source(lerobot_src / "source")
    assert {f["codec"] for f in a["streams"] if f["type"] == "video"} == {"h264"}
    assert not [p for p in a["problems"] if "video.codec" in p]


def test_the_plan_notes_the_disagreement(mpeg4_converted):
    s = json.loads((mpeg4_converted / "meta" / "plan_summary.json").read_text())
    notes = [p for p in s["problems"] if "info.json says video.codec h264" in p]
    assert len(notes) == 3 and all("holds mpeg4 (MPEG-4 part 2)" in n for n in notes), s["problems"]


# --- what a stream copy may carry --------------------------------------------------------------------


def test_an_mpeg4_source_is_re_encoded_to_av1(mpeg4_src, mpeg4_converted, tmp_path):
    """MPEG-4 Part 2 is neither copied nor described with settings it does not have: the files are AV1,
    info.json says so, the validator passes and `view` works."""
    out = mpeg4_converted
    info = ondisk.info(out)
    for view in VIEWS:
        files = sorted((out / "videos" / f"observation.images.{view}").rglob("*.mp4"))
        assert files and {_codec(f) for f in files} == {"av1"}
        vi = info["features"][f"observation.images.{view}"]["info"]
        assert (vi["video.codec"], vi["video.pix_fmt"], vi["video.g"], vi["video.crf"]) == (
            "av1",
            "yuv420p",
            2,
            30,
        )
        assert "video.copied" not in vi and "video.files" not in vi
        _frame_codes(out, mpeg4_src, view)
    rep = validate([out], workers=1)
    assert rep.ok, [f.line() for f in rep.failures]
    rrd = tmp_path / "v.rrd"
    r = _cli("view", str(out), "--episode", "1", "--save", str(rrd))
    assert r.returncode == 0 and rrd.stat().st_size > 0, r.stderr


@pytest.mark.slow
def test_h264_without_b_frames_is_copied_and_info_json_says_so(lerobot_src, tmp_path):
    """Every cut on a keyframe: each view holds the source's packets, byte for byte, and info.json records
    the source's codec and pixel format and no encoder settings (we chose none)."""
    out = tmp_path / "o"
    r = _cli("convert", str(lerobot_src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    info = ondisk.info(out)
    for view in VIEWS:
        vi = info["features"][f"observation.images.{view}"]["info"]
        assert (vi["video.codec"], vi["video.pix_fmt"], vi["video.copied"]) == ("h264", "yuv420p", True)
        assert not {"video.g", "video.crf", "video.files"} & set(vi)
        for k in range(2):
            src = (
                lerobot_src
                / "source/videos/chunk-000"
                / f"observation.images.{view}"
                / f"episode_{k:06d}.mp4"
            )
            e = ondisk.episodes(out)[k]
            a, b = (round(t * 25) for t in ondisk.span(out, k, view))
            assert _packets(ondisk.video_file(out, k, view))[a:b] == _packets(src)[: e["length"]]
        _frame_codes(out, lerobot_src, view)
    rep = validate([out], workers=1)
    assert rep.ok, [f.line() for f in rep.failures]
    rrd = tmp_path / "v.rrd"
    assert _cli("view", str(out), "--save", str(rrd)).returncode == 0 and rrd.is_file()


# --- `view` leaves nothing half-written ----------------------------------------------------------------


def test_view_of_a_codec_rerun_cannot_play_is_one_line_and_leaves_no_file(mpeg4_converted, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(mpeg4_converted, d)
    bad = ondisk.video_file(d, 0, "wrist_left")
    transcode(bad.parent, "mpeg4")  # what a stream copy of the MPEG-4 source used to write
    rrd = tmp_path / "views" / "v.rrd"
    r = _cli("view", str(d), "--save", str(rrd))
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert f"{bad}: video codec mpeg4 (MPEG-4 part 2) is not one rerun plays" in r.stderr
    assert not rrd.exists() and not any(rrd.parent.glob("*")) if rrd.parent.exists() else True


def test_a_failure_while_writing_the_rrd_leaves_no_file(mpeg4_converted, tmp_path, monkeypatch):
    import dataengine.readers.view as view

    def broken(v, rec):  # something logged, then a failure: the sink had started writing
        import rerun as rr

        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        rec.flush()
        raise RuntimeError("simulated failure half-way")

    v = view.from_dataset(mpeg4_converted, 0)
    monkeypatch.setattr(view, "log_episode", broken)
    rrd = tmp_path / "v.rrd"
    with pytest.raises(RuntimeError, match="half-way"):
        view.record(v, rrd)
    assert list(tmp_path.iterdir()) == []


# --- where the videos are ------------------------------------------------------------------------------

V21_UNDER_VIDEO = "video/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4"


@pytest.mark.slow
def test_videos_under_video_are_found_with_the_override(lerobot_src, tmp_path):
    """Files under video/ where info.json says videos/: without `source.video_path` the plan says where
    they are and what to set (one line); with it, the set converts like the original."""
    src = tmp_path / "s"
    shutil.copytree(lerobot_src, src)
    (src / "source" / "videos").rename(src / "source" / "video")
    r = _cli("plan", str(src / "contract.yaml"), "-o", str(tmp_path / "p"))
    assert r.returncode == 1, r.stderr
    hint = f'(found at video/chunk-000/observation.images.primary/episode_000000.mp4: set `source.video_path: "{V21_UNDER_VIDEO}"` in the contract)'
    s = json.loads((tmp_path / "p" / "meta" / "plan_summary.json").read_text())
    assert any("2 file(s) missing, e.g. videos/chunk-000/" in p and hint in p for p in s["problems"])
    rows = pq.read_table(tmp_path / "p" / "meta" / "manifest.parquet").to_pylist()
    assert {x["reason"] for x in rows} == {"t0_camera_missing"}
    for x in rows:  # each episode's rejection says it too
        said = [f["message"] for f in json.loads(x["findings"])]
        assert any(hint.replace("000000", x["episode_key"][-6:]) in m for m in said), said
    # the audit finds them too, reads their codec there, and its draft carries the override
    a = audit_source(src / "source")
    assert a["video_path"] == V21_UNDER_VIDEO and not [p for p in a["problems"] if "missing" in p]
    assert any(f"but at {V21_UNDER_VIDEO}" in n for n in a["notes"])
    assert {f["codec"] for f in a["streams"] if f["type"] == "video"} == {"h264"}
    draft = tmp_path / "draft.yaml"
    assert _cli("audit", str(src / "source"), "--draft-contract", str(draft)).returncode == 0
    assert yaml.safe_load(draft.read_text())["source"]["video_path"] == V21_UNDER_VIDEO
    assert len(yaml.safe_load(draft.read_text())["cameras"]) == 3
    doc = yaml.safe_load((src / "contract.yaml").read_text())
    doc["source"]["video_path"] = V21_UNDER_VIDEO
    (src / "contract.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    out = tmp_path / "o"
    r = _cli("convert", str(src / "contract.yaml"), "-o", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    assert len(ondisk.episodes(out)) == 2
    _frame_codes(out, lerobot_src, "primary")


@pytest.mark.slow
def test_a_v3_set_under_video_with_the_override(shared_data, tmp_path):
    """The real SO-101 v3.0 set with its folder renamed: the v3 fields (chunk_index, file_index) work."""
    from dataengine.base.paths import contracts_dir

    src = tmp_path / "so101"
    shutil.copytree(shared_data / "lerobot/so101_v30", src)
    (src / "videos").rename(src / "video")
    doc = yaml.safe_load((contracts_dir() / "so101_follower_v30.yaml").read_text())
    doc["source"]["files"] = [str(src)]
    doc["source"].pop("sha256", None)
    doc["source"]["revision"] = "renamed copy"
    if doc["source"]["robot"].get("urdf"):
        doc["source"]["robot"]["urdf"] = str((contracts_dir() / doc["source"]["robot"]["urdf"]).resolve())
    contract = tmp_path / "c.yaml"
    contract.write_text(yaml.safe_dump(doc, sort_keys=False))
    r = _cli("plan", str(contract), "-o", str(tmp_path / "p1"))
    rows = pq.read_table(tmp_path / "p1" / "meta" / "manifest.parquet").to_pylist()
    fix = "video/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    assert {x["reason"] for x in rows} == {"t0_camera_missing"}, r.stderr
    assert f'set `source.video_path: "{fix}"`' in json.loads(rows[0]["findings"])[0]["message"]
    doc["source"]["video_path"] = V21_UNDER_VIDEO  # v2.1's fields name nothing in a v3.0 set: said so
    contract.write_text(yaml.safe_dump(doc, sort_keys=False))
    _cli("plan", str(contract), "-o", str(tmp_path / "p2"))
    rows = pq.read_table(tmp_path / "p2" / "meta" / "manifest.parquet").to_pylist()
    said = json.loads(rows[0]["findings"])[0]["message"]
    assert "KeyError: 'episode_chunk' (the fields of a v3.0 dataset: video_key, chunk_index" in said, said
    doc["source"]["video_path"] = fix
    contract.write_text(yaml.safe_dump(doc, sort_keys=False))
    _cli("plan", str(contract), "-o", str(tmp_path / "p2"))
    rows = pq.read_table(tmp_path / "p2" / "meta" / "manifest.parquet").to_pylist()
    assert {x["reason"] for x in rows} == {"t3_stationary"}  # as the original set: its videos are found


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"video_path": "video/{video_key}/{episode:06d}.mp4"}, "unknown field(s) episode"),
        (
            {"video_path": "video/chunk-{episode_chunk:03d}/episode_{episode_index:06d}.mp4"},
            "needs {video_key}",
        ),
        (
            {"video_path": "../elsewhere/{video_key}.mp4"},
            "must be relative to the dataset and stay inside it",
        ),
        ({"video_path": "video/{video_key}.mp4", "format": "hdf5"}, "video_path is for LeRobot sources"),
    ],
)
def test_a_bad_video_path_is_a_contract_error(lerobot_src, patch, message):
    doc = yaml.safe_load((lerobot_src / "contract.yaml").read_text())
    doc["source"].update(patch)
    bad = lerobot_src / "bad_video_path.yaml"  # beside the original: its relative paths still resolve
    bad.write_text(yaml.safe_dump(doc, sort_keys=False))
    try:
        issues = check_contract_file(bad)
    finally:
        bad.unlink()
    assert any(message in i.message for i in issues), [str(i) for i in issues]


@pytest.mark.slow
def test_a_kill_while_a_copy_is_encoded_again_resumes_byte_identical(tmp_path):
    """The H.264 set with planted defects: some cuts miss a keyframe, so staged copies are encoded again
    (one codec per view). kill -9 right before and right after such a file is replaced, then the same
    `write` again: the dataset is the uninterrupted run's, byte for byte."""
    import os
    import signal

    src = tmp_path / "src"
    write_synthetic(src, SynthConfig(fmt="lerobot", episodes=6, seed=0, defects=True, width=64, height=48))
    exact_starts(src / "contract.yaml")  # cuts that miss a keyframe stay there (t3_keyframe_start off)
    planned = tmp_path / "planned"
    assert _cli("plan", str(src / "contract.yaml"), "-o", str(planned)).returncode == 0
    ref, log = tmp_path / "ref", tmp_path / "publish.log"
    shutil.copytree(planned, ref)
    env = {**os.environ, "DATAENGINE_FAULT_LOG": str(log)}
    assert _cli("write", str(ref), "--workers", "1", env=env).returncode == 0
    paths = [line.split(" ", 1)[1] for line in log.read_text().splitlines()]
    seen, again = set(), None
    for k, p in enumerate(paths, 1):  # the first staged video published a second time: encoded again
        if "/staging/episodes/" in p and p.endswith(".mp4"):
            if p in seen:
                again = k
                break
            seen.add(p)
    assert again is not None, "no copy was encoded again"
    want = {p.relative_to(ref).as_posix(): p.read_bytes() for p in ref.rglob("*") if p.is_file()}
    for point in (f"{again}:before", str(again)):
        d = tmp_path / point.replace(":", "_")
        shutil.copytree(planned, d)
        r = _cli("write", str(d), "--workers", "1", env={**os.environ, "DATAENGINE_FAULT_AT": point})
        assert r.returncode == -signal.SIGKILL, (point, r.returncode, r.stderr[-500:])
        assert _cli("write", str(d), "--workers", "1").returncode == 0
        got = {p.relative_to(d).as_posix(): p.read_bytes() for p in d.rglob("*") if p.is_file()}
        differ = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
        assert differ in ([], ["meta/manifest.parquet"]), (point, differ)
