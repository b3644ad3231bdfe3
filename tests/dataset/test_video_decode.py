"""Source frames for the written video: each camera message is decoded once, however many grid steps of
the control rate it serves, and the shared images cannot be modified by a later stage."""

import cv2
import numpy as np
import pytest

from adapters.types import ImageRef, ImageStream
from dataengine.dataset import video


def _stream(n: int, encoding: str = "jpeg") -> ImageStream:
    frames = []
    for k in range(n):
        img = np.full((24, 32, 3), 10 * k, dtype=np.uint8)
        ok, buf = cv2.imencode(".png" if encoding == "png" else ".jpg", img)
        assert ok
        frames.append(ImageRef(encoding=encoding, data=buf.tobytes(), index=k))
    return ImageStream("cam", None, np.arange(n, dtype=np.int64), frames)


@pytest.mark.parametrize("encoding", ["jpeg", "png"])
def test_a_message_serving_several_steps_is_decoded_once(monkeypatch, encoding):
    calls = []
    real = cv2.imdecode
    monkeypatch.setattr(cv2, "imdecode", lambda *a: calls.append(1) or real(*a))
    # 15 Hz camera on a 25 Hz grid: positions repeat
    positions = np.array([0, 0, 1, 1, 2, 3, 3, 4, 5, 5])
    frames, fmt = video.decode_frames(_stream(6, encoding), positions)
    assert len(calls) == 6 and len(frames) == 10 and fmt == "bgr24"
    for img, p in zip(frames, positions, strict=True):
        assert abs(int(img.mean()) - 10 * p) <= 2  # each step gets its own message's image
    assert frames[0] is frames[1]
    with pytest.raises(ValueError):  # shared between steps: read-only
        frames[0][0, 0, 0] = 1


def test_raw_frames_are_laid_out_once_per_message():
    img = np.arange(24 * 32 * 3, dtype=np.uint8).reshape(24, 32, 3)
    refs = [
        ImageRef("raw", img.tobytes(), index=k, pixel_format="rgb8", width=32, height=24) for k in range(2)
    ]
    frames, fmt = video.decode_frames(ImageStream("cam", None, np.arange(2), refs), np.array([1, 1, 0]))
    assert fmt == "rgb24" and len(frames) == 3 and frames[0] is frames[1]
    np.testing.assert_array_equal(frames[2], img)


def test_an_undecodable_message_names_its_stream_and_frame():
    s = _stream(3)
    s.frames[2] = ImageRef("jpeg", b"not a jpeg", index=2)
    with pytest.raises(ValueError, match="cam: frame 2"):
        video.decode_frames(s, np.array([0, 2, 2]))


def test_the_encoder_thread_count_does_not_change_the_bitstream(tmp_path):
    # the writer gives each episode's encoder cores // workers threads: outputs must not depend on it
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(12)]
    for threads in (0, 1, 2):
        video.encode_video(tmp_path / f"{threads}.mp4", frames, "rgb24", 25.0, threads)
    data = {(tmp_path / f"{t}.mp4").read_bytes() for t in (0, 1, 2)}
    assert len(data) == 1


def test_threads_per_unit_splits_the_cores_between_the_units_that_run_at_once(monkeypatch):
    from dataengine.base import executors

    monkeypatch.setattr(executors, "default_workers", lambda: 16)
    split = executors.threads_per_unit
    assert split("local", None, 1000) == 1  # one worker per core: one encoder thread each
    assert split("local", 1, 1000) == 16  # one worker: its encoder takes every core
    assert split("local", 4, 1000) == 4
    assert split("local", 16, 2) == 8  # two episodes left: each may use half the machine
    assert split("local", 32, 1000) == 1
    assert split("ray", None, 1000) == 1  # a Ray task holds one CPU


