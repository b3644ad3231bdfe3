"""One retained episode's files, written into the staging area by a worker: its rows as a parquet file and
one AV1 (or stream-copied) video per view. Packing (`packing`) later concatenates staged episodes into the
dataset's files; the done record (`resume`) written last says the staged files are complete."""

from __future__ import annotations

import errno
import io
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from adapters.types import EpisodeRef
from dataengine.base.atomic import OutputError, sha256_file, write_bytes
from dataengine.base.errors import EngineError
from dataengine.contract.thresholds import how_to_tune
from dataengine.core.layout import canonical_layout
from dataengine.dataset import format as fmt
from dataengine.dataset.resume import DoneRecord, StagedPart, staged_dir, write_done
from dataengine.dataset.video import concat, decode_frames, encode_video, probe, stream_copy
from dataengine.episode.pipeline import process
from dataengine.passes.rows import rows_table
from dataengine.passes.stage_keys import data_key, view_keys


@dataclass(frozen=True, slots=True)
class Placement:
    """Where a retained episode goes, decided from the manifest alone (so independent of workers and order),
    and what decides its content: another contract or another cut is another episode."""

    uid: str
    source: str
    episode_key: str
    episode_index: int
    from_index: int
    task_index: int
    retained: tuple[int, int]
    contract_sha256: str

    @property
    def length(self) -> int:
        return self.retained[1] - self.retained[0]


@dataclass(frozen=True)
class EpisodeUnit:
    """A worker's task: stage one episode."""

    out: str
    contract_path: str
    ref: EpisodeRef
    placement: Placement
    encoder_threads: int = 1  # the AV1 encoder's and video decoders' threads (executors.threads_per_unit)
    encode: tuple[str, ...] = ()  # video keys to encode even where a copy is possible (one codec per view)
    preset: str = fmt.VIDEO["preset"]  # the SVT-AV1 preset of our encodes (`write --video-preset`)


@dataclass(frozen=True)
class Staged:
    placement: Placement
    record: DoneRecord


@dataclass(frozen=True)
class Unreadable:
    """The source failed to read where pass 1 did not look: the episode is rejected, not the run."""

    placement: Placement
    message: str
    code: str = "t0_unreadable"  # or t0_source_changed: the file is not the one pass 1 decided on


class SourceReadError(Exception):
    def __init__(self, message: str, code: str = "t0_unreadable"):
        super().__init__(message)
        self.code = code


def _reading(what: str, out: Path, fn, *args):
    """`fn(*args)` (reading the source, maybe writing a copy into `out`), with failures to read the source
    raised as SourceReadError. Engine errors (a missing URDF: configuration, not data) and failures to
    write into `out` (disk full, permissions) pass through and stop the run."""
    import av

    from adapters.video import VideoError

    try:
        return fn(*args)
    except EngineError:
        raise
    except OSError as e:
        target = getattr(e, "filename", None)
        ours = target is not None and Path(str(target)).resolve().is_relative_to(out.resolve())
        if ours or e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS):
            raise
        raise SourceReadError(f"{what}: {type(e).__name__}: {e}") from None
    except (VideoError, ValueError, EOFError, RuntimeError, av.error.FFmpegError) as e:
        # av's InvalidDataError is a ValueError; a truncated video is a VideoError or one of these
        raise SourceReadError(f"{what}: {type(e).__name__}: {e}") from None


def stage_episode(unit: EpisodeUnit) -> Staged | Unreadable:
    """Runs in a worker."""
    import av

    p, ref = unit.placement, unit.ref
    try:
        return Staged(p, _stage(unit))
    except SourceReadError as e:
        return Unreadable(p, f"{ref.source}: episode {ref.episode_id}: {e}", e.code)
    except (OSError, av.error.FFmpegError) as e:  # disk full, unwritable directory, encoder failure
        raise OutputError(f"{ref.source}: episode {ref.episode_id}: cannot write its output: {e}") from None


def write_parquet(tables, path: Path) -> None:
    """Tables (one row group each) into one parquet file, atomically. Staged and packed data files both go
    through here, so a packed file of one episode is its staged file byte for byte."""
    tables = iter(tables)
    first = next(tables)
    buf = io.BytesIO()
    with pq.ParquetWriter(buf, first.schema) as w:
        w.write_table(first, row_group_size=max(first.num_rows, 1))
        for t in tables:
            w.write_table(t, row_group_size=max(t.num_rows, 1))
    write_bytes(path, buf.getvalue())


