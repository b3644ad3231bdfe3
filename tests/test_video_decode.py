"""Source frames for the written video: each camera message is decoded once, however many grid steps of
the control rate it serves, and the shared images cannot be modified by a later stage."""

import cv2
import numpy as np
import pytest

from adapters.types import ImageRef, ImageStream
from dataengine.corpus import video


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
