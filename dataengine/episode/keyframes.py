"""t3_keyframe_start: a retained start moved to the source videos' next keyframe, so that pass 2 stream-copies
them instead of re-encoding the whole episode (a copy must start on a keyframe).

A LeRobot source at the control rate is copied packet for packet when its retained frames start on a
keyframe. Tier 3's trim of a still prefix, or a segment cut, lands anywhere; with LeRobot's g = 2 that is
every other frame. Moving the start on to the first frame that is a keyframe in every copyable view costs
at most `tiers.keyframe_shift_max_frames` frames (default 15; a frame with g = 2) and saves an encode
(a 974-frame arm episode: 24.4 s encoded, 7.5 s copied). A smart cut (re-encode up to the keyframe, copy the
rest) is not an option: our encoder's AV1 sequence header is not the source's, and one stream has one.

Pass 1 and pass 2 both run it (from the pipeline), on the packets' keyframe flags (nothing is decoded), so
the manifest records the start pass 2 writes. A view that cannot be copied anyway (another codec or rate,
B-frames, a crop or a size, frames from several files) does not constrain the start.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from dataengine.core.video import COPY_CODECS, video_rate
from dataengine.episode.tiers import Decision, Finding

CODE = "t3_keyframe_start"


def _copy_candidate(im, pos: np.ndarray, hz: float) -> tuple[str, float, float] | None:
    """(file, start time, fps) of a view whose retained frames pass 2 could copy, else None."""
    refs = [im.frames[int(i)] for i in pos[:2]] if len(pos) else []
    if not refs or refs[0].encoding != "video" or not refs[0].file or refs[0].timestamp_s is None:
        return None
    idx = np.array([im.frames[int(i)].index for i in pos])
    files = {im.frames[int(i)].file for i in pos[[0, -1]]}
    if len(files) != 1 or not (np.diff(idx) == 1).all():
        return None
    import av

    from adapters.video import codec_name

    try:
        with av.open(refs[0].file) as c:
            s = c.streams.video[0]
            ok = codec_name(s) in COPY_CODECS and not s.codec_context.has_b_frames
            ok = ok and Fraction(s.average_rate or 0) == video_rate(hz)
    except Exception:  # noqa: BLE001 - pass 2 reports an unreadable video with its name
        return None
    return (refs[0].file, float(refs[0].timestamp_s), float(video_rate(hz))) if ok else None


def _keyframe_offsets(file: str, start_s: float, fps: float, limit: int) -> set[int]:
    """Frame offsets k in 0..limit from start_s whose packet is a keyframe (packets only)."""
    import av

    out: set[int] = set()
    with av.open(file) as c:
        s = c.streams.video[0]
        tb = float(s.time_base)
        c.seek(max(0, int((start_s - 1.0 / fps) / tb)), stream=s, backward=True, any_frame=False)
        for p in c.demux(s):
            if not p.size or p.pts is None:
                continue
            k = round((p.pts * tb - start_s) * fps)
            if k > limit:
                break
            if k >= 0 and p.is_keyframe:
                out.add(k)
    return out


def keyframe_start(c, raw, se, dec: Decision) -> Decision:
    """`dec` with its retained start on the next keyframe every copyable view shares (and the finding that
    says so), or unchanged: not retained, nothing copyable, already on one, none close enough, or too short
    after the move."""
    th = c.tiers
    if (
        dec.status != "retained"
        or dec.retained is None
        or CODE in th.disable
        or th.keyframe_shift_max_frames <= 0
    ):
        return dec
    a, b = dec.retained
    common: set[int] | None = None
    for cam in c.cameras:
        m, im = se.cameras.get(cam.view), raw.images.get(cam.stream)
        if m is None or im is None or cam.crop is not None or cam.size is not None:
            continue  # no frames (Tier 0 said so), or re-encoded anyway
        pos = m.index[a:b]
        if len(pos) == 0 or (pos < 0).any():
            continue
        if im.frames[int(pos[0])].index == 0:
            return dec  # the episode's first frame: a keyframe in every file LeRobot writes (none opened)
        cand = _copy_candidate(im, pos, c.source.control_hz)
        if cand is None:
            continue
        try:
            ks = _keyframe_offsets(*cand, th.keyframe_shift_max_frames)
        except Exception:  # noqa: BLE001 - pass 2 reports an unreadable video with its name
            return dec
        common = ks if common is None else common & ks
    if not common or 0 in common:
        return dec
    k = min(common)
    if b - (a + k) < th.min_length_steps:
        return dec
    frames = np.zeros(len(se.grid_ns), dtype=bool)
    frames[a : a + k] = True
    dec.retained = (a + k, b)
    dec.trim_prefix += k
    dec.findings.append(
        Finding(
            3,
            CODE,
            f"retained start moved {k} frame{'s' if k != 1 else ''} on to the source videos' next common "
            f"keyframe, so they are stream-copied, not re-encoded (tiers.keyframe_shift_max_frames bounds "
            f"it, tiers.disable: [{CODE}] turns it off)",
            th.keyframe_shift_max_frames,
            float(k),
            frames,
        )
    )
    return dec
