"""`mmabc` command line: `train`, `sample`, `eval` and `toy`. Exit 0 ok, 2 usage error (one line, no traceback)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

EXTRA_OF = {
    "torch": "model",
    "transformers": "model",
    "safetensors": "model",
    "matplotlib": "report",
}  # pyproject

# rich usage-error panels on a terminal only: off one, click's plain one-line error (a panel wraps to COLUMNS)
app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich" if sys.stderr.isatty() else None,
    help="MM-ABC policy.",
)


def _console(stderr: bool = False) -> Console:
    """Styled and wrapped on a terminal; in a log one line per message and tables at their natural width
    (a path or number is never split, whatever COLUMNS says). The engine's dataengine/base/console.py does the
    same; this package keeps its own copy."""
    if (sys.stderr if stderr else sys.stdout).isatty():
        return Console(stderr=stderr)
    return Console(stderr=stderr, width=100_000, soft_wrap=True)


out = _console()


# the train command's longer options, declared once here so its signature reads as a list
BackboneOpt = Annotated[
    str | None,
    typer.Option("--backbone", help="local Qwen3-VL checkpoint directory (weights, tokenizer)"),
]
TeacherOpt = Annotated[
    str | None,
    typer.Option(
        "--teacher", help="future-branch teacher: a VGGT checkpoint directory or a torch.export .pt2 file"
    ),
]
LossWeightingOpt = Annotated[
    str | None,
    typer.Option(
        "--loss-weighting",
        help="inverse_d2 (the paper's d(t)^-2) or uniform (the tiny config's default)",
    ),
]
HoldoutOpt = Annotated[
    float,
    typer.Option(
        "--holdout",
        min=0.0,
        max=0.9,
        help="keep the last fraction of each dataset's episodes for `mmabc eval`",
    ),
]


def _check_train_choices(config: str, loss_weighting: str | None, pred: str | None) -> None:
    if config not in ("tiny", "paper"):
        raise typer.BadParameter(f"--config {config!r}: choose tiny or paper")
    if loss_weighting not in (None, "inverse_d2", "uniform"):
        raise typer.BadParameter(f"--loss-weighting {loss_weighting!r}: choose inverse_d2 or uniform")
    if pred not in (None, "x", "v"):
        raise typer.BadParameter(f"--pred {pred!r}: choose x or v")


def _train_progress(steps: int, lead: bool):
    """(the progress bar, the callback that starts and advances it): shown once training runs, so a setup
    error prints alone."""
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
        if not p.live.is_started:
            p.start()
        p.update(task, completed=i, loss=f"{loss:.4f}")

    return p, report


def _print_trained(r: dict, out_dir: Path, steps: int, resume: bool) -> None:
    h = r["history"]
    if resume and not r["resumed"]:
        out.print(f"no checkpoint in {out_dir} to resume: trained from step 0")
    if not h:
        out.print(f"{out_dir} is already at step {r['start']} (--steps {steps}): nothing to train")
    if h:
        out.print(
            f"steps {r['start']}..{r['steps']}: loss {h[0]:.4f} -> {h[-1]:.4f}; checkpoint {out_dir}/model.safetensors, log {out_dir}/loss.csv"
        )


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
    backbone: BackboneOpt = None,
    teacher: TeacherOpt = None,
    lr_backbone: Annotated[float, typer.Option("--lr-backbone")] = 1e-5,
    lr_expert: Annotated[float, typer.Option("--lr-expert")] = 1e-4,
    seed: Annotated[int, typer.Option("--seed")] = 0,
    bf16: Annotated[bool | None, typer.Option("--bf16/--no-bf16", help="autocast (default: on CUDA)")] = None,
    ckpt_every: Annotated[int, typer.Option("--ckpt-every", min=1)] = 50,
    force: Annotated[
        bool, typer.Option("--force", help="start over in an --out that holds a checkpoint")
    ] = False,
    loss_weighting: LossWeightingOpt = None,
    pred: Annotated[str | None, typer.Option("--pred", help="x (the paper's) or v (the ablation)")] = None,
    holdout: HoldoutOpt = 0.0,
):
    """Train MM-ABC on a mixture (under torchrun: DDP, gloo on CPU, nccl on GPU)."""
    from .checkpoint_file import refuse_overwrite

    _check_train_choices(config, loss_weighting, pred)  # both refusals before torch: seconds of imports
    refuse_overwrite(out_dir, resume, force)
    import torch

    from .train import train

    torch.set_num_threads(
        max(1, int(__import__("os").environ.get("OMP_NUM_THREADS", "0")) or torch.get_num_threads())
    )
    lead = int(os.environ.get("RANK", "0")) == 0  # under torchrun only rank 0 reports
    p, report = _train_progress(steps, lead)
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
            holdout=holdout,
            loss_weighting=loss_weighting,
            pred=pred,
        )
    finally:
        if p.live.is_started:
            p.stop()
    if lead:
        _print_trained(r, out_dir, steps, resume)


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


@app.command("eval")
def eval_cmd(
    checkpoint: Annotated[Path, typer.Option("--checkpoint", help="a checkpoint trained with --holdout")],
    mixture: Annotated[Path, typer.Option("--mixture", help="the mixture (or dataset) it was trained on")],
    frames: Annotated[int, typer.Option("--frames", min=1, help="chunks per held-out episode")] = 8,
    seed: Annotated[int, typer.Option("--seed")] = 0,
):
    """Held-out 5-step sample error against the mean chunk and repeating the current state."""
    from .evaluate import heldout_errors

    r = heldout_errors(checkpoint, mixture, frames=frames, seed=seed)
    out.print(
        f"held-out normalised MSE over {r['chunks']} chunks of {len(r['episodes'])} episodes: "
        f"model {r['model']:.4f}, mean chunk {r['mean_chunk']:.4f}, repeat state {r['repeat_state']:.4f} "
        f"(model / best baseline {r['model'] / min(r['mean_chunk'], r['repeat_state']):.2f})",
        highlight=False,
    )


@app.command("toy")
def toy_cmd(
    out_dir: Annotated[
        Path, typer.Option("--out", help="directory for panels a-d (PNG + JSON) and toy.json")
    ] = Path("build/toy"),
    config: Annotated[
        str,
        typer.Option(
            "--config",
            help="cpu (this machine, minutes), paper (4 x 512, a GPU's work) or smoke (seconds, a pipeline check)",
        ),
    ] = "cpu",
    seeds: Annotated[
        int | None, typer.Option("--seeds", min=1, help="paired seeds (default: the config's)")
    ] = None,
    updates: Annotated[int | None, typer.Option("--updates", min=1, help="training updates per head")] = None,
    jobs: Annotated[
        int | None, typer.Option("--jobs", min=1, help="seeds trained at once (default: CPU count)")
    ] = None,
    loss_weighting: Annotated[
        str,
        typer.Option("--loss-weighting", help="inverse_d2 (the paper's study) or uniform (a diagnostic)"),
    ] = "inverse_d2",
):
    """The paper's Section 3 study: x- against v-prediction on a synthetic task with a closed-form Bayes denoiser."""
    from dataclasses import replace

    from . import toy

    if config not in toy.CONFIGS:
        raise typer.BadParameter(f"--config {config!r}: choose {' or '.join(toy.CONFIGS)}")
    if out_dir.exists() and not out_dir.is_dir():
        raise typer.BadParameter(f"--out {out_dir}: exists and is not a directory")
    cfg = toy.CONFIGS[config]()
    if loss_weighting not in ("inverse_d2", "uniform"):
        raise typer.BadParameter(f"--loss-weighting {loss_weighting!r}: choose inverse_d2 or uniform")
    cfg = replace(
        cfg, seeds=seeds or cfg.seeds, updates=updates or cfg.updates, loss_weighting=loss_weighting
    )
    out.print(
        f"toy study, {config} config: {cfg.seeds} paired seeds x {cfg.updates} updates (batch {cfg.batch}, "
        f"{cfg.blocks} blocks of width {cfg.width})"
        + ("" if loss_weighting == "inverse_d2" else f", {loss_weighting} loss weights (not the paper's)"),
        highlight=False,
    )
    r = toy.run_study(
        cfg, out_dir, jobs, progress=lambda i, n: out.print(f"  seed {i}/{n} done", highlight=False)
    )
    for line in toy.report_lines(r):
        out.print(line, highlight=False)
    out.print(
        f"panels {out_dir}/panel_[abcd].png and .json, all numbers {out_dir}/toy.json ({r['wall_s']:.0f} s)",
        markup=False,
        highlight=False,
    )


def main() -> None:
    try:
        app()
    except ImportError as e:  # the model's own dependencies (the [model] extra), or matplotlib for plots
        name = (e.name or "").split(".")[0]
        if name not in EXTRA_OF or os.environ.get("DATAENGINE_DEBUG"):
            raise
        extra = EXTRA_OF[name]
        print(
            f"error: mmabc needs {name}, from the [{extra}] extra: pip install 'mmabc-dataengine[{extra}]'",
            file=sys.stderr,
        )
        sys.exit(2)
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