def test_the_decoder_thread_count_does_not_change_the_frames_or_the_camera_checks(tmp_path):
    """Pass 2 decodes on the unit's thread budget (one thread on a full node): the frames it checks and
    encodes must be the same whatever the budget, and so must the verdict on a frozen copy."""
    from dataengine.passes.episode_writer import FROZEN_FRAMES, copied_camera_problem

    n = FROZEN_FRAMES + 10
    rng = np.random.default_rng(1)
    moving = [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(n)]
    frozen = moving[:4] + [moving[4]] * (n - 4)
    for name, frames in (("moving", moving), ("frozen", frozen)):
        video.encode_video(tmp_path / f"{name}.mp4", frames, "rgb24", 25.0, 1)
        refs = [
            ImageRef("video", file=str(tmp_path / f"{name}.mp4"), index=k, timestamp_s=k / 25)
            for k in range(n)
        ]
        ns = np.arange(n, dtype=np.int64) * 40_000_000
        stream = ImageStream("cam", ns, ns, refs)
        decoded = {t: video.decode_frames(stream, np.arange(n), threads=t)[0] for t in (0, 1, 2)}
        assert all(np.array_equal(a, b) for a, b in zip(decoded[0], decoded[1], strict=True))
        assert all(np.array_equal(a, b) for a, b in zip(decoded[0], decoded[2], strict=True))
        still = np.ones(n - 1, dtype=bool)
        verdicts = {t: copied_camera_problem(tmp_path / f"{name}.mp4", still, t) for t in (0, 1, 2)}
        assert len(set(verdicts.values())) == 1, verdicts
        assert (verdicts[1] is not None and verdicts[1][0] == "t0_camera_frozen") == (name == "frozen"), (
            verdicts
        )


def _loaded_before_the_unit(module: str) -> bool:
    import sys

    return module in sys.modules


