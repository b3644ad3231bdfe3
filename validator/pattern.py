"""The synthetic sources' frame pattern, read from its specification (dataengine synth, after LeRobot's
test fixtures), not from the engine's code: the top half of the picture is a 2 x 8 grid of black/white
blocks spelling a 16-bit frame counter (bit b at row b // 8, column b % 8, least significant first); the
bottom half is a gradient tinted per view, BGR primary (40, 160, 220), wrist_left (60, 200, 90),
wrist_right (200, 90, 60), scaled by a ramp between 0.3 and 1.0.

Both are read from the decoded YUV 4:2:0 planes directly (no RGB conversion of the whole picture): the
code from the luma of each block's central patch (every 2nd row and column), the tint from the mean Y, U
and V of the bottom half (every 4th row and column), converted to RGB with BT.601 (limited range) once.
"""

from __future__ import annotations

import numpy as np

TINT_BGR = {"primary": (40, 160, 220), "wrist_left": (60, 200, 90), "wrist_right": (200, 90, 60)}
_WEIGHTS = 1 << np.arange(16).reshape(2, 8)
_TINTS = np.array(list(TINT_BGR.values()), dtype=np.float64)  # one row per view, in TINT_BGR's order
_TINT_NORMS = np.linalg.norm(_TINTS, axis=1)


def planes(yuv420: np.ndarray, h: int, w: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split PyAV's (3h/2, w) yuv420p array into Y (h, w), U and V (h/2, w/2)."""
    q = (h // 2) * (w // 2)
    chroma = yuv420[h:].ravel()
    return yuv420[:h], chroma[:q].reshape(h // 2, w // 2), chroma[q : 2 * q].reshape(h // 2, w // 2)


def read_code(y: np.ndarray) -> int:
    """The counter spelled by the code blocks, from the luma plane (H, W)."""
    h, w = y.shape
    bh, bw = (h // 2) // 2, w // 8
    grid = y[: 2 * bh, : 8 * bw].reshape(2, bh, 8, bw)[:, bh // 4 : bh - bh // 4, :, bw // 4 : bw - bw // 4]
    bits = grid[:, ::2, :, ::2].mean(axis=(1, 3)) > 127  # every 2nd row and column of a flat patch
    return int((bits * _WEIGHTS).sum())


def tint_view(y: np.ndarray, u: np.ndarray, v: np.ndarray) -> str | None:
    """The view whose tint the bottom half carries (direction of its mean colour), or None if none fits."""
    h = y.shape[0]
    # every 4th row and column: the tint is one colour scaled by a smooth ramp
    my = float(y[h // 2 + 2 :: 4, ::4].mean()) - 16.0
    mu = float(u[h // 4 + 1 :: 4, ::4].mean()) - 128.0
    mv = float(v[h // 4 + 1 :: 4, ::4].mean()) - 128.0
    bgr = np.array([1.164 * my + 2.017 * mu, 1.164 * my - 0.392 * mu - 0.813 * mv, 1.164 * my + 1.596 * mv])
    cos = (_TINTS @ bgr) / (np.linalg.norm(bgr) * _TINT_NORMS + 1e-9)  # every view at once
    k = int(np.argmax(cos))  # the first of equals, as a loop over TINT_BGR would pick
    return list(TINT_BGR)[k] if cos[k] > 0.97 else None
