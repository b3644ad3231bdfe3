"""MM-ABC figures: tiny-config training steps/s, 5-step sampling latency with cached context K/V vs
recomputing the context at every Euler step (a ratio from the same run), the paper config's expert
parameter count and FLOPs per sample, by calculation, and (`--learn`) whether the policy learns: held-out
sample error against the mean chunk and repeating the state, for x- and v-prediction on paired seeds and
for the paper's d(t)^-2 loss weighting.

Usage: python benchmarks/model.py [--learn [--steps 200 --seeds 2]]
(converts small synthetic datasets itself; --learn trains 2 x seeds + 1 tiny models, ~3 min each here)
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# this file's name would shadow the `model` package: drop its directory from the import path
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import torch  # noqa: E402

from dataengine.readers.loader import EpisodeDataset, collate  # noqa: E402
from dataengine.synth import SynthConfig, write_synthetic  # noqa: E402
from model.config import paper, tiny  # noqa: E402
from model.mmapt import MMAPT  # noqa: E402
from model.policy import MMABC  # noqa: E402


def expert_flops(c, context_tokens: int) -> dict:
    """Multiply-adds x 2 of one expert pass over the M and B streams (65 tokens each), and the one-off
    context K/V projection, for one sample."""
    w, f, blocks = c.width, c.ffn, c.blocks
    n_act = 2 * (c.chunk + 1)
    per_block = 2 * n_act * (3 * w * w + w * w + 2 * w * f + f * w)  # qkv, out, SwiGLU
    per_block += 2 * 2 * n_act * (n_act + context_tokens) * w  # scores and weighted sum
    kv = 2 * context_tokens * c.hidden * 2 * w * blocks
    return {"per_euler_step": blocks * per_block, "context_kv_once": kv}


def learn(steps: int, seeds: int) -> None:
    """Held-out error (normalised MSE) of x and v heads trained on the same mixture with paired seeds."""
    from dataengine.corpus.mixture import build
    from model.evaluate import heldout_errors
    from model.train import train

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        roots = []
        for k, fmt in enumerate(("ros2-mcap", "hdf5", "lerobot")):  # distinct seeds: distinct episodes
            write_synthetic(tmp / fmt, SynthConfig(fmt=fmt, episodes=6, seed=k, duration_s=8.0))
            out = tmp / f"{fmt}_ds"
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "dataengine.cli",
                    "convert",
                    str(tmp / fmt / "contract.yaml"),
                    "-o",
                    str(out),
                ],
                check=True,
                capture_output=True,
            )
            roots.append(out)
        mix = tmp / "mixture.json"
        mix.write_text(json.dumps(build(roots, cap=1.0)))
        rows = []
        runs = [(p, "uniform", s) for s in range(seeds) for p in ("x", "v")] + [("x", "inverse_d2", 0)]
        for pred, weighting, seed in runs:
            ck = tmp / f"ck_{pred}_{weighting}_{seed}"
            t = time.perf_counter()
            train(
                mix,
                ck,
                "tiny",
                steps,
                8,
                lr_expert=1e-3,
                lr_backbone=3e-4,
                seed=seed,
                holdout=0.2,
                ckpt_every=10 * steps,
                pred=pred,
                loss_weighting=weighting,
            )
            r = heldout_errors(ck, mix)
            rows.append((pred, weighting, seed, r))
            print(
                f"pred {pred}, {weighting} weights, seed {seed}, {steps} steps ({time.perf_counter() - t:.0f} s): held-out "
                f"model {r['model']:.4f}, mean chunk {r['mean_chunk']:.4f}, repeat state {r['repeat_state']:.4f} "
                f"over {r['chunks']} chunks",
                flush=True,
            )
        for pred in ("x", "v"):
            v = [r["model"] for p, w, _, r in rows if p == pred and w == "uniform"]
            print(
                f"{pred}-prediction, uniform weights, mean over {len(v)} seeds: held-out {sum(v) / len(v):.4f}"
            )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--learn", action="store_true")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.learn:
        learn(args.steps, args.seeds)
        return
    cfg = tiny()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_synthetic(tmp / "s", SynthConfig(fmt="ros2-mcap", episodes=3, seed=0))
        ds_path = tmp / "ds"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "dataengine.cli",
                "convert",
                str(tmp / "s" / "contract.yaml"),
                "-o",
                str(ds_path),
            ],
            check=True,
            capture_output=True,
        )
        ds = EpisodeDataset(ds_path, image_size=cfg.image_size)
        batch = collate([ds[i * 37 % len(ds)] for i in range(8)])
        torch.manual_seed(0)
        model = MMABC(cfg)
        opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
        for _ in range(2):
            model.loss(batch)["loss"].backward()
        n = 10
        t = time.perf_counter()
        for _ in range(n):
            opt.zero_grad()
            model.loss(batch)["loss"].backward()
            opt.step()
        sps = n / (time.perf_counter() - t)
        model.eval()
        one = collate([ds[5]])

        def cached():
            return model.sample(one, generator=torch.Generator().manual_seed(0))

        def recompute():  # the context (backbone + DeepStack + K/V) again at every Euler step
            z = torch.randn(one["action_mask"].shape, generator=torch.Generator().manual_seed(0))
            steps = cfg.euler_steps
            for i in range(steps):
                ctx, ok = model.encode_batch(one)
                kv = model.expert.context_kv(ctx)
                tt = torch.full((1,), i / steps)
                x_hat, _ = model.denoise(z, tt, one, kv, ok)
                if i == steps - 1:
                    return x_hat
                z = z + (1.0 / steps) * (x_hat - z) / model.d(tt)[:, None, None]

        with torch.no_grad():
            assert torch.allclose(cached(), recompute(), atol=1e-5)
            lat = {}
            for name, fn in (("cached", cached), ("recompute", recompute)):
                fn()
                t = time.perf_counter()
                for _ in range(5):
                    fn()
                lat[name] = (time.perf_counter() - t) / 5
        print(
            f"tiny config, batch 8, 1 thread: {sps:.2f} training steps/s (4 noise draws per step, future branch on)"
        )
        print(
            f"5-step sampling, batch 1: cached context K/V {1e3 * lat['cached']:.1f} ms vs recomputing the context "
            f"every step {1e3 * lat['recompute']:.1f} ms: {lat['recompute'] / lat['cached']:.2f}x faster"
        )
    p = paper()
    with torch.device("meta"):
        e, e_inf = MMAPT(p), MMAPT(p, future=False)  # inference builds no future stream
    n_expert = sum(x.numel() for x in e.parameters())
    n_future = n_expert - sum(x.numel() for x in e_inf.parameters())
    ctx_tokens = 1 + 3 * ((p.image_size // p.patch) ** 2 // p.merge**2 + 2) + 1 + p.max_text
    fl = expert_flops(p, ctx_tokens)
    print(
        f"paper config MM-APT: {n_expert / 1e6:.1f} M parameters ({(n_expert - n_future) / 1e6:.1f} M at inference, "
        f"{n_future / 1e6:.1f} M in the training-only future stream)"
    )
    print(
        f"paper config, per sample ({ctx_tokens} context tokens): {fl['per_euler_step'] / 1e9:.1f} GFLOP per Euler step "
        f"(x5 = {5 * fl['per_euler_step'] / 1e9:.1f}), context K/V once {fl['context_kv_once'] / 1e9:.1f} GFLOP"
    )
    print(json.dumps({"expert_params": n_expert}))


if __name__ == "__main__":
    main()