BLACK_LEVEL = 20  # 8-bit: a frame no brighter than this shows nothing
FLAT_STD = 1.0
FROZEN_FRAMES = 30  # pictures alike this long while the robot moves: a frozen camera
FROZEN_DIFF = 0.25  # mean absolute change of a 16x16 grey thumbnail
STEREO_MIN_ASPECT = 1.9  # a frame this much wider than high may be a pair (a single 16:9 is 1.78)
STEREO_MAX_SHIFT = 0.125  # of a half's width: the disparities searched
STEREO_MAX_RATIO = 0.35  # best left-right difference / the left image's own variation: below, one scene twice
STEREO_PROBES = 5  # frames of the episode compared


def _moving(ce, a: int, b: int) -> np.ndarray:
    lay = canonical_layout()
    kinds = ("joints", "hand", "torso", "head", "lift", "eef_pos")
    dims = [d for s in lay.segments if s.kind in kinds for d in range(s.start, s.stop) if ce.state_mask[d]]
    if not dims:
        return np.zeros(max(b - a - 1, 0), dtype=bool)
    return (np.abs(np.diff(ce.state[a:b, dims], axis=0)) > 1e-4).any(axis=1)


def camera_problem(frames: list[np.ndarray], moving: np.ndarray) -> tuple[str, str] | None:
    """(reason code, message) for a camera that shows nothing or stops, found when its pixels are decoded
    in pass 2: the episode is rejected, never written for the validator to fail."""
    check = CameraCheck(moving)
    for f in frames:  # a message serving several grid steps is one shared image: checked once
        problem = check.add(f, id(f))
        if problem is not None:
            return problem
    return check.result()


