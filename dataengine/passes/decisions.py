"""Pass 1's decisions as manifest rows: one row per source episode (or per retained segment), with its
findings, ranges, masks and content digest; the duplicate rule; the plan's running summary (counts,
reasons, where the frames went) and the one-line reason `plan` prints for a row."""

from __future__ import annotations

import hashlib
import json

import numpy as np

from dataengine import __version__
from dataengine.episode.findings import mask_intervals
from dataengine.episode.pipeline import EpisodeOutcome, episode_uid

TIER_OF = {"t0": 0, "seg": 0, "t1": 1, "t2": 2, "t3": 3}


def content_sha256(ce, a: int, b: int) -> str | None:
    """sha256 of the retained frames' canonical state and action as float32: two source episodes with the
    same value are one recording listed twice (a val split copying train, a file copied under two names)."""
    if ce is None:
        return None
    h = hashlib.sha256(np.ascontiguousarray(ce.state[a:b], np.float32).tobytes())
    h.update(np.ascontiguousarray(ce.action[a:b], np.float32).tobytes())
    return h.hexdigest()


def reject_duplicate(row: dict, first: tuple[str, str]) -> None:
    """Pass 1, in listing order: a retained episode whose content an earlier one already has is rejected,
    naming that one (which stays)."""
    src, key = first
    message = (
        f"{row['source']}: episode {row['episode_key']}: its retained state and action are an exact copy of "
        f"episode {key} of {src}"
    )
    findings = json.loads(row["findings"] or "[]")
    findings.append(
        {
            "tier": 0,
            "code": "t0_duplicate_episode",
            "message": message,
            "threshold": None,
            "value": None,
            "intervals": [],
            "frames": None,
        }
    )
    row.update(
        status="rejected",
        reason="t0_duplicate_episode",
        tier=0,
        findings=json.dumps(findings),
        retained_start=0,
        retained_stop=0,
        duration_s=0.0,
    )


def masked_slots(d) -> str | None:
    """The decision's masked slots with the detector that masked each, as the manifest records them."""
    if not d.masked:
        return None
    from dataengine.core.layout import canonical_layout

    names = canonical_layout().slot_names()
    code = {m: f.code for f in d.findings for m in f.masked}
    return json.dumps(
        [{"feature": fe, "slot": int(k), "name": names[k], "code": code.get((fe, k))} for fe, k in d.masked]
    )


def row_from_outcome(o: EpisodeOutcome, profile: str, embodiment: str, contract_sha: str, hz: float) -> dict:
    d = o.decision
    T = len(o.synced.grid_ns)
    bad = np.zeros(T, dtype=bool)
    for f in d.findings:
        if f.frames is not None and f.tier in (1, 2):
            bad |= f.frames
    if o.canonical is not None:
        bad |= o.canonical.defect
    ra, rb = d.retained if d.status == "retained" else (0, 0)
    return {
        "episode_uid": episode_uid(o.ref, contract_sha),
        "source": str(o.ref.source),
        "episode_key": o.ref.episode_id,
        "profile": profile,
        "embodiment": embodiment,
        "status": d.status,
        "reason": d.reason,
        "tier": TIER_OF.get((d.reason or "").split("_")[0]) if d.reason else None,
        "findings": json.dumps([f.as_dict() for f in d.findings], default=float),
        "errors": json.dumps(
            [
                {"file": e.file, "episode": e.episode, "field": e.field, "code": e.code, "message": e.message}
                for e in o.raw.errors
            ]
        ),
        "source_frames": T,
        "source_t0_ns": int(o.synced.grid_ns[0]) if T else None,
        "video_offset_s": o.raw.metadata.get("video_offset_s"),
        "segment_start": d.segment[0],
        "segment_stop": d.segment[1],
        "retained_start": ra,
        "retained_stop": rb,
        "trim_prefix": d.trim_prefix,
        "trim_suffix": d.trim_suffix,
        "defect_intervals": json.dumps(mask_intervals(bad)),
        "duration_s": (rb - ra) / hz,
        "language": o.synced.language,
        "sync_diagnostics": json.dumps([x.as_dict() for x in o.synced.diagnostics], default=float),
        "contract_sha256": contract_sha,
        "source_sha256": None,  # set by the plan, which hashes each source once
        "content_sha256": content_sha256(o.canonical, ra, rb) if d.status == "retained" else None,
        "stage_keys": None,  # set by the plan (passes.reuse.stage_keys), which has the contract
        "engine_version": __version__,
        "masked_slots": masked_slots(d) if d.status == "retained" else None,
        "segment_of": None,
        "episode_index": None,
        "dataset_from_index": None,
        "outputs": None,
    }


def rows_from_outcome(
    o: EpisodeOutcome, profile: str, embodiment: str, contract_sha: str, hz: float
) -> list[dict]:
    """The episode's row, then (tiers.segments: all) one row per other retained segment: the same source
    episode and decisions, its own range, trims and uid."""
    first = row_from_outcome(o, profile, embodiment, contract_sha, hz)
    rows = [first]
    for piece in o.decision.pieces:
        ra, rb = piece.retained
        uid = hashlib.sha256(f"{first['episode_uid']}|{ra}:{rb}".encode()).hexdigest()[:32]
        rows.append(
            {
                **first,
                "episode_uid": uid,
                "findings": json.dumps([f.as_dict() for f in piece.findings], default=float),
                "segment_start": piece.segment[0],
                "segment_stop": piece.segment[1],
                "retained_start": ra,
                "retained_stop": rb,
                "trim_prefix": piece.trim_prefix,
                "trim_suffix": piece.trim_suffix,
                "duration_s": (rb - ra) / hz,
                "content_sha256": content_sha256(o.canonical, ra, rb),
                "segment_of": first["episode_uid"],
            }
        )
    return rows


