"""Video for the written dataset: decoding source frames, AV1 encoding (libsvtav1 through PyAV), stream copy
of an already-encoded source, and the remux that packs many episodes' videos into one file without
re-encoding (every episode starts on a keyframe)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from dataengine.base import forksafe  # noqa: F401 - registers its fork hook
from dataengine.base.atomic import OutputError, commit, tmp_name
from dataengine.core.video import COPY_CODECS, video_rate  # noqa: F401 - COPY_CODECS: part of this module's API
from dataengine.dataset.format import VIDEO

os.environ.setdefault("SVT_LOG", "1")  # SVT-AV1 prints its whole configuration per stream otherwise


def decode_frames(stream, positions: np.ndarray, threads: int = 0) -> tuple[list[np.ndarray], str]:
    """Frames at the given positions of an image stream, and their pixel format (rgb24 or bgr24).
    `threads`: a video decoder's (adapters.video.VideoReader)."""
    import cv2

    positions = np.asarray(positions, dtype=np.int64)
    frames = [stream.frames[int(i)] for i in positions]
    if not frames:
        return [], "rgb24"
    enc = frames[0].encoding
    # a slower camera's message serves several grid steps: decode each message once, and let those steps
    # share the (read-only) image
    uniq, inv = np.unique(positions, return_inverse=True)
    refs = [stream.frames[int(i)] for i in uniq]
    if enc in ("jpeg", "png"):
        out = []
        for f in refs:
            img = cv2.imdecode(np.frombuffer(f.data, np.uint8), cv2.IMREAD_COLOR)
            if img is None:  # a source problem: this episode is rejected, not the run
                raise ValueError(f"{stream.name}: frame {f.index} ({f.encoding}) does not decode")
            img.flags.writeable = False
            out.append(img)
        out = _same_size(stream.name, refs, out)
        return [out[k] for k in inv], "bgr24"
    if enc in ("h264", "h265"):  # MCAP CompressedVideo: decoded from the stream's start, message k = frame k
        out = _decoded_chunks(stream, enc, int(uniq.max()) + 1)
        return [out[int(i)] for i in positions], "rgb24"
    if enc == "raw" and frames[0].data is not None:  # a ROS sensor_msgs/Image: laid out by its encoding
        out = _same_size(stream.name, refs, [_raw_pixels(stream.name, f) for f in refs])
        return [out[k] for k in inv], "rgb24"
    if enc == "video":
        from adapters.video import VideoReader

        with VideoReader(frames[0].file, threads) as v:
            return v.frames([f.timestamp_s for f in frames], fmt="rgb24"), "rgb24"
    # raw arrays in an HDF5 file or a zarr store
    file, key = frames[0].file, frames[0].key
    idx = np.array([f.index for f in frames])
    if file.endswith((".hdf5", ".h5", ".he5")):
        import h5py

        with h5py.File(file, "r") as h:
            ds = h[key]
            uniq, inv = np.unique(idx, return_inverse=True)
            arr = ds[uniq.tolist()]
            return [arr[i] for i in inv], "rgb24"
    import zarr

    arr = zarr.open_array(str(Path(file) / key), mode="r")
    return [arr[int(i)] for i in idx], "rgb24"


def _decoded_chunks(stream, enc: str, upto: int) -> list[np.ndarray]:
    """The first `upto` frames of a stream of encoded chunks (one access unit per message, Annex B, in
    presentation order: no B-frames), each message one packet. A count that does not match is the
    source's error, never a shifted video."""
    import av

    codec = av.CodecContext.create("h264" if enc == "h264" else "hevc", "r")
    out: list[np.ndarray] = []

    def take(decoded):
        for f in decoded:
            img = f.to_ndarray(format="rgb24")
            img.flags.writeable = False
            out.append(img)

    try:
        for ref in stream.frames[:upto]:
            take(codec.decode(av.Packet(ref.data)))
        take(codec.decode(None))
    except av.error.FFmpegError as e:
        raise ValueError(f"{stream.name}: {enc} frame {len(out)} does not decode: {e}") from None
    if len(out) < upto:
        raise ValueError(
            f"{stream.name}: {upto} {enc} messages decode to {len(out)} frames (B-frames, or damage)"
        )
    return _same_size(stream.name, stream.frames[:upto], out[:upto])


