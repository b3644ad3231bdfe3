"""Frame-exact video access with PyAV: the frame at an index, or many frames in one forward pass.

Seeking goes to the keyframe at or before the target, then decodes forward to the frame whose pts is the
first at or after the target time, which is exact for constant-frame-rate files without open GOPs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


class VideoError(Exception):
    pass


def codec_name(stream) -> str:
    """The stream's codec as FFmpeg names the format ("av1", "h264", "mpeg4"), not the decoder PyAV picked
    for it ("libdav1d"): what LeRobot's info.json means by `video.codec`."""
    return stream.codec_context.codec.canonical_name


def codec_long_name(codec: str) -> str:
    """ "MPEG-4 part 2" for "mpeg4": says which of the similarly named formats it is."""
    import av

    try:
        return av.codec.Codec(codec, "r").long_name
    except (ValueError, av.error.FFmpegError):
        return codec


def file_codec(path: str | Path) -> tuple[str, str]:
    """(codec, pix_fmt) of a video file's first video stream, read from the container (nothing decoded)."""
    import av

    try:
        with av.open(str(path)) as c:
            if not c.streams.video:
                raise VideoError(f"{path}: no video stream")
            s = c.streams.video[0]
            return codec_name(s), str(s.codec_context.pix_fmt)
    except (OSError, av.error.FFmpegError) as e:
        raise VideoError(f"{path}: cannot open video: {e}") from None


def decoder_threads(stream, threads: int = 0) -> None:
    """Frame and slice threads on `threads` threads (0: FFmpeg's choice), or none at all for 1."""
    stream.codec_context.thread_count = threads
    if threads != 1:
        stream.thread_type = "AUTO"


class VideoReader:
    def __init__(self, path: str | Path, threads: int = 0):
        """`threads`: the decoder's; 0 lets FFmpeg choose (every core). A worker that shares the machine
        with one worker per core passes 1: dav1d then spends a third less CPU per frame."""
        import av

        self.path = Path(path)
        try:
            self._c = av.open(str(self.path))
        except (OSError, av.error.FFmpegError) as e:
            raise VideoError(f"{self.path}: cannot open video: {e}") from None
        if not self._c.streams.video:
            raise VideoError(f"{self.path}: no video stream")
        self._s = self._c.streams.video[0]
        decoder_threads(self._s, threads)

    @property
    def fps(self) -> float:
        return float(self._s.average_rate or self._s.guessed_rate)

    @property
    def size(self) -> tuple[int, int]:
        return self._s.codec_context.width, self._s.codec_context.height

    @property
    def codec(self) -> str:
        return codec_name(self._s)

    @property
    def frame_count(self) -> int:
        """Frames counted by demuxing packets (no decoding): exact, unlike the container's estimate."""
        import av

        with av.open(str(self.path)) as c:
            return sum(1 for p in c.demux(c.streams.video[0]) if p.size)

    def close(self) -> None:
        self._c.close()

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.close()

    def frame_at_time(self, t_s: float, fmt: str = "rgb24") -> np.ndarray:
        s = self._s
        target = int(round(t_s / s.time_base))
        self._c.seek(target, stream=s, backward=True, any_frame=False)
        for f in self._c.decode(s):
            if f.pts is not None and f.pts >= target - 1:  # 1-tick slack for rounded timestamps
                return f.to_ndarray(format=fmt)
        raise VideoError(f"{self.path}: no frame at {t_s:.4f} s")

    def frame_at(
        self, index: int, from_timestamp_s: float = 0.0, fps: float | None = None, fmt: str = "rgb24"
    ) -> np.ndarray:
        return self.frame_at_time(from_timestamp_s + index / (fps or self.fps), fmt)

    def frames(self, times_s: list[float], fmt: str = "rgb24") -> list[np.ndarray]:
        """Frames at increasing times with one seek and a forward decode."""
        if not times_s:
            return []
        s = self._s
        targets = [int(round(t / s.time_base)) for t in times_s]
        self._c.seek(targets[0], stream=s, backward=True, any_frame=False)
        out, k = [], 0
        for f in self._c.decode(s):
            while k < len(targets) and f.pts is not None and f.pts >= targets[k] - 1:
                out.append(f.to_ndarray(format=fmt))
                k += 1
            if k == len(targets):
                break
        if k < len(targets):
            raise VideoError(f"{self.path}: video ends before {times_s[k]:.4f} s")
        return out
