"""Video checks of one episode and view: open, count, presentation times, resolution, seeking and (for
synthetic sources) the picture content. Each file is decoded once, front to back; seeks come after."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import av
import numpy as np

from . import codec, pattern
from .report import Failure

SEEKS = 3  # random frames per episode and view
PTS_TOL_S = 1e-4
BLACK_LUMA = 20  # limited-range black is 16: a frame no brighter than this shows nothing
FLAT_STD = 1.0  # or one this flat (a lens cap, an unplugged camera's grey)
FROZEN_FRAMES = 30  # consecutive pictures alike for this long ...
FROZEN_DIFF = 0.25  # ... (mean absolute luma change of a 16x16 thumbnail below this) while the robot moves


@dataclass
class VideoResult:
    checked: dict[str, int] = field(default_factory=dict)
    failures: list[Failure] = field(default_factory=list)
    codes: np.ndarray | None = None  # synthetic: the code of every frame
    codec: str | None = None  # what the file holds (FFmpeg's name), for the caller to judge


def _signature(frame) -> np.ndarray:
    return frame.to_ndarray(format="yuv420p")[::2, ::2].copy()


def check_video(
    path: Path,
    rel: str,
    view: str,
    rows: int,
    fps: float,
    from_ts: float,
    shape: tuple[int, int] | None,
    synthetic: bool,
    rng: np.random.Generator,
    dataset: str,
    episode: int,
    moving: np.ndarray | None = None,  # (rows - 1,) bool: the state changes between rows k and k+1
) -> VideoResult:
    res = VideoResult()

    def ran(check: str) -> None:
        res.checked[check] = res.checked.get(check, 0) + 1

    def fail(check: str, where: str, expected, actual, message: str = "") -> None:
        res.failures.append(Failure(check, dataset, episode, where, str(expected), str(actual), message))

    ran("video.open")
    try:
        container = av.open(str(path))
    except Exception as e:
        fail("video.open", rel, "a video file that opens", f"{type(e).__name__}: {e}")
        return res
    with container:
        if len(container.streams.video) != 1:
            fail("video.open", rel, "one video stream", f"{len(container.streams.video)}")
            return res
        stream = container.streams.video[0]
        res.codec = codec.of_stream(stream)
        targets = sorted({int(k) for k in rng.integers(0, max(rows, 1), SEEKS)}) if rows else []
        signatures: dict[int, np.ndarray] = {}
        codes: list[int] = []
        bad_pts = bad_res = bad_tint = None
        black, thumbs = None, []
        n = 0
        error = None
        not_key = None
        end = from_ts + rows / fps - PTS_TOL_S  # the next episode of a packed file starts here
        try:
            if from_ts > 0:  # a packed file: start at the episode's first frame, a keyframe
                container.seek(int(round(from_ts / stream.time_base)), stream=stream, backward=True)
            for frame in container.decode(stream):
                t = float(frame.time) if frame.time is not None else float("nan")
                if t < from_ts - PTS_TOL_S:
                    continue  # an earlier episode's frame, decoded on the way from the keyframe
                if t >= end and n > 0:
                    break
                if n == 0 and not frame.key_frame:
                    not_key = t
                expected = from_ts + n / fps
                if bad_pts is None and not abs(t - expected) <= PTS_TOL_S:
                    bad_pts = (n, expected, t)
                if shape is not None and bad_res is None and (frame.height, frame.width) != shape:
                    bad_res = (n, shape, (frame.height, frame.width))
                if synthetic:
                    y, u, v = _yuv_planes(frame)
                    codes.append(pattern.read_code(y))
                    tv = pattern.tint_view(y, u, v)
                    if bad_tint is None and tv != view:
                        bad_tint = (n, tv)
                if n in targets:
                    signatures[n] = _signature(frame)
                # every 16th pixel: black, flat and frozen concern the whole picture
                y = _luma(frame)[::4, ::4]
                if black is None and (y.max() <= BLACK_LUMA or y.std() < FLAT_STD):
                    black = (n, int(y.max()), float(y.std()))
                thumbs.append(
                    y[:: max(1, y.shape[0] // 16), :: max(1, y.shape[1] // 16)][:16, :16].astype(np.float32)
                )
                n += 1
        except Exception as e:  # a truncated or corrupt file stops decoding
            error = f"decoding stopped after {n} frames: {type(e).__name__}: {e}"
        ran("video.frames")
        if error or n != rows:
            fail("video.frames", rel, f"{rows} frames", f"{n}", error or "")
        ran("video.black")
        if black is not None:
            k, mx, sd = black
            fail(
                "video.black",
                f"{rel} frame {k}",
                "a picture",
                f"a black or flat frame (max luma {mx}, std {sd:.2f})",
            )
        ran("video.frozen")
        frozen = _frozen_span(thumbs, moving)
        if frozen is not None:
            a, b = frozen
            fail(
                "video.frozen",
                f"{rel} frames {a}..{b}",
                "a picture that changes while the robot moves",
                f"{b - a + 1} frames alike",
            )
        ran("video.seek")
        if not_key is not None:
            fail(
                "video.seek",
                f"{rel} frame 0",
                "a keyframe (an episode starts on one)",
                f"a frame at {not_key:.6f} s",
            )
        ran("video.pts")
        if bad_pts:
            k, e, t = bad_pts
            fail("video.pts", f"{rel} frame {k}", f"{e:.6f} s", f"{t:.6f} s")
        if shape is not None:
            ran("video.resolution")
            if bad_res:
                k, e, a = bad_res
                fail("video.resolution", f"{rel} frame {k}", f"{e[0]}x{e[1]} (HxW)", f"{a[0]}x{a[1]}")
        if synthetic:
            ran("video.content")
            c = np.asarray(codes)
            back = np.flatnonzero(np.diff(c) < 0) if len(c) > 1 else []
            if bad_tint:
                fail("video.content", f"{rel} frame {bad_tint[0]}", f"the {view} tint", f"{bad_tint[1]} tint")
            elif len(back):
                k = int(back[0]) + 1
                fail(
                    "video.content",
                    f"{rel} frame {k}",
                    f"code >= {c[k - 1]}",
                    f"{c[k]}",
                    "picture order goes back",
                )
            res.codes = c
        for k in targets:
            if k >= n or k not in signatures:
                continue
            ran("video.seek")
            got = _seek(container, stream, from_ts + k / fps)
            if got is None:
                fail("video.seek", f"{rel} frame {k}", "a frame after seeking", "none")
            elif not np.array_equal(_signature(got), signatures[k]):
                fail("video.seek", f"{rel} frame {k}", "the sequentially decoded picture", "another picture")
    return res


def _luma(frame) -> np.ndarray:
    """The luma plane without a colour conversion (decoders give yuv420p here)."""
    if frame.format.name.startswith("yuv"):
        return _plane(frame.planes[0])
    return frame.to_ndarray(format="gray")


def _yuv_planes(frame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Y, U and V of a yuv420p frame as views of its planes (no copy of the picture); other formats
    through PyAV's conversion."""
    if frame.format.name != "yuv420p":
        return pattern.planes(frame.to_ndarray(format="yuv420p"), frame.height, frame.width)
    y, u, v = (_plane(p) for p in frame.planes)
    return y, u, v


