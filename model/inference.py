"""`mmabc sample`: one chunk predicted from a recorded observation, against the recorded chunk."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch

from dataengine.core.layout import canonical_layout
from dataengine.readers.loader import EpisodeDataset, collate, project_rotations

from .train import checkpoint_config, load_checkpoint


def predict(
    checkpoint: Path, dataset: Path, episode: int, frame: int, plot: Path | None = None, seed: int = 0
) -> dict:
    # the request is checked against the dataset before the (slow) model is built
    ds = EpisodeDataset(dataset, image_size=checkpoint_config(checkpoint).image_size)
    eps = ds.profiles[0].episodes
    ei = next((k for k, e in enumerate(eps) if e.index == episode), None)
    if ei is None:
        raise ValueError(f"{dataset}: no episode {episode} (it has {len(eps)}: 0..{len(eps) - 1})")
    if not 0 <= frame < eps[ei].length:
        raise ValueError(f"{dataset}: episode {episode} has frames 0..{eps[ei].length - 1}, not {frame}")
    model, info = load_checkpoint(checkpoint, with_future=False)  # inference never builds the future branch
    model.eval()
    use_trained_normalization(ds.profiles[0], info["profiles"])
    s = ds.builder.build(0, ei, frame)
    b = collate([s])
    x_hat = model.sample(b, generator=torch.Generator().manual_seed(seed))[0].numpy().astype(np.float64)
    m = s["action_mask"]
    norm = ds.profiles[0].action_norm
    pred = project_rotations(norm.denormalize(x_hat, m), m)
    rec = norm.denormalize(s["actions"].astype(np.float64), m)
    valid = int(m.sum())
    r = {
        "valid": valid,
        "mse": float(((pred - rec) ** 2)[m].mean()) if valid else 0.0,
        "mse_norm": float(((x_hat - s["actions"]) ** 2)[m].mean()) if valid else 0.0,
        # per segment, in its own units: one MSE over metres, radians and m/s together means little
        "rmse": {
            seg.name: (
                float(np.sqrt(((pred - rec)[:, seg.start : seg.stop] ** 2)[mk].mean())),
                ", ".join(dict.fromkeys(u for u in seg.units if u != "1")),
            )
            for seg in canonical_layout().segments
            if (mk := m[:, seg.start : seg.stop]).any()
        },
    }
    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        names = canonical_layout().slot_names()
        dims = np.flatnonzero(m[0])
        cols = 6
        rows = int(np.ceil(len(dims) / cols))
        fig, axes = plt.subplots(
            rows, cols, figsize=(2.4 * cols, 1.8 * rows), squeeze=False, layout="constrained"
        )
        for ax in axes.ravel():
            ax.axis("off")
        ok = ~s["action_is_pad"]
        t = np.arange(len(ok))
        for ax, d in zip(axes.ravel(), dims, strict=False):
            ax.axis("on")
            ax.plot(t[ok], rec[ok, d], color="k", lw=1, label="recorded")
            ax.plot(t[ok], pred[ok, d], color="#e4572e", lw=1, label="predicted")
            ax.set_title(names[d], fontsize=7)
            ax.tick_params(labelsize=6)
        axes.ravel()[0].legend(fontsize=6)
        fig.suptitle(f"episode {episode}, frame {frame}: 5-step sample vs recorded chunk", fontsize=9)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=100)
        plt.close(fig)
        Path(plot).parent.mkdir(parents=True, exist_ok=True)
        Path(plot).write_bytes(buf.getvalue())
    return r


def use_trained_normalization(profile, trained: list[dict]) -> None:
    """A profile the model was trained on is normalised (and its prediction denormalised) exactly as in
    training, with the statistics the checkpoint carries, even if the dataset's own were recomputed since.
    A profile it never saw keeps the dataset's statistics."""
    from dataengine.readers.loader import Normalizer

    for p in trained:
        if p.get("name") == profile.name and "normalization" in p:
            mode = p.get("mode", "quantile")
            profile.state_norm = Normalizer(p["normalization"], "observation.state", mode)
            profile.action_norm = Normalizer(p["normalization"], "action", mode)
            return
