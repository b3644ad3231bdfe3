"""Contract-driven synchronisation of one raw episode onto its control grid.

The grid spans the time every state stream covers (latest first sample to earliest last sample), at the
contract's `control_hz`. Each field is resampled with its declared mode, timestamp source and max age;
orientations are turned into rotation matrices first so they are slerped on SO(3), never interpolated
component-wise. Cameras are matched as-of. The language instruction is resolved from its declared source.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from adapters.types import EpisodeError, RawEpisode
from dataengine.contract import LoadedContract
from dataengine.contract.model import BasePoseField, BaseVelocityField, FkPoseField, PoseField
from dataengine.core import quantiles, rotations
from dataengine.episode.sources import field_requests
from dataengine.episode.sync import (
    FrameMatch,
    StreamDiagnostics,
    Synced,
    control_grid,
    match_frames,
    resample,
)


@dataclass
class SyncedEpisode:
    episode_id: str
    grid_ns: np.ndarray
    values: dict[str, Synced] = field(default_factory=dict)  # request key -> resampled values
    cameras: dict[str, FrameMatch] = field(default_factory=dict)  # canonical view -> frame match
    language: str | None = None
    errors: list[EpisodeError] = field(default_factory=list)

    @property
    def diagnostics(self) -> list[StreamDiagnostics]:
        return [s.diagnostics for s in self.values.values()] + [m.diagnostics for m in self.cameras.values()]

    def valid(self) -> np.ndarray:
        """Frames where every synced value is valid (cameras excluded)."""
        ok = np.ones(len(self.grid_ns), dtype=bool)
        for s in self.values.values():
            ok &= s.valid
        return ok


def default_max_age(stamps_ns, tiers) -> float:
    """How old an as-of sample may be when the contract does not say: `stale_max_age_s`, or for a slow
    stream `gap_factor` of its median period, so one dropped message of a 10 Hz stream is not stale
    while the gap rule (the same factor) still calls it fine."""
    import numpy as np

    dt = np.diff(np.asarray(stamps_ns, dtype=np.int64))
    dt = dt[dt > 0]
    period = quantiles.median(dt) / 1e9 if len(dt) else 0.0
    return max(tiers.stale_max_age_s, tiers.gap_factor * period)


MAX_GRID_STEPS = 50_000_000  # about 19 days at 30 Hz: longer is a clock error
OUTLIER_SPANS = 10.0  # stamps further than this many core spans from the core are outliers


def robust_span(stamps: np.ndarray) -> tuple[int, int]:
    """First and last stamp of a stream, ignoring isolated stamps far outside its core (a header stamp
    of 1970 or 2200 among this year's): such a stamp would stretch the control grid over decades. The
    outliers stay in the stream, where Tier 2 flags the jump they make."""
    st = np.asarray(stamps, dtype=np.int64)
    if len(st) < 20:
        return int(st.min()), int(st.max())
    lo, hi = quantiles.percentile(st, 2), quantiles.percentile(st, 98)
    width = max(float(hi - lo), 1e9)
    core = st[(st >= lo - OUTLIER_SPANS * width) & (st <= hi + OUTLIER_SPANS * width)]
    return int(core.min()), int(core.max())


def _field_of(c, key: str):
    return c.field(key.split(".")[0])


def _orientation_spec(f, key: str):
    if isinstance(f, (PoseField, BasePoseField)) and key.endswith(".orientation"):
        return f.orientation
    return None


def _resolve_language(lc: LoadedContract, raw: RawEpisode) -> str | None:
    lang = lc.contract.language
    if lang.source == "constant":
        return lang.value
    if lang.source == "metadata":
        v = raw.metadata.get(lang.key)
        return str(v) if v not in (None, "") else None
    if lang.source == "stream":
        s = raw.streams.get(lang.stream)
        if s is None or "language" not in s.values:
            return None
        texts = [t for t in s.values["language"] if t]
        return texts[0] if texts else None
    return None


def sync_episode(lc: LoadedContract, raw: RawEpisode) -> SyncedEpisode:
    c = lc.contract
    out = SyncedEpisode(raw.episode_id, np.zeros(0, dtype=np.int64), errors=list(raw.errors))

    def err(fld: str, code: str, msg: str) -> None:
        out.errors.append(EpisodeError(raw.source, raw.episode_id, fld, code, msg))

    out.language = _resolve_language(lc, raw)  # the grid's fate does not change the instruction
    reqs = [(s, fr) for s, fr in field_requests(c)]
    _zero_header_stamps(c, raw, err)
    # streams of static messages only (latched at log time 0, adapters.static): valid from the start
    static = {
        k
        for k, n in raw.metadata.get("static_messages", {}).items()
        if k in raw.streams and n == len(raw.streams[k])
    }
    if not _set_grid(c, raw, reqs, static, out, err):
        return out
    for stream, fr in reqs:
        f = _field_of(c, fr.key)
        s = raw.streams.get(stream)
        if isinstance(f, FkPoseField) or s is None or fr.key not in s.values:
            continue  # missing streams and values were reported by the reader
        _sync_field(c, f, stream, fr.key, s, stream in static, out, err)
    _match_cameras(c, raw, out)
    return out


def _set_grid(c, raw: RawEpisode, reqs, static: set[str], out: SyncedEpisode, err) -> bool:
    """The control grid where all state streams overlap, into `out`; False (said why) when there is none."""
    starts, ends = _state_spans(c, raw, reqs, static, out, err)
    if not starts:
        err("", "no_state", "no state stream has samples: nothing to sync")
        return False
    steps = (min(ends) - max(starts)) / 1e9 * c.source.control_hz
    if steps > MAX_GRID_STEPS:  # a clock error, not an episode: never allocate it
        days = (min(ends) - max(starts)) / 86400e9
        err("", "unreadable", f"the state streams span {days:.0f} days: a clock error in the timestamps")
        return False
    out.grid_ns = control_grid(max(starts), min(ends), c.source.control_hz)
    if len(out.grid_ns) == 0:
        err("", "empty", "the state streams do not overlap in time")
        return False
    return True


def _state_spans(c, raw: RawEpisode, reqs, static: set[str], out: SyncedEpisode, err) -> tuple[list, list]:
    """First and last stamp of each sampled state stream (static ones span everything); stamps outside
    a stream's core are said once per stream, as a clock error."""
    starts, ends = [], []
    for stream, fr in reqs:
        f = _field_of(c, fr.key)
        s = raw.streams.get(stream)
        if f.role != "state" or s is None or len(s) == 0 or stream in static:
            continue
        st = s.stamps(f.timestamp)
        a, b = robust_span(st)
        starts.append(a)
        ends.append(b)
        far = st[(st < a) | (st > b)]
        if len(far) and not any(e.code == "clock_outlier" and e.field == stream for e in out.errors):
            when = np.datetime_as_string(np.datetime64(int(far[0]), "ns"), unit="s")
            err(
                stream,
                "clock_outlier",
                f"{stream}: {len(far)} sample(s) stamped far outside the episode "
                f"(e.g. {when}): a clock error; not used",
            )
    return starts, ends


def _sync_field(c, f, stream: str, key: str, s, is_static: bool, out: SyncedEpisode, err) -> None:
    """One requested value resampled onto the grid with the field's mode and max age."""
    vals = s.values[key]
    stamps = s.stamps(f.timestamp)
    mode = "hold" if is_static else f.sync  # a latched value holds over the whole episode
    if is_static:  # from the grid's first frame, which header stamps may put before any log time
        stamps = np.minimum(stamps, out.grid_ns[0])
        max_age = None
    elif f.max_age_s is not None:
        max_age = f.max_age_s
    else:
        max_age = None if f.sync == "hold" else default_max_age(stamps, c.tiers)
    spec = _orientation_spec(f, key)
    if spec is not None:
        conv = spec.rotation.to_convention()
        if vals.shape[1] != conv.width:
            err(
                key,
                "bad_shape",
                f"{stream}: {spec.rotation.convention} needs {conv.width} values, got {vals.shape[1]}",
            )
            return
        scaled = vals * spec.scale if conv.kind in ("euler", "axis_angle") else vals
        vals = rotations.to_matrix(scaled, conv, orthonormalize=False)  # canonicalize measures, then projects
    out.values[key] = resample(stamps, vals, out.grid_ns, mode, max_age, stream, rotation=spec is not None)
    if isinstance(f, BaseVelocityField) and out.values[key].values.shape[1] == 0:
        err(key, "bad_shape", f"{stream}: no values")


def _match_cameras(c, raw: RawEpisode, out: SyncedEpisode) -> None:
    """Each camera's frames matched as-of to the grid."""
    for cam in c.cameras:
        im = raw.images.get(cam.stream)
        if im is None:
            continue
        cam_stamps = im.stamps(cam.timestamp)
        max_age = cam.max_age_s if cam.max_age_s is not None else default_max_age(cam_stamps, c.tiers)
        out.cameras[cam.view] = match_frames(cam_stamps, out.grid_ns, max_age, cam.stream)


def _zero_header_stamps(c, raw: RawEpisode, err) -> None:
    """A stream read on its header clock whose header stamps are all 0 (a driver that never sets them) has
    no time at all: the grid would be one step. Said once per stream, with the way out."""
    wanted = {(s, _field_of(c, fr.key).timestamp) for s, fr in field_requests(c)}
    wanted |= {(cam.stream, cam.timestamp) for cam in c.cameras}
    for stream in sorted({s for s, clock in wanted if clock == "header"}):
        st = raw.streams.get(stream) or raw.images.get(stream)
        if st is not None and st.header_ns is not None and len(st.header_ns) > 1 and not st.header_ns.any():
            err(stream, "zero_stamps", f"every header stamp of {stream} is 0: use `timestamp: receive`")
