"""Fractional frame rates (issue 35, item 6): a 30000/1001 camera stays exact. The contract's 29.97 is read
as 30000/1001, the encoder runs at that rational rate, and the rows' timestamps, from_timestamp and
to_timestamp of a long episode packed after another one agree with the video's own presentation times:
no drift (lerobot#3177)."""

import json
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from dataengine.contract.model import ntsc_exact
from dataengine.dataset.video import encode_video, video_rate
from dataengine.synth.pattern import decode_frame, render_frame

NTSC = Fraction(30000, 1001)


@pytest.mark.parametrize(
    "written, exact",
    [
        (29.97, 30000 / 1001),
        (59.94, 60000 / 1001),
        (23.976, 24000 / 1001),
        (30, 30),
        (12.5, 12.5),
        (29.5, 29.5),
    ],
)
def test_an_ntsc_rate_written_short_is_read_as_the_exact_rate(written, exact):
    assert ntsc_exact(written) == exact
    assert video_rate(ntsc_exact(written)) == Fraction(exact).limit_denominator(1001)


def test_the_encoder_runs_at_the_exact_rational_rate(tmp_path):
    """Before: rate=int(round(fps)), so a 29.97 Hz view was written at 30 fps and drifted 1 s in 1000."""
    path = tmp_path / "v.mp4"
    frames = [render_frame(k, 64, 48) for k in range(40)]
    encode_video(path, frames, "bgr24", ntsc_exact(29.97))
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        assert Fraction(s.average_rate) == NTSC
        got = [(f.pts * f.time_base, decode_frame(f.to_ndarray(format="rgb24"))) for f in c.decode(s)]
    assert [t for t, _ in got] == [k / NTSC for k in range(40)] and [k for _, k in got] == list(range(40))


@pytest.mark.slow
def test_a_long_ntsc_episode_packed_after_another_keeps_every_timestamp_exact(shared_data, tmp_path):
    """A LeRobot v2.1 source at 30000/1001 (AV1, copied as it is) with a 150-frame episode and then a 5-minute
    one, packed into one video file per view: every row's timestamp is k * 1001 / 30000, the long episode's
    from_timestamp is the exact time of its first frame in the packed file, the frame shown at its last
    row's time is its last frame, and the validator passes."""
    from dataengine.synth.replicas import lerobot_tree, robocoin_current

    lay = robocoin_current.layout(fps=NTSC)
    episodes = [robocoin_current.episode(e, 0, s, 2, fps=NTSC)[0] for e, s in enumerate((150 / NTSC, 300.0))]
    lerobot_tree.write_v21(tmp_path / "src", lay, episodes)
    info = json.loads((tmp_path / "src/meta/info.json").read_text())
    assert info["fps"] == pytest.approx(29.97003, abs=1e-5)
    doc = yaml.safe_load(
        (
            Path(robocoin_current.__file__).parents[3] / "contracts/corpus/robocoin_split_aloha_v21.yaml"
        ).read_text()
    )
    doc["source"].update(files=[str(tmp_path / "src")], control_hz=29.97)  # as a user writes it
    doc["source"]["robot"]["urdf"] = str(shared_data / "urdf/piper/piper_description.urdf")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    r = subprocess.run([sys.executable, "-m", "dataengine.cli", "convert", str(tmp_path / "c.yaml"), "-o",
                        str(tmp_path / "out"), "--workers", "1"], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    out = tmp_path / "out"
    rows = pq.read_table(out / "meta/manifest.parquet").to_pylist()
    assert [x["status"] for x in rows] == ["retained", "retained"], [x["reason"] for x in rows]
    n = episodes[1].frames
    assert rows[1]["retained_stop"] - rows[1]["retained_start"] == n == 8991  # 300 s at 29.97
    data = pq.read_table(
        sorted((out / "data").rglob("*.parquet")), columns=["episode_index", "frame_index", "timestamp"]
    )
    mine = np.asarray(data["episode_index"]) == 1
    got, want = np.asarray(data["timestamp"])[mine], np.asarray(data["frame_index"])[mine] * 1001 / 30000
    assert len(got) == n and np.abs(got - want).max() <= np.spacing(np.float32(want.max())), "row timestamps"
    eps = pq.read_table(sorted((out / "meta/episodes").rglob("*.parquet"))).to_pylist()
    key = "observation.images.primary"
    start, stop = eps[1][f"videos/{key}/from_timestamp"], eps[1][f"videos/{key}/to_timestamp"]
    assert start == pytest.approx(150 * 1001 / 30000, abs=1e-9) and stop == pytest.approx(
        (150 + n) * 1001 / 30000, abs=1e-9
    )
    video = next((out / "videos" / key).rglob("*.mp4"))
    with av.open(str(video)) as c:
        s = c.streams.video[0]
        assert Fraction(s.average_rate) == NTSC
        times = [float(f.pts * f.time_base) for f in c.decode(s)]
        c.seek(0)
        last = [f for f in c.decode(s) if abs(float(f.pts * f.time_base) - (stop - 1001 / 30000)) < 1e-4]
    assert (
        len(times) == 150 + n
        and abs(times[150] - start) < 1e-9
        and abs(times[-1] - (stop - 1001 / 30000)) < 1e-9
    )
    (frame,) = last
    assert decode_frame(frame.to_ndarray(format="rgb24")) == n - 1  # the replica's frame index, in its pixels
    v = subprocess.run([sys.executable, "-m", "validator.cli", str(out)], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout[-3000:] + v.stderr[-2000:]
