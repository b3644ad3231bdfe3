"""`mmabc` command line: `train` and `sample`. Exit 0 ok, 2 usage error (one line, no traceback)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

app = typer.Typer(
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False, help="MM-ABC policy."
)
out = Console(width=None if sys.stdout.isatty() else 120)


@app.command("train")
def train_cmd(
    mixture: Annotated[
        Path, typer.Option("--mixture", help="mixture.json of `dataengine mix`, or a dataset")
    ],
    out_dir: Annotated[Path, typer.Option("--out", help="checkpoint directory")] = Path("ckpt"),
    config: Annotated[str, typer.Option("--config", help="tiny or paper")] = "tiny",
    steps: Annotated[int, typer.Option("--steps", min=1)] = 100,
    batch_size: Annotated[int, typer.Option("--batch-size", min=1)] = 8,
    resume: Annotated[bool, typer.Option("--resume", help="continue from the checkpoint in --out")] = False,
    backbone: Annotated[
        str | None,
        typer.Option("--backbone", help="local Qwen3-VL checkpoint directory (weights, tokenizer)"),
    ] = None,
    teacher: Annotated[
        str | None,
        typer.Option(
            "--teacher", help="future-branch teacher: a VGGT checkpoint directory or a torch.export .pt2 file"
        ),
    ] = None,
    lr_backbone: Annotated[float, typer.Option("--lr-backbone")] = 1e-5,
    lr_expert: Annotated[float, typer.Option("--lr-expert")] = 1e-4,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    bf16: Annotated[bool | None, typer.Option("--bf16/--no-bf16", help="autocast (default: on CUDA)")] = None,
    ckpt_every: Annotated[int, typer.Option("--ckpt-every", min=1)] = 50,
    force: Annotated[
        bool, typer.Option("--force", help="start over in an --out that holds a checkpoint")
    ] = False,
):
    """Train MM-ABC on a mixture (under torchrun: DDP, gloo on CPU, nccl on GPU)."""
    import torch

    from .train import train

    if config not in ("tiny", "paper"):
        raise typer.BadParameter(f"--config {config!r}: choose tiny or paper")
    torch.set_num_threads(
        max(1, int(__import__("os").environ.get("OMP_NUM_THREADS", "0")) or torch.get_num_threads())
    )
    lead = int(os.environ.get("RANK", "0")) == 0  # under torchrun only rank 0 reports
    p = Progress(
        TextColumn("[bold]train"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} loss {task.fields[loss]}"),
        TimeRemainingColumn(),
        console=out,
        disable=not lead,
        transient=False,
    )
    task = p.add_task("train", total=steps, loss="-")

    def report(i: int, n: int, loss: float) -> None:
        if not p.live.is_started:  # shown once training runs, so a setup error prints alone
            p.start()
        p.update(task, completed=i, loss=f"{loss:.4f}")

    try:
        r = train(
            mixture,
            out_dir,
            config=config,
            steps=steps,
            batch_size=batch_size,
            resume=resume,
            backbone=backbone,
            teacher=teacher,
            lr_backbone=lr_backbone,
            lr_expert=lr_expert,
            seed=seed,
            bf16=bf16,
            ckpt_every=ckpt_every,
            progress=report,
            force=force,
        )
    finally:
        if p.live.is_started:
            p.stop()
    h = r["history"]
    if lead and resume and not r["resumed"]:
        out.print(f"no checkpoint in {out_dir} to resume: trained from step 0")
    if lead and not h:
        out.print(f"{out_dir} is already at step {r['start']} (--steps {steps}): nothing to train")
    if h and lead:
        out.print(
            f"steps {r['start']}..{r['steps']}: loss {h[0]:.4f} -> {h[-1]:.4f}; checkpoint {out_dir}/model.safetensors, log {out_dir}/loss.csv"
        )


@app.command("sample")
def sample_cmd(
    checkpoint: Annotated[Path, typer.Option("--checkpoint", help="checkpoint directory or file")],
    dataset: Annotated[Path, typer.Option("--dataset", help="a converted dataset")],
    episode: Annotated[int, typer.Option("--episode", min=0)] = 0,
    frame: Annotated[int, typer.Option("--frame", min=0)] = 0,
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG of predicted vs recorded chunk")] = None,
    seed: Annotated[int, typer.Option("--seed")] = 0,
):
    """Predict one 64-step chunk (5 Euler steps) and compare it with the recorded one, slot by slot."""
    from .inference import predict

    r = predict(checkpoint, dataset, episode, frame, plot, seed)
    out.print(
        f"episode {episode} frame {frame}: normalised MSE {r['mse_norm']:.4f} over {r['valid']} supervised "
        f"entries (MSE over all units {r['mse']:.5f})" + (f"; plot {plot}" if plot else ""),
        highlight=False,
    )
    per = "; ".join(
        f"{name} {v:.4g}" + (f" {u}" if u and "," not in u else f" ({u})" if u else "")
        for name, (v, u) in r["rmse"].items()
    )
    out.print(f"RMSE by segment: {per}", highlight=False)


def main() -> None:
    try:
        app()
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        if __import__("os").environ.get("DATAENGINE_DEBUG"):
            raise
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except Exception as e:  # EngineError from the loader
        if type(e).__name__ == "EngineError":
            print(f"error: {e}", file=sys.stderr)
            sys.exit(2)
        raise


if __name__ == "__main__":  # pragma: no cover
    main()
