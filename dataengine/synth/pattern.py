"""Camera frames that carry their own index in their pixels (after LeRobot's test fixtures).

The top half of the image is a 2 x 8 grid of black/white blocks holding a 16-bit frame index, large enough
to survive JPEG and lossy video coding at small resolutions; the bottom half is a smooth gradient tinted
per view so views are told apart. Decoding thresholds each block's central patch.
"""

from __future__ import annotations

import numpy as np

BITS = 16
ROWS, COLS = 2, 8
VIEW_TINT = {"primary": (40, 160, 220), "wrist_left": (60, 200, 90), "wrist_right": (200, 90, 60)}


def _block(h: int, w: int, bit: int) -> tuple[slice, slice]:
    r, c = divmod(bit, COLS)
    bh, bw = (h // 2) // ROWS, w // COLS
    return slice(r * bh, (r + 1) * bh), slice(c * bw, (c + 1) * bw)


def render_frame(index: int, width: int, height: int, view: str = "primary") -> np.ndarray:
    """(H, W, 3) uint8 BGR image whose code blocks spell `index`."""
    if not 0 <= index < 2**BITS:
        raise ValueError(f"frame index {index} does not fit in {BITS} bits")
    img = np.empty((height, width, 3), dtype=np.uint8)
    tint = np.array(VIEW_TINT.get(view, (128, 128, 128)), dtype=np.float64)
    ramp = (
        np.linspace(0.3, 1.0, width)[None, :, None]
        * np.linspace(1.0, 0.6, height - height // 2)[:, None, None]
    )
    img[height // 2 :] = (ramp * tint).astype(np.uint8)
    img[: height // 2] = 0
    for b in range(BITS):
        if (index >> b) & 1:
            rs, cs = _block(height, width, b)
            img[rs, cs] = 255
    return img


def decode_frame(img: np.ndarray) -> int:
    """The index `render_frame` wrote, read back from a (possibly lossy) decoded image (BGR or RGB)."""
    h, w = img.shape[:2]
    gray = img.mean(axis=2) if img.ndim == 3 else img
    value = 0
    for b in range(BITS):
        rs, cs = _block(h, w, b)
        hh, ww = rs.stop - rs.start, cs.stop - cs.start
        patch = gray[rs.start + hh // 4 : rs.stop - hh // 4, cs.start + ww // 4 : cs.stop - ww // 4]
        if patch.mean() > 127:
            value |= 1 << b
    return value
