"""`mmabc eval`: held-out sample error of a checkpoint against the two baselines a policy must beat.

On the episodes the checkpoint was trained without (`mmabc train --holdout F`: the last fraction of each
dataset's episodes), at frames spread evenly over each held-out episode, three normalised MSEs over the
supervised entries of the 64-step chunk:
- model: 5-step Euler samples (seeded);
- mean chunk: each dataset's mean normalised chunk (per step and channel) over frames drawn from its
  training episodes;
- repeat state: every step of the chunk is the current state, for channels the state also supervises (the
  state denormalised, then normalised as an action); other channels take the mean chunk's value.
All three are scored on the same chunks and entries, in the normalisation the checkpoint was trained with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from dataengine.readers.loader import MixtureIterableDataset, collate

from .inference import use_trained_normalization
from .train import checkpoint_config, load_checkpoint


def heldout_errors(
    checkpoint: Path, mixture: Path, frames: int = 8, seed: int = 0, train_draws: int = 512, batch: int = 16
) -> dict:
    """`frames` per held-out episode; returns the three MSEs, the chunk count and the held-out episodes."""
    cfg = checkpoint_config(checkpoint)
    model, info = load_checkpoint(checkpoint, with_future=False)
    model.eval()
    holdout = float(info["trainer"].get("holdout", 0.0))
    if holdout <= 0:
        raise ValueError(
            f"{checkpoint}: trained on every episode (no --holdout), so nothing is held out to evaluate on"
        )
    ds = MixtureIterableDataset(mixture, seed=seed, image_size=cfg.image_size, holdout=holdout)
    for p in ds.profiles:
        use_trained_normalization(p, info["profiles"])
    held = ds.held_out()
    if not held:
        raise ValueError(f"{mixture}: holdout {holdout} leaves no episode out (too few episodes per dataset)")
    # the mean chunk of each dataset, from its training frames
    draws = MixtureIterableDataset(
        mixture, seed=seed + 1, image_size=cfg.image_size, holdout=holdout, limit=train_draws
    )
    total = np.zeros((len(ds.profiles), cfg.chunk, cfg.state_dims))
    count = np.zeros_like(total)
    for pi, ei, n in draws.draws(0, 1):
        s = ds.builder.build(pi, ei, n)
        total[pi] += np.where(s["action_mask"], s["actions"], 0.0)
        count[pi] += s["action_mask"]
    mean_chunk = total / np.maximum(count, 1)
    samples = []
    for pi, ei in held:
        length = ds.profiles[pi].episodes[ei].length
        for n in np.unique(np.linspace(0, length - 1, frames).astype(int)):
            samples.append(ds.builder.build(pi, ei, int(n)))
    err = {"model": 0.0, "mean_chunk": 0.0, "repeat_state": 0.0}
    valid = 0
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for i in range(0, len(samples), batch):
            part = samples[i : i + batch]
            b = collate(part)
            x_hat = model.sample(b, generator=gen).numpy().astype(np.float64)
            for k, s in enumerate(part):
                m, x = s["action_mask"], s["actions"].astype(np.float64)
                pi = int(s["profile_id"])
                prof = ds.profiles[pi]
                mc = mean_chunk[pi]
                both = prof.state_mask & prof.action_mask
                state = prof.state_norm.denormalize(s["state"].astype(np.float64), prof.state_mask)
                rep = np.where(both, prof.action_norm.normalize(state, both), 0.0)
                repeat = np.where(both[None], rep[None], mc)
                err["model"] += float(((x_hat[k] - x) ** 2)[m].sum())
                err["mean_chunk"] += float(((mc - x) ** 2)[m].sum())
                err["repeat_state"] += float(((repeat - x) ** 2)[m].sum())
                valid += int(m.sum())
    out = {k: v / max(valid, 1) for k, v in err.items()}
    out.update(
        chunks=len(samples), entries=valid, episodes=[ds.profiles[pi].episodes[ei].uid for pi, ei in held]
    )
    return out
