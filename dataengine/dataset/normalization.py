"""Normalisation of the 80-D vectors, per profile and dim, from meta/normalization.json: numpy only, so
that the mixture step checks statistics without torch (the [loader] extra)."""

from __future__ import annotations

import numpy as np

from dataengine.base.errors import EngineError
from dataengine.core.layout import canonical_layout


class Normalizer:
    """Per-dim affine map of one profile and feature: y = (x - offset) / scale on the normalised dims."""

    def __init__(self, norm: dict, feature: str, mode: str = "quantile"):
        f = norm["features"][feature]
        eps = float(norm.get("eps", 1e-8))
        self.mask = np.asarray(f["mask"], dtype=bool)
        identity = np.asarray(norm["identity"], dtype=bool)
        if mode == "quantile":
            lo, hi = np.asarray(f["quantile"]["low"]), np.asarray(f["quantile"]["high"])
            self.offset, self.scale = (lo + hi) / 2, np.maximum((hi - lo) / 2, eps)
        elif mode == "mean_std":
            self.offset, self.scale = (
                np.asarray(f["mean_std"]["mean"]),
                np.maximum(np.asarray(f["mean_std"]["std"]), eps),
            )
        else:
            raise EngineError(f"normalisation mode {mode!r}: choose quantile or mean_std")
        self.offset = np.where(identity, 0.0, self.offset)
        self.scale = np.where(identity, 1.0, self.scale)

    def normalize(self, x: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        m = self.mask if mask is None else (mask & self.mask)
        return np.where(m, (x - self.offset) / self.scale, 0.0)

    def denormalize(self, y: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        m = self.mask if mask is None else (mask & self.mask)
        return np.where(m, y * self.scale + self.offset, 0.0)


def project_rotations(actions: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Denormalised (T, 80) actions with every fully supervised 6-D rotation segment projected onto SO(3)
    (Gram-Schmidt, the layout's convention): what a controller would execute from a predicted chunk."""
    from dataengine.core.rotations import matrix_to_rot6d, rot6d_to_matrix

    out = np.array(actions, dtype=np.float64, copy=True)
    for seg in canonical_layout().segments:
        if seg.kind == "eef_rot6d" and mask[:, seg.start : seg.stop].all():
            out[:, seg.start : seg.stop] = matrix_to_rot6d(rot6d_to_matrix(out[:, seg.start : seg.stop]))
    return np.nan_to_num(out)
