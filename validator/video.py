"""Video checks of one episode and view: open, count, presentation times, resolution, seeking and (for
synthetic sources) the picture content. Each file is decoded once, front to back (`Decoded`); the checks
registered at the `video` level judge that pass, in order; seeks come after."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import av
import numpy as np

from . import codec, pattern
from .registry import OURS, check, checks, run
from .report import Failure

_INHERITED: list = []


def _drop_shared_reformatter() -> None:
    """PyAV converts every frame of a thread through one shared VideoReformatter; a process forked after its
    parent converted inherits it with libswscale threads that did not survive the fork, and hangs at its
    first conversion, or when it frees it. A forked child sets it aside, never freed, and makes its own (the
    engine's dataengine.base.forksafe does the same)."""
    import sys

    local = getattr(sys.modules.get("av.video.frame"), "_thread_local", None)
    if local is not None and getattr(local, "reformatter", None) is not None:
        _INHERITED.append(local.reformatter)
        local.reformatter = None


os.register_at_fork(after_in_child=_drop_shared_reformatter)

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


@dataclass
class Decoded:
    """What one pass over an episode's frames found: the first of each kind of defect, and what the later
    checks compare with (thumbnails, the pictures at the seek targets, the synthetic codes)."""

    n: int = 0
    error: str | None = None  # why decoding stopped early
    not_key: float | None = None  # the first frame's time, when it is no keyframe
    bad_pts: tuple | None = None  # (frame, expected s, got s)
    bad_res: tuple | None = None  # (frame, declared (h, w), decoded (h, w))
    bad_tint: tuple | None = None  # synthetic: (frame, the view its tint says)
    black: tuple | None = None  # (frame, max luma, luma std)
    codes: list[int] = field(default_factory=list)
    thumbs: list[np.ndarray] = field(default_factory=list)
    signatures: dict[int, np.ndarray] = field(default_factory=dict)


@dataclass
class VideoRun:
    """One episode and view: the file, what it must hold, and the checks' findings."""

    path: Path
    rel: str
    view: str
    rows: int
    fps: float
    from_ts: float
    shape: tuple[int, int] | None
    synthetic: bool
    rng: np.random.Generator  # the episode's, shared by its views in turn
    dataset: str
    episode: int
    moving: np.ndarray | None  # (rows - 1,) bool: the state changes between rows k and k+1
    res: VideoResult = field(default_factory=VideoResult)
    container: av.container.InputContainer | None = None
    targets: list[int] = field(default_factory=list)  # the frames seeking must reproduce

    @property
    def stream(self):
        return self.container.streams.video[0]

    def ran(self, check: str) -> None:
        self.res.checked[check] = self.res.checked.get(check, 0) + 1

    def fail(self, check: str, where: str, expected, actual, message: str = "") -> None:
        self.res.failures.append(
            Failure(check, self.dataset, self.episode, where, str(expected), str(actual), message)
        )

    @cached_property
    def decoded(self) -> Decoded:
        return _decode(self)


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
    kind: str = OURS,
) -> VideoResult:
    v = VideoRun(path, rel, view, rows, fps, from_ts, shape, synthetic, rng, dataset, episode, moving)
    try:
        run(checks("video", kind), v)
    finally:
        if v.container is not None:
            v.container.close()
    return v.res


def _decode(v: VideoRun) -> Decoded:
    """Every frame of the episode, once: a packed file from the episode's first frame (a keyframe) to the
    next episode's."""
    d = Decoded()
    container, stream = v.container, v.stream
    end = v.from_ts + v.rows / v.fps - PTS_TOL_S  # the next episode of a packed file starts here
    try:
        if v.from_ts > 0:  # a packed file: start at the episode's first frame, a keyframe
            container.seek(int(round(v.from_ts / stream.time_base)), stream=stream, backward=True)
        for frame in container.decode(stream):
            t = float(frame.time) if frame.time is not None else float("nan")
            if t < v.from_ts - PTS_TOL_S:
                continue  # an earlier episode's frame, decoded on the way from the keyframe
            if t >= end and d.n > 0:
                break
            _look_at(v, d, frame, t)
            d.n += 1
    except Exception as e:  # a truncated or corrupt file stops decoding
        d.error = f"decoding stopped after {d.n} frames: {type(e).__name__}: {e}"
    return d


