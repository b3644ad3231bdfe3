"""A quality finding: a detector's verdict on an episode or its flagged frames, with the reason code,
threshold and measured value that explain it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Finding:
    tier: int
    code: str
    message: str
    threshold: float | str | None = None
    value: float | None = None
    frames: np.ndarray | None = None  # (T,) bool for per-frame findings; None for episode verdicts
    # a per-frame finding that also rejects the episode: the disagreement is systematic (a contract
    # mistake, e.g. a wrong unit), so no segment of it is trustworthy
    verdict: bool = False
    # slots this finding masks for the whole episode instead of flagging frames: (feature, slot), feature
    # "state" or "action"; one suspect channel is dropped, the episode and its other channels kept
    masked: tuple[tuple[str, int], ...] = ()

    def intervals(self) -> list[list[int]]:
        return mask_intervals(self.frames) if self.frames is not None else []

    def as_dict(self) -> dict:
        return {
            "tier": self.tier,
            "code": self.code,
            "message": self.message,
            "threshold": self.threshold,
            "value": self.value,
            "intervals": self.intervals(),
            "frames": int(self.frames.sum()) if self.frames is not None else None,
            **({"masked": [[f, int(d)] for f, d in self.masked]} if self.masked else {}),
        }


def mask_intervals(mask: np.ndarray) -> list[list[int]]:
    """Half-open [start, stop) runs of True."""
    m = np.asarray(mask, dtype=bool)
    if not m.any():
        return []
    d = np.diff(np.r_[0, m.astype(np.int8), 0])
    return [[int(a), int(b)] for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True)]


def per_frame(tier, code, mask, message, threshold=None, value=None) -> Finding | None:
    if not mask.any():
        return None
    return Finding(tier, code, message, threshold, None if value is None else float(value), mask)
