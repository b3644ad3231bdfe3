"""validator.mp4: the longest keyframe run read from an MP4's sample table equals the one counted over its
packets, on real fixtures and on files with known keyframe spacing; a file the table cannot answer for
gives None (the validator then demuxes)."""

from pathlib import Path

import av
import numpy as np
import pytest

from validator.codec import demuxed_keyframe_run
from validator.mp4 import longest_keyframe_run


def _encode(path: Path, codec: str, gop: int, n: int) -> Path:
    with av.open(str(path), "w", format="mp4") as c:
        s = c.add_stream(codec, rate=25)
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
        s.codec_context.gop_size = gop
        s.options = {"svtav1-params": "lp=1"} if codec == "libsvtav1" else {"bframes": "0"}
        rng = np.random.default_rng(gop)
        for _ in range(n):
            img = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
            for p in s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return path


def _demuxed(path: Path) -> int:
    with av.open(str(path)) as c:
        return demuxed_keyframe_run(c)


@pytest.mark.parametrize("codec,gop", [("libsvtav1", 2), ("libsvtav1", 1), ("libx264", 7)])
def test_the_sample_table_gives_the_packets_keyframe_run(tmp_path, codec, gop):
    f = _encode(tmp_path / "v.mp4", codec, gop, 23)
    assert longest_keyframe_run(f) == _demuxed(f)


def test_the_fixtures_agree_with_their_packets(shared_data):
    files = sorted(shared_data.rglob("*.mp4"))[:12]
    if not files:
        pytest.skip("no mp4 among the fixtures")
    for f in files:
        assert longest_keyframe_run(f) == _demuxed(f), f


def test_a_file_the_table_cannot_answer_for_gives_none(tmp_path):
    f = _encode(tmp_path / "v.mp4", "libsvtav1", 2, 10)
    (tmp_path / "cut.mp4").write_bytes(f.read_bytes()[:40])  # the header cut inside the first box
    (tmp_path / "text.mp4").write_text("not a video")
    assert longest_keyframe_run(tmp_path / "cut.mp4") is None
    assert longest_keyframe_run(tmp_path / "text.mp4") is None
    assert longest_keyframe_run(tmp_path / "missing.mp4") is None
