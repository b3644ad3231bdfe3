"""The codec a video file holds against the one info.json states. LeRobot decodes whatever the file holds,
so a wrong `video.codec` misleads only the reader of the metadata; the file is the truth."""

from __future__ import annotations

import av

from .mp4 import longest_keyframe_run
from .registry import OURS, check
from .report import Failure, Report

# container tags and encoder spellings PyAV does not resolve to a codec
ALIASES = {"avc1": "h264", "avc": "h264", "h265": "hevc", "hvc1": "hevc", "hev1": "hevc", "mp4v": "mpeg4"}
ALIASES |= {"av01": "av1", "vp09": "vp9", "vp08": "vp8"}


def canonical(name: str) -> str:
    """FFmpeg's codec name for a decoder, an encoder or a common tag: libsvtav1, libdav1d -> av1."""
    name = str(name).strip().lower()
    name = ALIASES.get(name, name)
    for mode in ("r", "w"):
        try:
            return av.Codec(name, mode).canonical_name
        except Exception:  # an unknown name in this mode
            continue
    return name


def describe(name: str) -> str:
    """mpeg4 -> 'mpeg4 (MPEG-4 part 2)': the name and what it is."""
    try:
        return f"{name} ({av.Codec(name, 'r').long_name})"
    except Exception:
        return name


def of_stream(stream) -> str:
    return stream.codec_context.codec.canonical_name


def declared(feature: dict) -> tuple[str | None, str]:
    """info.json's codec of a video feature and where it says it (LeRobot wrote `info`, older sets
    `video_info`)."""
    for where in ("info", "video_info"):
        block = feature.get(where)
        if isinstance(block, dict) and block.get("video.codec"):
            return str(block["video.codec"]), f"features.{{key}}.{where}.video.codec"
    return None, ""


@check("video.codec", level="file", reads="each video file's stream, info.json's video.codec")
def judge(dataset: str, key: str, feature: dict, seen: dict[str, str], rep: Report, warn: bool) -> None:
    """One finding per codec that disagrees with info.json, naming its files (not one per episode).

    `warn`: a dataset someone else wrote, whose loader reads each file's codec, not the metadata: a warning.
    In ours a failure, but for a view whose files hold several codecs, info.json's among them (stream-copied
    episodes beside re-encoded ones): one codec per view is all info.json can state, so a warning."""
    want, where = declared(feature)
    rep.ran("video.codec", len(seen))
    if want is None:
        if seen:
            rep.note(
                f"{key}: meta/info.json states no video.codec; the files hold "
                + ", ".join(describe(c) for c in sorted(set(seen.values())))
            )
        return
    by_codec: dict[str, list[str]] = {}
    for rel, got in sorted(seen.items()):
        if canonical(got) != canonical(want):
            by_codec.setdefault(got, []).append(rel)
    mixed = len(by_codec) < len(set(seen.values()))  # some files hold the stated codec
    for got, files in sorted(by_codec.items()):
        f = Failure(
            "video.codec",
            dataset,
            None,
            files[0] if len(files) == 1 else f"{files[0]} and {len(files) - 1} more files",
            f"{want} (meta/info.json {where.format(key=key)})",
            describe(got),
            "the view's files hold several codecs, info.json states one"
            if mixed
            else "the file is what a decoder reads: info.json names another codec",
        )
        rep.warn(f) if warn or mixed else rep.fail(f)


ENCODER_KEYS = ("video.g", "video.crf", "video.preset", "video.preset_requested", "video.svt_av1")


def file_facts(feature: dict, rel: str) -> dict:
    """info.json's `video.*` facts of one file: the view's, with the file's own under `video.files`."""
    info = dict(feature.get("info") or {})
    own = (info.pop("video.files", None) or {}).get(rel) or {}
    return {**info, **own}


def stream_facts(container, path=None) -> dict:
    """What a file holds that info.json states: its pixel format and the longest run of frames between
    keyframes, from the MP4's sample table where it says (validator.mp4), else from the packets (nothing
    is decoded either way)."""
    s = container.streams.video[0]
    longest = longest_keyframe_run(path) if path is not None else None
    if longest is None:
        longest = demuxed_keyframe_run(container)
    return {"pix_fmt": str(s.codec_context.pix_fmt), "gop": longest}


def demuxed_keyframe_run(container) -> int:
    """The longest run of frames from a keyframe to the next, counting the packets."""
    longest, run = 0, 0
    for p in container.demux(container.streams.video[0]):
        if not p.size:
            continue
        run = 1 if p.is_keyframe else run + 1
        longest = max(longest, run)
    return longest


@check(
    "video.encoder",
    level="file",
    kinds=(OURS,),
    reads="each video file's pixel format and keyframes, info.json's video.*",
)
def judge_encoder(dataset: str, key: str, feature: dict, held: dict[str, dict], rep: Report) -> None:
    """info.json's video facts are true of each file: its pix_fmt, a keyframe at least every `video.g`
    frames for our encodes, and no encoder settings for a stream copy (we chose none: they would be
    invented)."""
    rep.ran("video.encoder", len(held))
    for rel, got in sorted(held.items()):
        facts = file_facts(feature, rel)
        where = f"meta/info.json features.{key}.info"
        if facts.get("video.pix_fmt") and facts["video.pix_fmt"] != got["pix_fmt"]:
            rep.fail(
                Failure(
                    "video.encoder",
                    dataset,
                    None,
                    rel,
                    f"pix_fmt {facts['video.pix_fmt']} ({where})",
                    got["pix_fmt"],
                )
            )
        if facts.get("video.copied"):
            invented = [k for k in ENCODER_KEYS if k in facts]
            if invented:
                rep.fail(Failure("video.encoder", dataset, None, rel, f"no encoder settings for a stream copy ({where})",
                                 ", ".join(invented), "the packets are the source's: we chose no settings"))  # fmt: skip
        elif isinstance(facts.get("video.g"), int) and got["gop"] > facts["video.g"]:
            rep.fail(Failure("video.encoder", dataset, None, rel, f"a keyframe every {facts['video.g']} frames or sooner "
                             f"(video.g, {where})", f"{got['gop']} frames between keyframes"))  # fmt: skip
