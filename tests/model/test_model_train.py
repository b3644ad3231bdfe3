"""Training MM-ABC (tiny config) on a converted dataset: the loss falls, 5-step samples beat the mean chunk
on held-out frames, resume is exact, DDP matches one process, and the CLI works end to end."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from dataengine.readers.loader import MixtureIterableDataset, collate
from model.train import load_checkpoint, train

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def mixture(synth_dataset, tmp_path_factory):
    from dataengine.corpus.mixture import build

    p = tmp_path_factory.mktemp("mm") / "mixture.json"
    p.write_text(json.dumps(build([synth_dataset], cap=1.0)))
    return p


def test_tiny_training_learns(mixture, tmp_path):
    # about 1.5 min on one core. Measured (loss fall; held-out mean-chunk error / model error): 300 steps at
    # lr 1e-3 / 3e-4: 17.4x, 9.4x; these 150 at 2e-3 / 6e-4: 7.1x, 2.2x; 120 at 3e-3 / 1e-3: 5.5x, 1.4x
    steps, bs = 150, 8
    r = train(mixture, tmp_path / "ck", "tiny", steps, bs, lr_expert=2e-3, lr_backbone=6e-4, ckpt_every=1000)
    a = np.array(r["action"])
    ratio = a[:5].mean() / a[-10:].mean()
    print(f"action loss {a[:5].mean():.4f} -> {a[-10:].mean():.4f}: fell {ratio:.1f}x")
    assert ratio >= 5
    # held-out frames: never drawn in training, with a full chunk ahead
    ds = MixtureIterableDataset(mixture, seed=0, image_size=64, limit=steps * bs)
    seen = set(ds.draws(0, 1))
    model, _ = load_checkpoint(tmp_path / "ck")
    model.eval()
    train_actions = [ds.builder.build(*d) for d in list(seen)[:200]]
    mean_chunk = np.mean([s["actions"] for s in train_actions], axis=(0, 1))  # per dim, over time
    p = ds.profiles[0]
    rng = np.random.default_rng(1)
    held = []
    while len(held) < 24:
        ei = int(rng.integers(len(p.episodes)))
        n = int(rng.integers(0, p.episodes[ei].length - 64))
        if (0, ei, n) not in seen:
            held.append(ds.builder.build(0, ei, n))
    b = collate(held)
    x_hat = model.sample(b, generator=torch.Generator().manual_seed(0)).numpy()
    m = b["action_mask"].numpy()
    x = b["actions"].numpy()
    mse_model = ((x_hat - x) ** 2)[m].mean()
    mse_mean = ((mean_chunk[None, None] - x) ** 2)[m].mean()
    print(f"held-out MSE: 5-step samples {mse_model:.4f}, mean chunk {mse_mean:.4f}")
    assert mse_model < mse_mean


def _params(path):
    from safetensors.torch import load_file

    return load_file(str(path / "model.safetensors"))


def test_resume_is_exact(mixture, tmp_path):
    train(mixture, tmp_path / "a", "tiny", 4, 4, ckpt_every=2)
    train(mixture, tmp_path / "b", "tiny", 2, 4, ckpt_every=2)
    r = train(mixture, tmp_path / "b", "tiny", 4, 4, resume=True, ckpt_every=2)
    assert r["start"] == 2
    a, b = _params(tmp_path / "a"), _params(tmp_path / "b")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    log = (tmp_path / "b" / "loss.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in log] == ["step", "1", "2", "3", "4"]
    # a run that died after logging step 5 but before its checkpoint: step 5 is trained again, logged once
    with open(tmp_path / "b" / "loss.csv", "a") as fh:
        fh.write("5,9,9,9\n")
    train(mixture, tmp_path / "b", "tiny", 5, 4, resume=True, ckpt_every=2)
    log = (tmp_path / "b" / "loss.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in log] == ["step", "1", "2", "3", "4", "5"] and "9,9,9" not in log[
        -1
    ]


def test_resume_refuses_what_would_not_be_exact(mixture, tmp_path):
    ck = tmp_path / "ck"
    train(mixture, ck, "tiny", 2, 2, ckpt_every=2)
    with pytest.raises(ValueError, match="trained with --batch-size 2, not 4"):
        train(mixture, ck, "tiny", 3, 4, resume=True)
    with pytest.raises(ValueError, match="trained with --seed 0, not 1"):
        train(mixture, ck, "tiny", 3, 2, resume=True, seed=1)
    other = tmp_path / "other.json"  # another mixture: another data stream
    other.write_text(json.dumps({**json.loads(mixture.read_text()), "sha256": "0" * 64}))
    with pytest.raises(ValueError, match="trained with --mixture"):
        train(other, ck, "tiny", 3, 2, resume=True)
    from model.config import tiny
    from model.teacher import RandomConvTeacher

    probe = torch.zeros(2, 3, 64, 64, dtype=torch.uint8)
    n = torch.export.Dim("n", min=1)
    program = torch.export.export(RandomConvTeacher(tiny()), (probe,), dynamic_shapes={"images": {0: n}})
    torch.export.save(program, str(tmp_path / "t.pt2"))
    with pytest.raises(ValueError, match="trained with --teacher random, not .*t.pt2"):
        train(mixture, ck, "tiny", 3, 2, resume=True, teacher=str(tmp_path / "t.pt2"))
    assert [p.name for p in ck.glob("trainer_state-*.pt")] == ["trainer_state-00000002.pt"]
    state = torch.load(ck / "trainer_state-00000002.pt", weights_only=False)
    torch.save({**state, "step": 1}, ck / "trainer_state-00000002.pt")
    with pytest.raises(ValueError, match="holds the optimizer state of step 1, not 2"):
        train(mixture, ck, "tiny", 3, 2, resume=True)
    (ck / "trainer_state-00000002.pt").unlink()  # e.g. a run killed while it wrote: the old one is gone
    with pytest.raises(FileNotFoundError, match="trainer_state-00000002.pt: missing"):
        train(mixture, ck, "tiny", 3, 2, resume=True)


def test_sampling_uses_the_checkpoints_normalisation(mixture, synth_dataset, tmp_path):
    """A dataset whose statistics were recomputed since training is still normalised as in training."""
    from dataengine.readers.loader import EpisodeDataset
    from model.inference import use_trained_normalization

    train(mixture, tmp_path / "ck", "tiny", 1, 2, ckpt_every=1)
    _, info = load_checkpoint(tmp_path / "ck")
    p = EpisodeDataset(synth_dataset, image_size=64).profiles[0]
    want = p.action_norm.scale.copy(), p.state_norm.offset.copy()
    p.action_norm.scale = p.action_norm.scale * 3  # as if normalization.json had changed
    p.state_norm.offset = p.state_norm.offset + 1
    use_trained_normalization(p, info["profiles"])
    np.testing.assert_array_equal(p.action_norm.scale, want[0])
    np.testing.assert_array_equal(p.state_norm.offset, want[1])
    unseen = EpisodeDataset(synth_dataset, image_size=64).profiles[0]
    unseen.name, before = "never_trained", unseen.action_norm
    use_trained_normalization(unseen, info["profiles"])
    assert unseen.action_norm is before  # a profile the model never saw keeps its own statistics


def test_last_layer_is_taken_after_the_final_norm():
    from model.backbone import build_backbone, tapped_states
    from model.config import tiny
    from model.prompt import PromptBuilder

    cfg = tiny()
    bb = build_backbone(cfg).eval()
    imgs = torch.randint(0, 255, (1, 3, 3, 64, 64), dtype=torch.uint8)
    prompt, _ = PromptBuilder(cfg)(imgs, torch.ones(1, 3, dtype=torch.bool), ["pick the cube"])
    seen = {}
    lm = bb.model.language_model
    h = lm.layers[-1].register_forward_hook(
        lambda m, i, o: seen.__setitem__("pre", o[0] if isinstance(o, tuple) else o)
    )
    with torch.no_grad():
        hs = bb(**prompt, output_hidden_states=True).hidden_states
        (tapped,) = tapped_states(bb, prompt, (cfg.num_layers - 1,))
    h.remove()
    assert len(hs) == cfg.num_layers + 1
    torch.testing.assert_close(hs[-1], lm.norm(seen["pre"]))  # H^{last} = post-norm output
    torch.testing.assert_close(tapped, lm.norm(seen["pre"]))  # and that is what the context is built on


def _ddp_worker(rank, world, mixture, out, port):
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port), RANK=str(rank), WORLD_SIZE=str(world))
    torch.set_num_threads(1)
    train(mixture, out, "tiny", 2, 4, ckpt_every=2)  # joins and leaves the process group itself


def test_ddp_two_processes_match_one(mixture, tmp_path):
    import socket

    import torch.multiprocessing as mp

    train(mixture, tmp_path / "single", "tiny", 2, 4, ckpt_every=2)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    mp.start_processes(_ddp_worker, args=(2, mixture, tmp_path / "ddp", port), nprocs=2, start_method="spawn")
    a, b = _params(tmp_path / "single"), _params(tmp_path / "ddp")
    torch.manual_seed(0)
    from model.config import tiny
    from model.policy import MMABC

    init = {k: v for k, v in MMABC(tiny()).state_dict().items() if k in a}
    da = torch.cat([(a[k] - init[k]).flatten() for k in a])
    db = torch.cat([(b[k] - init[k]).flatten() for k in a])
    cos = float(da @ db / (da.norm() * db.norm()))
    rel = float((da - db).norm() / da.norm())
    print(f"DDP vs single process after 2 steps: update cosine {cos:.5f}, relative difference {rel:.2e}")
    assert cos > 0.9999 and rel < 1e-3


def test_cli_train_and_sample(mixture, synth_dataset, tmp_path):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "train",
            "--mixture",
            str(mixture),
            "--steps",
            "2",
            "--batch-size",
            "2",
            "--out",
            str(tmp_path / "ck"),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "ck" / "model.safetensors").is_file() and (tmp_path / "ck" / "loss.csv").is_file()
    base = [sys.executable, "-m", "model.cli", "train", "--mixture", str(mixture), "--batch-size", "2"]
    r = subprocess.run(
        [*base, "--steps", "2", "--out", str(tmp_path / "ck")], capture_output=True, text=True, env=env
    )
    assert r.returncode == 2 and "holds a checkpoint (step 2)" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(
        [*base, "--steps", "2", "--out", str(tmp_path / "ck"), "--resume"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0 and "already at step 2" in r.stdout, r.stdout + r.stderr
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "sample",
            "--checkpoint",
            str(tmp_path / "ck"),
            "--dataset",
            str(synth_dataset),
            "--episode",
            "1",
            "--frame",
            "5",
            "--plot",
            str(tmp_path / "p.png"),
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert "MSE over" in r.stdout and (tmp_path / "p.png").stat().st_size > 10_000
    assert "RMSE by segment: left.joints " in r.stdout and " rad" in r.stdout
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "sample",
            "--checkpoint",
            str(tmp_path / "ck"),
            "--dataset",
            str(synth_dataset),
            "--episode",
            "99",
        ],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2 and "no episode 99" in r.stderr and "Traceback" not in r.stderr


def test_predicted_rotations_are_projected_onto_so3():
    from dataengine.core.layout import canonical_layout
    from dataengine.core.rotations import rot6d_to_matrix
    from dataengine.readers.loader import project_rotations

    sl = canonical_layout().slice("right.eef_rot6d")
    pred = np.random.default_rng(0).normal(size=(64, 80))
    mask = np.zeros((64, 80), dtype=bool)
    mask[:, sl] = True
    out = project_rotations(pred, mask)
    r = rot6d_to_matrix(out[:, sl])
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-9)
    untouched = np.ones(80, dtype=bool)
    untouched[sl] = False
    np.testing.assert_array_equal(out[:, untouched], pred[:, untouched])


def test_holdout_episodes_are_never_drawn_and_eval_scores_exactly_them(mixture, tmp_path):
    from model.evaluate import heldout_errors

    ds = MixtureIterableDataset(mixture, seed=0, image_size=64, limit=3000, holdout=0.4)
    n = len(ds.profiles[0].episodes)
    held = ds.held_out()
    assert held == [(0, ei) for ei in range(n - int(0.4 * n), n)] and held
    drawn = {ei for _, ei, _ in ds.draws(0, 1)}
    assert drawn == set(range(n - len(held)))
    with pytest.raises(ValueError, match="holdout 1.0"):
        MixtureIterableDataset(mixture, holdout=1.0)
    train(mixture, tmp_path / "ck", "tiny", 2, 2, holdout=0.4, ckpt_every=1000)
    r = heldout_errors(tmp_path / "ck", mixture, frames=3)
    uids = [ds.profiles[0].episodes[ei].uid for _, ei in held]
    assert r["episodes"] == uids and r["chunks"] == 3 * len(held)
    assert 0 < r["repeat_state"] and 0 < r["mean_chunk"] and np.isfinite(r["model"])
    # a checkpoint trained on every episode has nothing held out
    train(mixture, tmp_path / "all", "tiny", 1, 2, ckpt_every=1000)
    with pytest.raises(ValueError, match="no --holdout"):
        heldout_errors(tmp_path / "all", mixture)
    # resuming with another holdout would train on other episodes: refused
    with pytest.raises(ValueError, match="holdout"):
        train(mixture, tmp_path / "ck", "tiny", 3, 2, holdout=0.2, resume=True, ckpt_every=1000)


def test_cli_eval_prints_the_three_numbers(mixture, tmp_path):
    train(mixture, tmp_path / "ck", "tiny", 1, 2, holdout=0.4, ckpt_every=1000)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "eval",
            "--checkpoint",
            str(tmp_path / "ck"),
            "--mixture",
            str(mixture),
            "--frames",
            "2",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "model " in r.stdout and "mean chunk" in r.stdout and "repeat state" in r.stdout
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "train",
            "--mixture",
            str(mixture),
            "--loss-weighting",
            "cubic",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--loss-weighting 'cubic'" in r.stderr
