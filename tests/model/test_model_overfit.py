"""The policy learns what the engine feeds it: MM-ABC (tiny config) overfits one converted episode. Its own
file, so pytest-xdist runs it beside test_model_train.py's learning test rather than after it."""

import subprocess
import sys

import numpy as np
import pytest
import torch

from dataengine.readers.loader import collate
from model.train import load_checkpoint, train

pytestmark = pytest.mark.slow  # a conversion and 140 training steps: make test-fast leaves it out

torch.set_num_threads(1)


def test_tiny_overfits_one_short_episode(tmp_path):
    """The policy learns what the engine feeds it: trained on one 4 s synthetic episode (100 frames), its
    5-step samples on those frames reach 0.2x the mean chunk's error (measured 0.063x at these 140 steps and
    lr 1.5e-3 / 4.5e-4; 0.062x at 200 steps and 1e-3 / 3e-4). At the paper's d(t)^-2 weighting the same 140
    steps reach only 0.91x (200 steps at 1e-3: 0.58x): the t = 0 prediction is still the mean chunk."""
    from dataengine.readers.loader import EpisodeDataset
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp_path / "src", SynthConfig(fmt="ros2-mcap", episodes=1, seed=0, duration_s=4.0))
    ds_path = tmp_path / "ds"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "convert",
            str(tmp_path / "src" / "contract.yaml"),
            "-o",
            str(ds_path),
        ],
        check=True,
        capture_output=True,
    )
    train(ds_path, tmp_path / "ck", "tiny", 140, 8, lr_expert=1.5e-3, lr_backbone=4.5e-4, ckpt_every=1000)
    ds = EpisodeDataset(ds_path, image_size=64)
    assert len(ds) == 100
    model, _ = load_checkpoint(tmp_path / "ck")
    model.eval()
    samples = [ds[i] for i in range(len(ds))]
    x = np.stack([s["actions"] for s in samples])
    m = np.stack([s["action_mask"] for s in samples])
    mean_chunk = (x * m).sum(0) / np.maximum(m.sum(0), 1)
    with torch.no_grad():
        x_hat = np.concatenate(
            [
                model.sample(collate(samples[i : i + 25]), generator=torch.Generator().manual_seed(0)).numpy()
                for i in range(0, len(samples), 25)
            ]
        )
    err_model = ((x_hat - x) ** 2)[m].mean()
    err_mean = ((mean_chunk[None] - x) ** 2)[m].mean()
    print(
        f"own frames: 5-step samples {err_model:.4f}, mean chunk {err_mean:.4f} ({err_model / err_mean:.3f}x)"
    )
    assert err_model <= 0.2 * err_mean