def why(row: dict) -> str:
    """One line on why an episode was rejected: its reason's message and, when the segment left was too
    short, the finding that flagged the most frames (the root cause, e.g. every frame failing FK)."""
    try:
        fs = json.loads(row.get("findings") or "[]")
    except ValueError:
        return ""
    own = next((f for f in fs if f.get("code") == row.get("reason")), None)
    msg = (own or {}).get("message") or ""
    if (row.get("reason") or "").startswith("seg_"):
        flagged = [f for f in fs if f.get("intervals") and f.get("code") != row.get("reason")]
        if flagged:
            top = max(flagged, key=lambda f: sum(b - a for a, b in f["intervals"]))
            n = sum(b - a for a, b in top["intervals"])
            msg = (
                msg + "; " if msg else ""
            ) + f"{n} frames flagged by {top['code']}: {top.get('message', '')}"
    return msg


class PlanSummary:
    """The short human summary of a plan, accumulated row by row in bounded memory: counts, hours, reasons
    (with one example of each), where the source frames that were not kept went, and the first DETAIL_ROWS
    episodes (the manifest lists every one)."""

    DETAIL_ROWS = 1000
    SHORTER = "shorter_segment"  # valid frames of a segment that was not the longest (tiers.segments: all)

    def __init__(self):
        self.episodes = self.retained = self.pieces = 0
        self.reasons: dict[str, int] = {}
        self.examples: dict[str, str] = {}
        self.retained_frames = self.trimmed_frames = self.source_frames = 0
        self.retained_s = 0.0
        self.lost: dict[str, int] = {}  # reason -> source frames of retained episodes not kept
        self.rejected_frames: dict[str, int] = {}  # reason -> source frames of the episodes it rejected
        self.masked: dict[str, int] = {}  # detector -> episodes with a slot masked by it
        self.detail: list[dict] = []
        self._open: tuple[list[dict], np.ndarray] | None = None  # the current episode's findings, kept frames

    def add(self, r: dict) -> None:
        if r.get("segment_of"):  # another retained segment of the episode just added
            self.pieces += 1
            if self._open is not None:
                self._open[1][r["retained_start"] : r["retained_stop"]] = True
                self._open[0].extend(json.loads(r["findings"] or "[]"))  # its own trims
        else:
            self._close()
            self.episodes += 1
            self.source_frames += r["source_frames"] or 0
        if r["status"] == "retained":
            self.retained += 0 if r.get("segment_of") else 1
            self.retained_frames += r["retained_stop"] - r["retained_start"]
            self.trimmed_frames += (r["trim_prefix"] or 0) + (r["trim_suffix"] or 0)
            self.retained_s += r["duration_s"]
            if not r.get("segment_of"):
                kept = np.zeros(r["source_frames"] or 0, dtype=bool)
                kept[r["retained_start"] : r["retained_stop"]] = True
                self._open = (json.loads(r["findings"] or "[]"), kept)
                for code in {
                    m["code"] for m in json.loads(r.get("masked_slots") or "[]")
                }:  # once per episode
                    self.masked[code] = self.masked.get(code, 0) + 1
        else:
            self.reasons[r["reason"]] = self.reasons.get(r["reason"], 0) + 1
            self.rejected_frames[r["reason"]] = self.rejected_frames.get(r["reason"], 0) + (
                r["source_frames"] or 0
            )
            if r["reason"] not in self.examples:
                self.examples[r["reason"]] = f"{r['episode_key']}: {why(r)}"
        if len(self.detail) < self.DETAIL_ROWS:
            self.detail.append(
                {
                    "episode": r["episode_key"],
                    "source": r.get("source"),
                    "status": r["status"],
                    "reason": r["reason"],
                    "retained": [r["retained_start"], r["retained_stop"]],
                }
            )

    def _close(self) -> None:
        """Attributes each frame of the episode just finished that was not kept to the first finding that
        flagged it (trims included), else to the longest-segment rule."""
        if self._open is None:
            return
        findings, kept = self._open
        self._open = None
        left = ~kept
        for f in findings:
            for a, b in f.get("intervals") or []:
                n = int(left[a:b].sum())
                if n:
                    self.lost[f["code"]] = self.lost.get(f["code"], 0) + n
                    left[a:b] = False
        if left.any():
            self.lost[self.SHORTER] = self.lost.get(self.SHORTER, 0) + int(left.sum())

    def as_dict(self) -> dict:
        self._close()
        return {
            "episodes": self.episodes,
            "retained": self.retained,
            "rejected": self.episodes - self.retained,
            "segments_as_episodes": self.pieces,
            "rejected_by_reason": dict(sorted(self.reasons.items())),
            "reason_examples": dict(sorted(self.examples.items())),
            "retained_frames": int(self.retained_frames),
            "retained_hours": float(self.retained_s / 3600.0),
            "trimmed_frames": int(self.trimmed_frames),
            "source_frames": int(self.source_frames),
            "lost_frames_by_reason": dict(sorted(self.lost.items(), key=lambda kv: -kv[1])),
            "rejected_frames_by_reason": dict(sorted(self.rejected_frames.items(), key=lambda kv: -kv[1])),
            "masked_by_detector": dict(sorted(self.masked.items())),
            "episodes_detail": self.detail,  # the first DETAIL_ROWS in source order
        }


def summary(rows) -> dict:
    s = PlanSummary()
    for r in rows:
        s.add(r)
    return s.as_dict()