def _same_size(stream: str, refs, images: list[np.ndarray]) -> list[np.ndarray]:
    """One video has one resolution: a camera that changes it mid-episode is a source problem."""
    for f, img in zip(refs, images, strict=True):
        if img.shape[:2] != images[0].shape[:2]:
            (h0, w0), (h, w) = images[0].shape[:2], img.shape[:2]
            raise ValueError(f"{stream}: the resolution changes from {w0}x{h0} to {w}x{h} at frame {f.index}")
    return images


_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}


def _raw_pixels(stream: str, f) -> np.ndarray:
    """(H, W, 3) RGB from one raw image message's bytes (rows of `step` bytes, which may be padded)."""
    ch = _CHANNELS.get(f.pixel_format or "")
    if ch is None or f.width is None or f.height is None:
        raise OutputError(
            f"{stream}: frame {f.index}: raw image encoding {f.pixel_format!r} is not converted"
        )
    step = f.step or f.width * ch
    if len(f.data) < step * f.height or step < f.width * ch:
        raise ValueError(
            f"{stream}: frame {f.index}: {len(f.data)} bytes for {f.height} rows of {step} ({f.width}x{f.height} "
            f"{f.pixel_format})"
        )
    px = np.frombuffer(f.data, np.uint8)[: step * f.height].reshape(f.height, step)[:, : f.width * ch]
    px = px.reshape(f.height, f.width, ch)
    if f.pixel_format == "mono8":
        return np.repeat(px, 3, axis=2)
    if f.pixel_format.startswith("bgr"):
        return np.ascontiguousarray(px[..., 2::-1])
    return np.ascontiguousarray(px[..., :3])


