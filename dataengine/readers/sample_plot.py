"""`dataengine sample`: a grid of what training sees, one row per sample: each view at n, n + 32 and n + 64
(grey where unavailable), and the normalised action chunk of the supervised slots (padding shaded)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dataengine.base.atomic import write_bytes
from dataengine.core.layout import canonical_layout
from dataengine.readers.loader import FUTURE, VIEWS, MixtureIterableDataset


def plot_samples(source: Path, n: int, save: Path, seed: int = 0, image_size: int = 224) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lay = canonical_layout()
    ds = MixtureIterableDataset(source, seed=seed, image_size=image_size, limit=n)
    samples = [ds.builder.build(*d) for d in ds.draws(0, 1)]
    cols = len(VIEWS) * (1 + len(FUTURE)) + 2
    fig = plt.figure(figsize=(1.6 * cols, 1.9 * len(samples)), layout="constrained")
    grid = fig.add_gridspec(len(samples), cols)
    names = lay.slot_names()
    for r, s in enumerate(samples):
        c = 0
        for v, view in enumerate(VIEWS):
            pics = [(s["images"][v], s["image_mask"][v], "n")] + [
                (s["future_images"][v, j], s["future_mask"][v, j], f"n+{f}") for j, f in enumerate(FUTURE)
            ]
            for img, ok, label in pics:
                ax = fig.add_subplot(grid[r, c])
                ax.imshow(img.transpose(1, 2, 0) if ok else np.full((8, 8, 3), 200, np.uint8))
                ax.set_xticks([])
                ax.set_yticks([])
                if r == 0:
                    ax.set_title(f"{view} {label}", fontsize=7)
                c += 1
        ax = fig.add_subplot(grid[r, c:])
        m = s["action_mask"][0]
        t = np.arange(len(s["actions"]))
        dims = np.flatnonzero(m)
        shown = dims[:12]  # a readable legend; the title says how many are left out
        for d in shown:
            ax.plot(t[~s["action_is_pad"]], s["actions"][~s["action_is_pad"], d], lw=0.8, label=names[d])
        pad = np.flatnonzero(s["action_is_pad"])
        if len(pad):
            ax.axvspan(pad[0], len(t), color="0.9")
        more = f" [{len(shown)}/{len(dims)} dims]" if len(dims) > len(shown) else ""
        ax.set_title(f"{s['episode_uid'][:8]} n={int(s['n'])}{more}: {s['task'][:28]}", fontsize=7)
        ax.tick_params(labelsize=6)
        if len(shown):  # every row its own legend: rows can be different robots
            ax.legend(fontsize=5, ncol=2, loc="upper right")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    write_bytes(Path(save), buf.getvalue())
