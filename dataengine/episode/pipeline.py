"""One episode through the engine: read, sync, canonicalise, decide. Pass 1 and pass 2 both call this, so
the decision pass 2 writes is the one pass 1 recorded."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from adapters.types import EpisodeRef, RawEpisode
from dataengine.contract import LoadedContract
from dataengine.episode.canonicalize import CanonicalEpisode, canonicalize
from dataengine.episode.episode_sync import SyncedEpisode, sync_episode
from dataengine.episode.keyframes import keyframe_start
from dataengine.episode.sources import read_episode
from dataengine.episode.sync import control_grid
from dataengine.episode.tiers import Decision, Finding, decide


@dataclass
class EpisodeOutcome:
    ref: EpisodeRef
    raw: RawEpisode
    synced: SyncedEpisode
    canonical: CanonicalEpisode | None
    decision: Decision


def episode_uid(ref: EpisodeRef, contract_sha256: str) -> str:
    """Stable across runs and machines: source identity (file name and size), episode key, contract."""
    try:
        size = (
            ref.source.stat().st_size
            if ref.source.is_file()
            else sum(p.stat().st_size for p in sorted(ref.source.rglob("*")) if p.is_file())
        )
    except OSError:
        size = -1
    ident = f"{ref.format}|{ref.source.name}|{size}|{ref.episode_id}|{contract_sha256}"
    return hashlib.sha256(ident.encode()).hexdigest()[:32]


def worker_imports(lc: LoadedContract, with_images: bool) -> tuple[str, ...]:
    """The libraries `process` (and pass 2's writing) import on first use for this contract: what a local
    pool's driver imports before it forks (executors.run_units `preload`). A module listed needlessly
    only costs the driver its import once."""
    c = lc.contract
    mods = ["pyarrow.compute"] if c.source.format == "lerobot" else []
    if c.source.robot.urdf:
        mods.append("pinocchio")  # forward kinematics
    if c.cameras:
        mods.append("av")  # keyframes in pass 1; decoding, copying and encoding in pass 2
        if with_images:
            mods.append("cv2")
    return tuple(mods)


def process(lc: LoadedContract, ref: EpisodeRef, with_images: bool = False) -> EpisodeOutcome:
    """`with_images=False` (pass 1) never decodes or even keeps an image payload."""
    raw = read_episode(lc, ref, keep_image_bytes=with_images)
    se = sync_episode(lc, raw)
    ce = None
    if len(se.grid_ns) and not any(e.code == "unreadable" for e in raw.errors):
        try:
            ce = canonicalize(lc, se)
        except (ValueError, KeyError) as e:  # a field the episode lacks in a way sync could not mark
            raw.error("", "canonicalize", f"{type(e).__name__}: {e}")
    # without canonical values only the Tier 0 verdicts apply (unreadable, field missing, too short, ...)
    d = decide(lc.contract, raw, se, ce)
    if ce is not None:  # a start between keyframes would re-encode views pass 2 can otherwise copy
        d = keyframe_start(lc.contract, raw, se, d)
        d.pieces = [keyframe_start(lc.contract, raw, se, p) for p in getattr(d, "pieces", None) or []]
    return EpisodeOutcome(ref, raw, se, ce, d)


def failed_outcome(ref: EpisodeRef, message: str) -> EpisodeOutcome:
    """The outcome of an episode the engine itself failed on: rejected, with the error as its reason."""
    raw = RawEpisode(str(ref.source), ref.episode_id, ref.format)
    raw.error("", "engine_error", message)
    se = SyncedEpisode(ref.episode_id, control_grid(0, -1, 1.0))
    d = Decision("rejected", "t0_engine_error", [Finding(0, "t0_engine_error", message)])
    return EpisodeOutcome(ref, raw, se, None, d)