def encode_video(
    path: Path, frames: list[np.ndarray], fmt: str, fps: float, threads: int = 0, preset: str | None = None
) -> None:
    """AV1 at the dataset's settings (format.VIDEO); `threads` bounds the encoder's threads (0: SVT-AV1
    takes every core). FFmpeg's thread_count does not reach SVT-AV1: its own `lp` parameter does, and the
    bitstream does not depend on it (checked by tests/test_video_decode.py)."""
    import av

    h, w = frames[0].shape[:2]
    tmp = tmp_name(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with av.open(str(tmp), "w", format="mp4") as c:
            s = c.add_stream(VIDEO["codec"], rate=video_rate(fps))
            s.width, s.height, s.pix_fmt = w - w % 2, h - h % 2, VIDEO["pix_fmt"]
            s.codec_context.gop_size = VIDEO["gop"]
            s.options = {"crf": VIDEO["crf"], "preset": str(preset or VIDEO["preset"])}
            if threads > 0:
                s.options = {**s.options, "svtav1-params": f"lp={threads}"}
            last, vf = None, None
            for i, img in enumerate(frames):
                # a slower camera's frame serves several grid steps (the same array each time): convert
                # it to the encoder's pixel format once, with the conversion the encoder would apply
                if img is not last:
                    vf = av.VideoFrame.from_ndarray(
                        np.ascontiguousarray(img[: h - h % 2, : w - w % 2]), format=fmt
                    ).reformat(format=VIDEO["pix_fmt"])
                    last = img
                vf.pts = i
                for p in s.encode(vf):
                    c.mux(p)
            for p in s.encode():
                c.mux(p)
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def stream_copy(
    stream, positions: np.ndarray, fps: float, path: Path, check_only: bool = False
) -> str | None:
    """Copy an already-encoded source video's packets for the retained frames instead of re-encoding.

    Only when it is exact and the output may carry it: the codec is one of COPY_CODECS, the frames are one
    contiguous run of the source video, the run starts on a keyframe, the packets need no reordering (no
    B-frames: rerun and LeRobot's seeking assume presentation order is decode order), and the source frame
    rate is the control rate. Returns the source codec when the copy is possible (and, unless `check_only`,
    written to `path`), None otherwise (nothing written), and the caller re-encodes.
    """
    import av

    from adapters.video import codec_name

    refs = [stream.frames[int(i)] for i in positions]
    if not refs or refs[0].encoding != "video" or len({r.file for r in refs}) != 1:
        return None
    idx = np.array([r.index for r in refs])
    if not (np.diff(idx) == 1).all():
        return None
    start_s = refs[0].timestamp_s
    with av.open(refs[0].file) as src:
        s = src.streams.video[0]
        codec = codec_name(s)
        if codec not in COPY_CODECS or s.codec_context.has_b_frames:
            return None
        if Fraction(s.average_rate or 0) != video_rate(fps):  # exact: 29.97 is not 30000/1001
            return None
        tb = float(s.time_base)
        packets = [p for p in src.demux(s) if p.size and p.pts is not None]
        frame_of = lambda p: int(round(p.pts * tb * fps - start_s * fps))  # noqa: E731
        chosen = [p for p in packets if 0 <= frame_of(p) < len(refs)]
        if len(chosen) != len(refs) or not chosen[0].is_keyframe:
            return None
        pts = [p.pts for p in chosen]
        if pts != sorted(pts) or any(p.dts is not None and p.dts != p.pts for p in chosen):
            return None  # reordered (B-frames): a cut could orphan references
        if check_only:
            return codec
        tmp = tmp_name(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            with av.open(str(tmp), "w", format="mp4") as dst:
                o = dst.add_stream_from_template(s, opaque=True)  # copy codec data, no encoder needed
                base = chosen[0].pts
                for p in chosen:
                    p.pts -= base
                    p.dts = p.pts
                    p.stream = o
                    dst.mux(p)
            commit(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    return codec


# --- packing ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StreamFormat:
    """What must agree for two episodes' videos to share one file by stream copy."""

    codec: str  # FFmpeg's name of the format: av1, h264
    width: int
    height: int
    pix_fmt: str
    time_base: str
    extradata: str  # hex of the codec's configuration record (the AV1 sequence header)


def probe(path: Path) -> StreamFormat:
    import av

    from adapters.video import codec_name

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        cc = s.codec_context
        return StreamFormat(
            codec=codec_name(s),
            width=cc.width,
            height=cc.height,
            pix_fmt=str(cc.pix_fmt),
            time_base=str(s.time_base),
            extradata=bytes(cc.extradata or b"").hex(),
        )


def _offset(frames_before: int, fps: float, time_base: Fraction) -> int:
    """An episode's start inside a packed file, in the stream's time base: exactly frames_before / fps."""
    return round(Fraction(frames_before) / video_rate(fps) / time_base)


def concat(parts: list[tuple[Path, int]], fps: float, path: Path) -> None:
    """One mp4 of the (file, frame count) parts, in order, by remuxing their packets (no decode, no
    encode). Part k's frames start at (frames of the parts before it) / fps, LeRobot's from_timestamp."""
    import av

    tmp = tmp_name(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with av.open(str(tmp), "w", format="mp4") as dst:
            out, first = None, None
            before = 0
            for file, frames in parts:
                with av.open(str(file)) as src:
                    s = src.streams.video[0]
                    size = (s.codec_context.width, s.codec_context.height)
                    if out is None:
                        out, first = dst.add_stream_from_template(s, opaque=True), (size, file)
                    elif size != first[0]:  # one stream, one size: a remux would hide the other's
                        raise OutputError(
                            f"{file}: {size[0]} x {size[1]} frames, but {first[1]} in the same packed file "
                            f"has {first[0][0]} x {first[0][1]}: set the view's cameras[].size in the contract"
                        )
                    shift = _offset(before, fps, s.time_base)
                    n = 0
                    for p in src.demux(s):
                        if not p.size:
                            continue  # the demuxer's flush packet
                        p.pts += shift
                        p.dts = p.pts if p.dts is None else p.dts + shift
                        p.stream = out
                        dst.mux(p)
                        n += 1
                    if n != frames:
                        raise OutputError(f"{file}: {n} video packets for {frames} frames")
                before += frames
        commit(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def clip(path: Path, from_timestamp: float, frames: int, fps: float) -> bytes:
    """One episode's frames of a packed file as a stand-alone mp4 (stream copy, timestamps from 0): what a
    viewer needs instead of the whole packed file."""

    import av

    with av.open(str(path)) as src:
        return clip_from(src, from_timestamp, frames, fps)


def clip_from(src, from_timestamp: float, frames: int, fps: float) -> bytes:
    """`clip` of an open container: one opened once cuts many episodes (opening parses the whole sample
    table, which grows with the file's episodes)."""
    import io

    import av

    buf = io.BytesIO()
    with av.open(buf, "w", format="mp4") as dst:
        s = src.streams.video[0]
        out = dst.add_stream_from_template(s, opaque=True)
        start = _offset(0, fps, s.time_base) + round(Fraction(from_timestamp) / s.time_base)
        stop = start + _offset(frames, fps, s.time_base)
        src.seek(start, stream=s, backward=True, any_frame=False)
        for p in src.demux(s):
            if not p.size or p.pts is None or p.pts < start:
                continue
            if p.pts >= stop:
                break
            p.pts -= start
            p.dts = p.pts if p.dts is None else p.dts - start
            p.stream = out
            dst.mux(p)
    return buf.getvalue()