def _plane(p) -> np.ndarray:
    """One plane of a decoded frame as an (height, width) view of its buffer (rows padded to line_size)."""
    return np.frombuffer(p, np.uint8, count=p.line_size * p.height).reshape(p.height, p.line_size)[
        :, : p.width
    ]


def _frozen_span(thumbs: list[np.ndarray], moving: np.ndarray | None) -> tuple[int, int] | None:
    """The first run of FROZEN_FRAMES pictures alike over which the state mostly moves."""
    if moving is None or len(thumbs) < FROZEN_FRAMES:
        return None
    alike = (np.abs(np.diff(np.stack(thumbs), axis=0)).mean(axis=(1, 2)) < FROZEN_DIFF).tolist()
    run = 0
    for k, same in enumerate(alike):
        run = run + 1 if same else 0
        if run >= FROZEN_FRAMES - 1:
            a = k + 1 - run
            if k < len(moving) and moving[a : k + 1].mean() > 0.5:
                return a, k + 1
    return None


def _seek(container, stream, t: float):
    target = int(round(t / stream.time_base))
    try:
        container.seek(target, stream=stream, backward=True, any_frame=False)
        for frame in container.decode(stream):
            if frame.pts is None:
                continue
            if frame.pts >= target - 1:
                return frame if abs(frame.pts - target) <= 1 else None
    except Exception:
        return None
    return None
