"""The synthetic sources' frame pattern, read from its specification (dataengine synth, after LeRobot's
test fixtures), not from the engine's code: the top half of the picture is a 2 x 8 grid of black/white
blocks spelling a 16-bit frame counter (bit b at row b // 8, column b % 8, least significant first); the
bottom half is a gradient tinted per view, BGR primary (40, 160, 220), wrist_left (60, 200, 90),
wrist_right (200, 90, 60), scaled by a ramp between 0.3 and 1.0."""

from __future__ import annotations

import numpy as np

TINT_BGR = {"primary": (40, 160, 220), "wrist_left": (60, 200, 90), "wrist_right": (200, 90, 60)}


def read_code(rgb: np.ndarray) -> int:
    """The counter spelled by the code blocks of an (H, W, 3) RGB frame."""
    h, w = rgb.shape[:2]
    gray = rgb.astype(np.float32).mean(axis=2)
    bh, bw = (h // 2) // 2, w // 8
    code = 0
    for bit in range(16):
        r, c = divmod(bit, 8)
        y0, x0 = r * bh, c * bw
        patch = gray[y0 + bh // 4 : y0 + bh - bh // 4, x0 + bw // 4 : x0 + bw - bw // 4]
        if patch.mean() > 127:
            code |= 1 << bit
    return code


def tint_view(rgb: np.ndarray) -> str | None:
    """The view whose tint the bottom half carries (direction of its mean colour), or None if none fits."""
    h = rgb.shape[0]
    mean = rgb[h // 2 + 2 :].reshape(-1, 3).astype(np.float64).mean(axis=0)[::-1]  # as BGR
    best, score = None, -1.0
    for view, bgr in TINT_BGR.items():
        t = np.asarray(bgr, dtype=np.float64)
        cos = float(mean @ t / (np.linalg.norm(mean) * np.linalg.norm(t) + 1e-9))
        if cos > score:
            best, score = view, cos
    return best if score > 0.97 else None