def test_a_local_pool_inherits_the_modules_its_units_import():
    """run_units(preload=...) imports them in the driver before forking, so no worker imports them again.
    `tomllib` stands in for PyAV or pinocchio: a module nothing here imports by itself."""
    import subprocess
    import sys

    code = (
        "from dataengine.base.executors import run_units\n"
        "from tests.dataset.test_video_decode import _loaded_before_the_unit as f\n"
        "units = [('tomllib',)] * 4\n"
        "print(list(run_units(f, units, workers=2)), list(run_units(f, units, workers=2, preload=('tomllib',))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == str([False] * 4) + " " + str([True] * 4), out


def _reference_black_or_flat(f: np.ndarray) -> bool:
    g = f.mean(axis=2)
    return bool(g.max() <= 20 or g.std() < 1.0)


def test_the_cheap_black_and_flat_tests_decide_exactly_as_the_full_frame_would():
    # camera_problem clears most frames from a 64th of their pixels: on frames built to sit on the
    # thresholds (grey exactly 20, one bright pixel, a faint texture the stride misses) it must agree
    # with the full-frame definition every time
    from dataengine.passes.episode_writer import camera_problem

    rng = np.random.default_rng(1)
    cases = []
    blue = np.zeros((48, 64, 3), np.uint8)
    blue[..., 0] = 60  # grey 20: black, though a channel reaches 60
    cases.append(blue)
    dark = np.full((48, 64, 3), 5, np.uint8)
    dark[10, 13] = 255  # one bright pixel off the 4x4 stride: not black (max), flat (std < 1)?
    cases.append(dark)
    sparse = np.full((48, 64, 3), 128, np.uint8)
    sparse[1::4, 1::4] = 200  # texture only between the sampled pixels
    cases.append(sparse)
    faint = np.full((48, 64, 3), 128, np.uint8)
    faint[3::8, 5::8] = 140  # a faint texture the 8x8 stride misses entirely
    cases.append(faint)
    for scale in (0.2, 0.6, 1.0, 1.5, 3.0, 6.0, 8.0, 9.0, 12.0):
        cases.append(np.clip(128 + rng.normal(0, scale, (48, 64, 3)), 0, 255).astype(np.uint8))
    for level in (18, 20, 21, 25):
        cases.append(np.clip(level + rng.normal(0, 3, (48, 64, 3)), 0, 255).astype(np.uint8))
    verdicts = []
    for f in cases:
        got = camera_problem([f], np.zeros(0, dtype=bool))
        assert (got is not None) == _reference_black_or_flat(f), f
        verdicts.append(got is not None)
    assert any(verdicts) and not all(verdicts)  # the cases sit on both sides


def _encode_each_frame_afresh(path, frames, fmt, fps):
    """The plain PyAV loop: every grid step its own frame, converted by the encoder itself."""
    import av

    from dataengine.dataset.format import VIDEO

    h, w = frames[0].shape[:2]
    with av.open(str(path), "w", format="mp4") as c:
        s = c.add_stream(VIDEO["codec"], rate=int(fps))
        s.width, s.height, s.pix_fmt = w - w % 2, h - h % 2, VIDEO["pix_fmt"]
        s.codec_context.gop_size = VIDEO["gop"]
        s.options = {"crf": VIDEO["crf"], "preset": VIDEO["preset"], "svtav1-params": "lp=1"}
        for img in frames:
            vf = av.VideoFrame.from_ndarray(np.ascontiguousarray(img[: h - h % 2, : w - w % 2]), format=fmt)
            for p in s.encode(vf):
                c.mux(p)
        for p in s.encode():
            c.mux(p)


@pytest.mark.parametrize("size", [(48, 64), (49, 65)])
def test_a_frame_serving_several_steps_is_converted_once_and_encodes_the_same_bytes(tmp_path, size):
    rng = np.random.default_rng(1)
    images = []
    for _ in range(6):
        img = rng.integers(0, 255, (*size, 3), dtype=np.uint8)
        img.flags.writeable = False
        images.append(img)
    frames = [images[k] for k in (0, 0, 1, 1, 2, 3, 3, 4, 5, 5, 5)]  # 15 Hz under 25 Hz, and a stall
    video.encode_video(tmp_path / "ours.mp4", frames, "bgr24", 25.0, 1)
    _encode_each_frame_afresh(tmp_path / "plain.mp4", [f.copy() for f in frames], "bgr24", 25.0)
    assert (tmp_path / "ours.mp4").read_bytes() == (tmp_path / "plain.mp4").read_bytes()
    import av

    with av.open(str(tmp_path / "ours.mp4")) as c:
        pts = [f.pts for f in c.decode(video=0)]
    assert len(pts) == len(frames) and pts == sorted(set(pts))  # one picture per step, in order


def encode_and_decode(path: str) -> int:
    """Runs in a pool worker: every pixel conversion the engine makes (encode: RGB to YUV; decode: back)."""
    from pathlib import Path

    frames = [np.full((48, 64, 3), 40 * k, dtype=np.uint8) for k in range(4)]
    video.encode_video(Path(path), frames, "rgb24", 25.0, 1)
    return len(video.decode_frames(_file_stream(Path(path)), np.arange(4))[0])


def _file_stream(path) -> ImageStream:
    frames = [ImageRef(encoding="video", file=str(path), index=k, timestamp_s=k / 25.0) for k in range(4)]
    return ImageStream("cam", None, np.arange(4, dtype=np.int64), frames)


def test_pixel_conversions_in_the_driver_leave_a_forked_pool_working(tmp_path):
    """PyAV converts every frame of a thread through one shared reformatter; a pool forked after the driver
    converted (`--workers 1` before, a notebook, the loader before its workers fork) inherited it with
    libswscale threads that did not survive the fork, and every worker hung at its first conversion
    (dataengine.base.forksafe). The driver here converts as the engine does and as a user's own code
    does, then a forked pool encodes and decodes. In a subprocess with a generous guard: a regression fails
    instead of hanging the run."""
    import subprocess
    import sys

    code = (
        "import av, numpy as np\n"
        "from dataengine.base.executors import run_units\n"
        "from tests.dataset.test_video_decode import encode_and_decode as f\n"
        f"f({str(tmp_path / 'driver.mp4')!r})\n"
        "av.VideoFrame.from_ndarray(np.zeros((48, 64, 3), np.uint8), format='rgb24').to_ndarray(format='gray')\n"
        f"print(list(run_units(f, [({str(tmp_path)!r} + f'/w{{k}}.mp4',) for k in range(4)], workers=2)))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-800:]
    assert r.stdout.strip() == str([4] * 4)