class CameraCheck:
    """The black/flat and frozen-camera checks, one frame at a time: over the frames about to be encoded,
    or over a stream copy decoded frame by frame (never held whole)."""

    def __init__(self, moving: np.ndarray):
        self.moving = moving
        self.rows: dict[int, int] = {}  # a shared image's key -> its thumbnail
        self.picks: list[np.ndarray] = []
        self.order: list[int] = []

    def add(self, f: np.ndarray, shared: int | None = None) -> tuple[str, str] | None:
        """Frame k = the number added before it; `shared`: a key equal for frames that are one image."""
        j = self.rows.get(shared) if shared is not None else None
        if j is None:
            problem = _black_or_flat(f)
            if problem is not None:
                return "t0_camera_black", f"frame {len(self.order)} is black or flat ({problem})"
            s0, s1 = max(1, f.shape[0] // 16), max(1, f.shape[1] // 16)
            j = len(self.picks)
            if shared is not None:
                self.rows[shared] = j
            self.picks.append(np.array(f[::s0, ::s1][:16, :16]))
        self.order.append(j)
        return None

    def result(self) -> tuple[str, str] | None:
        if not self.picks:
            return None
        thumbs = np.stack(self.picks)
        thumbs = (thumbs.mean(axis=3) if thumbs.ndim == 4 else thumbs).astype(np.float32)[self.order]
        alike = (np.abs(np.diff(thumbs, axis=0)).mean(axis=(1, 2)) < FROZEN_DIFF).tolist()
        run = 0
        for k, same in enumerate(alike):
            run = run + 1 if same else 0
            if run >= FROZEN_FRAMES - 1:
                s = k + 1 - run
                if k < len(self.moving) and self.moving[s : k + 1].mean() > 0.5:
                    return "t0_camera_frozen", f"frames {s}..{k + 1} show one picture while the robot moves"
        return None


def copied_camera_problem(path: Path, moving: np.ndarray, threads: int = 0) -> tuple[str, str] | None:
    """camera_problem of a stream copy: its frames decoded one at a time (dav1d, a fraction of an encode),
    on the unit's `threads` (0: every core)."""
    import av

    from adapters.video import decoder_threads

    check = CameraCheck(moving)
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        decoder_threads(s, threads)
        for f in c.decode(s):
            problem = check.add(f.to_ndarray(format="rgb24"))
            if problem is not None:
                return problem
    return check.result()


def _black_or_flat(f: np.ndarray) -> str | None:
    """The grey frame's max <= BLACK_LEVEL or std < FLAT_STD, decided exactly, but from a 64th of the
    pixels for any frame that is clearly neither (the full-frame grey costs more than the AV1 encode's
    input conversion). Grey >= the brightest channel / 3, a sample's max is at most the frame's, and an
    8x8-strided sample's std is at most 8x the frame's (its squared deviations are a subset of the frame's,
    with >= 1/64 of its pixels), so the cheap tests can only clear a frame, never condemn one."""
    sub = f[::8, ::8]
    if int(sub.max()) > 3 * BLACK_LEVEL:
        if float((sub.mean(axis=2) if f.ndim == 3 else sub).std()) >= 8 * FLAT_STD:
            return None
    if f.ndim == 3:  # 3x the grey frame in exact integers: 12x faster than a float mean over channels
        g3 = f[..., 0].astype(np.uint16)
        g3 += f[..., 1]
        g3 += f[..., 2]
        top, std = g3.max() / 3, g3.std() / 3
    else:
        top, std = f.max(), f.std()
    if top <= BLACK_LEVEL or std < FLAT_STD:
        return f"max {top:.0f}, std {std:.2f}"
    return None


def _stage(unit: EpisodeUnit) -> DoneRecord:
    from dataengine.passes.plan import pinned_contract

    out, p, ref = Path(unit.out), unit.placement, unit.ref
    lc = pinned_contract(unit.contract_path, p.contract_sha256)
    c = lc.contract
    o = _reading("source", out, process, lc, ref, True)
    d = o.decision
    kept = [tuple(d.retained)] + [tuple(x.retained) for x in d.pieces]  # segments: all keeps several
    if d.status != "retained" or p.retained not in kept:
        raise OutputError(
            f"{ref.source}: episode {ref.episode_id}: pass 2 decides {d.status} {d.retained}, the "
            f"manifest says {p.retained[0]}..{p.retained[1]}; the source changed, plan again"
        )
    folder = staged_dir(p.uid)
    parts = []
    data_rel = f"{folder}/data.parquet"
    table = rows_table(o.canonical, o.synced, p, c.source.control_hz)
    write_parquet([table], out / data_rel)
    key = data_key(table)
    size = (out / data_rel).stat().st_size
    parts.append(StagedPart("data", data_rel, sha256_file(out / data_rel), size, content=key))
    views = view_keys(lc, o, p.retained, key)
    for cam in c.cameras:
        part = _stage_camera(unit, c, o, cam, folder)
        if part is not None:
            parts.append(replace(part, content=views.get(part.key)))
    record = DoneRecord.of(p, parts)
    write_done(out, record)  # last: its presence means every file above is complete
    return record


def _cropped(cam, frames: list[np.ndarray]) -> list[np.ndarray]:
    """The contract's region of each frame; one that leaves the frame is the source's error, not a guess."""
    r = cam.crop
    h, w = frames[0].shape[:2] if frames else (0, 0)
    if frames and (r.x + r.width > w or r.y + r.height > h):
        raise SourceReadError(
            f"camera {cam.view} ({cam.stream}): crop x {r.x}..{r.x + r.width}, y {r.y}..{r.y + r.height} "
            f"leaves its {w} x {h} frames: check cameras[].crop"
        )
    return [f[r.y : r.y + r.height, r.x : r.x + r.width] for f in frames]


def _needs_scaling(cam, im) -> bool:
    """Whether the view must be scaled to `cameras[].size`: a video already at that size is not (and stays
    copyable); frames of another kind, or a file that cannot be probed, are decoded and scaled anyway."""
    if cam.size is None:
        return False
    ref = im.frames[0] if im.frames else None
    if ref is None or ref.encoding != "video" or not ref.file:
        return True
    try:
        s = probe(Path(ref.file))
    except Exception:  # noqa: BLE001 - the decode below reports an unreadable file with its name
        return True
    return (s.width, s.height) != (cam.size.width, cam.size.height)


def _scaled(cam, frames: list[np.ndarray]) -> list[np.ndarray]:
    """Every frame at the contract's size (area interpolation: the common case is a smaller size). A slower
    camera's repeated frame stays one array, as the encoder expects."""
    import cv2

    w, h = cam.size.width, cam.size.height
    done: dict[int, np.ndarray] = {}
    out = []
    for f in frames:
        if f.shape[1] == w and f.shape[0] == h:
            out.append(f)
            continue
        if id(f) not in done:
            done[id(f)] = cv2.resize(f, (w, h), interpolation=cv2.INTER_AREA)
        out.append(done[id(f)])
    return out


def _stage_camera(unit: EpisodeUnit, c, o, cam, folder: str) -> StagedPart | None:
    """One view of the episode: stream-copied where that is exact (and no crop is asked for), decoded,
    checked for black and frozen frames and encoded otherwise."""
    out, fps = Path(unit.out), c.source.control_hz
    a, b = unit.placement.retained
    m, im = o.synced.cameras.get(cam.view), o.raw.images.get(cam.stream)
    if m is None or im is None:
        return None
    pos = m.index[a:b]
    if (pos < 0).any():
        raise OutputError(
            f"{unit.ref.source}: episode {unit.ref.episode_id}: camera {cam.view} has no frame for "
            f"{int((pos < 0).sum())} retained steps"
        )
    key = fmt.view_key(cam.view)
    rel = f"{folder}/{key}.mp4"
    what = f"camera {cam.view}"
    reshaped = cam.crop is not None or _needs_scaling(cam, im)
    forced = key in unit.encode or reshaped
    copyable = None if reshaped else _reading(what, out, stream_copy, im, pos, fps, out / rel, forced)
    frames = None
    if copyable is None or forced:
        frames, pix = _reading(what, out, decode_frames, im, pos, unit.encoder_threads)
        if cam.crop is not None:
            frames = _cropped(cam, frames)
        if cam.size is not None:
            frames = _scaled(cam, frames)
        problem = camera_problem(frames, _moving(o.canonical, a, b))
        if problem is not None and problem[0] not in c.tiers.disable:  # what video.black/frozen would fail
            raise SourceReadError(
                f"camera {cam.view} ({cam.stream}): {problem[1]} ({how_to_tune(problem[0])})", problem[0]
            )
        encode_video(out / rel, frames, pix, fps, unit.encoder_threads, unit.preset)
    if cam.crop is None and "t0_camera_stereo_pair" not in c.tiers.disable:
        probe = frames or _reading(what, out, decode_frames, im, pos[:1])[0]  # a copy: one frame's shape
        if not frames and probe and probe[0].shape[1] >= STEREO_MIN_ASPECT * probe[0].shape[0]:
            probe = _reading(what, out, decode_frames, im, pos[:: max(1, len(pos) // STEREO_PROBES)])[0]
        why = stereo_pair(probe)
        if why is not None:
            code = "t0_camera_stereo_pair"
            raise SourceReadError(f"camera {cam.view} ({cam.stream}): {why} ({how_to_tune(code)})", code)
    copied = copyable is not None and not forced
    checked = {"t0_camera_black", "t0_camera_frozen"} - set(c.tiers.disable)
    if copied and checked:  # the copy is checked as an encode would be, from its own decoded frames
        moving = _moving(o.canonical, a, b)
        problem = _reading(what, out, copied_camera_problem, out / rel, moving, unit.encoder_threads)
        if problem is not None and problem[0] not in c.tiers.disable:
            (out / rel).unlink(missing_ok=True)
            raise SourceReadError(
                f"camera {cam.view} ({cam.stream}): {problem[1]} ({how_to_tune(problem[0])})", problem[0]
            )
    # remuxed once, as a part cut from a packed file is (passes.reuse): the same packets, the same bytes
    concat([(out / rel, b - a)], fps, out / rel)
    size = (out / rel).stat().st_size
    return StagedPart(
        key, rel, sha256_file(out / rel), size, copied, copyable, None if copied else unit.preset
    )


def stereo_pair(frames: list[np.ndarray]) -> str | None:
    """A side-by-side stereo pair written as one view (HIW-500's head camera): at least 1.9 times as wide as
    high, and its right half is its left half shifted by some disparity, within 0.35 of the picture's own
    variation, on the median of 5 frames. Judged against each frame's own contrast, so a dim or a busy
    scene is neither; a flat frame is left to t0_camera_black."""
    h, w = frames[0].shape[:2] if frames else (0, 0)
    if not frames or w < STEREO_MIN_ASPECT * h:
        return None
    ratios = []
    for k in np.linspace(0, len(frames) - 1, min(STEREO_PROBES, len(frames))).astype(int):
        f = frames[k]
        g = (f.mean(axis=2) if f.ndim == 3 else f).astype(np.float32)[::4, ::4]
        half = g.shape[1] // 2
        left, right = g[:, :half], g[:, half : 2 * half]
        spread = float(np.abs(left - left.mean()).mean())
        if spread < 2.0:
            continue
        shifts = range(0, max(1, int(half * STEREO_MAX_SHIFT)) + 1)
        best = min(
            min(
                np.abs(left[:, d:] - right[:, : half - d]).mean(),
                np.abs(left[:, : half - d] - right[:, d:]).mean(),
            )
            for d in shifts
        )
        ratios.append(best / spread)
    if not ratios or float(np.median(ratios)) >= STEREO_MAX_RATIO:
        return None
    return (
        f"its {w} x {h} frames are two views of one scene side by side (left-right difference "
        f"{float(np.median(ratios)):.2f} of the picture's own variation): keep one with cameras[].crop"
    )
