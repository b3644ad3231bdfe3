"""What the written dataset's video may be, known below the dataset layer (the episode pipeline decides a
start that lets pass 2 copy): the codecs a stream copy may carry and the exact frame rate of a control rate.
"""

from __future__ import annotations

from fractions import Fraction

# What a stream copy may carry into the dataset: codecs that both LeRobot's loader (torchcodec or PyAV) and
# rerun's video assets decode. Anything else (MPEG-4 Part 2, HEVC, VP9, MJPEG, ...) is re-encoded to AV1.
COPY_CODECS = ("av1", "h264")


def video_rate(fps: float) -> Fraction:
    """The exact frame rate of a control rate: 30 -> 30, 12.5 -> 25/2, 29.97002997 (an NTSC contract's
    control_hz) -> 30000/1001. The encoder's time base, the packed files' offsets and stream-copy's rate
    check all use it, so timestamps stay exact over any length (no rounding to whole fps: lerobot#3177)."""
    return Fraction(fps).limit_denominator(1001)