def _look_at(v: VideoRun, d: Decoded, frame, t: float) -> None:
    """Frame d.n of the episode, presented at t: the first defect of each kind, and what later checks need."""
    n = d.n
    if n == 0 and not frame.key_frame:
        d.not_key = t
    expected = v.from_ts + n / v.fps
    if d.bad_pts is None and not abs(t - expected) <= PTS_TOL_S:
        d.bad_pts = (n, expected, t)
    if v.shape is not None and d.bad_res is None and (frame.height, frame.width) != v.shape:
        d.bad_res = (n, v.shape, (frame.height, frame.width))
    if v.synthetic:
        y, u, w = _yuv_planes(frame)
        d.codes.append(pattern.read_code(y))
        tv = pattern.tint_view(y, u, w)
        if d.bad_tint is None and tv != v.view:
            d.bad_tint = (n, tv)
    if n in v.targets:
        d.signatures[n] = _signature(frame)
    # every 16th pixel: black, flat and frozen concern the whole picture
    y = _luma(frame)[::4, ::4]
    if d.black is None and (y.max() <= BLACK_LUMA or y.std() < FLAT_STD):
        d.black = (n, int(y.max()), float(y.std()))
    d.thumbs.append(y[:: max(1, y.shape[0] // 16), :: max(1, y.shape[1] // 16)][:16, :16].astype(np.float32))


# --- the checks, in the report's order ---


@check("video.open", level="video", reads="the video file's container")
def video_opens(v: VideoRun) -> bool:
    v.ran("video.open")
    try:
        v.container = av.open(str(v.path))
    except Exception as e:
        v.fail("video.open", v.rel, "a video file that opens", f"{type(e).__name__}: {e}")
        return False
    if len(v.container.streams.video) != 1:
        v.fail("video.open", v.rel, "one video stream", f"{len(v.container.streams.video)}")
        return False
    v.res.codec = codec.of_stream(v.stream)
    # drawn only once the file opens: the next view's targets depend on it
    v.targets = sorted({int(k) for k in v.rng.integers(0, max(v.rows, 1), SEEKS)}) if v.rows else []
    return True


@check("video.frames", level="video", reads="every decoded frame")
def frame_count(v: VideoRun) -> None:
    d = v.decoded
    v.ran("video.frames")
    if d.error or d.n != v.rows:
        v.fail("video.frames", v.rel, f"{v.rows} frames", f"{d.n}", d.error or "")


@check("video.black", level="video", reads="each frame's luma, every 4th pixel")
def black_frame(v: VideoRun) -> None:
    v.ran("video.black")
    if v.decoded.black is not None:
        k, mx, sd = v.decoded.black
        v.fail(
            "video.black",
            f"{v.rel} frame {k}",
            "a picture",
            f"a black or flat frame (max luma {mx}, std {sd:.2f})",
        )


@check("video.frozen", level="video", reads="16x16 luma thumbnails, and whether the state moves")
def frozen_camera(v: VideoRun) -> None:
    v.ran("video.frozen")
    frozen = _frozen_span(v.decoded.thumbs, v.moving)
    if frozen is not None:
        a, b = frozen
        v.fail(
            "video.frozen",
            f"{v.rel} frames {a}..{b}",
            "a picture that changes while the robot moves",
            f"{b - a + 1} frames alike",
        )


@check("video.seek", level="video", reads="the first frame's keyframe flag")
def starts_on_keyframe(v: VideoRun) -> None:
    v.ran("video.seek")
    if v.decoded.not_key is not None:
        v.fail(
            "video.seek",
            f"{v.rel} frame 0",
            "a keyframe (an episode starts on one)",
            f"a frame at {v.decoded.not_key:.6f} s",
        )


@check("video.pts", level="video", reads="each frame's presentation time")
def presentation_times(v: VideoRun) -> None:
    v.ran("video.pts")
    if v.decoded.bad_pts:
        k, e, t = v.decoded.bad_pts
        v.fail("video.pts", f"{v.rel} frame {k}", f"{e:.6f} s", f"{t:.6f} s")


@check("video.resolution", level="video", reads="each frame's height and width")
def resolution(v: VideoRun) -> None:
    if v.shape is None:
        return
    v.ran("video.resolution")
    if v.decoded.bad_res:
        k, e, a = v.decoded.bad_res
        v.fail("video.resolution", f"{v.rel} frame {k}", f"{e[0]}x{e[1]} (HxW)", f"{a[0]}x{a[1]}")


@check("video.content", level="video", kinds=(OURS,), reads="synthetic frames' code blocks and tint")
def synthetic_content(v: VideoRun) -> None:
    if not v.synthetic:
        return
    v.ran("video.content")
    d = v.decoded
    c = np.asarray(d.codes)
    back = np.flatnonzero(np.diff(c) < 0) if len(c) > 1 else []
    if d.bad_tint:
        v.fail(
            "video.content", f"{v.rel} frame {d.bad_tint[0]}", f"the {v.view} tint", f"{d.bad_tint[1]} tint"
        )
    elif len(back):
        k = int(back[0]) + 1
        v.fail(
            "video.content", f"{v.rel} frame {k}", f"code >= {c[k - 1]}", f"{c[k]}", "picture order goes back"
        )
    v.res.codes = c


@check("video.seek", level="video", reads="random frames, sought and decoded again")
def random_seeks(v: VideoRun) -> None:
    d = v.decoded
    for k in v.targets:
        if k >= d.n or k not in d.signatures:
            continue
        v.ran("video.seek")
        got = _seek(v.container, v.stream, v.from_ts + k / v.fps)
        if got is None:
            v.fail("video.seek", f"{v.rel} frame {k}", "a frame after seeking", "none")
        elif not np.array_equal(_signature(got), d.signatures[k]):
            v.fail("video.seek", f"{v.rel} frame {k}", "the sequentially decoded picture", "another picture")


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
