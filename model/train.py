"""Training: `mmabc train --mixture mixture.json --config tiny --steps N --out ckpt/ [--resume]`.

AdamW with separate learning rates for the backbone and the rest (1e-5 / 1e-4), gradient clipping, bf16
autocast when asked (default on CUDA), a CSV loss log and periodic safetensors checkpoints that carry the
config, the layout and every profile's normalisation. Resume is exact: the data stream is deterministic
per (seed, epoch) and skips what was consumed, and the noise of step k comes from a generator seeded by
(seed, k). Under torchrun it runs with DDP (gloo on CPU, nccl on GPU); each rank takes its positions of the
global sample sequence and its rows of the global noise, so ranks together see what one process would.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from pathlib import Path

import torch
from torch import nn

from .backbone import from_checkpoint
from .checkpoint_file import CKPT, refuse_overwrite
from .config import CONFIGS, ModelConfig
from .policy import MMABC
from .teacher import load_teacher


class _LossModule(nn.Module):
    """DDP wraps a module whose forward is the loss."""

    def __init__(self, model: MMABC):
        super().__init__()
        self.model = model

    def forward(self, batch, generator, rows, global_batch):
        return self.model.loss(batch, generator, rows, global_batch)


def _state_file(out: Path, step: int) -> Path:
    return out / f"trainer_state-{step:08d}.pt"


def save_checkpoint(
    out: Path, model: MMABC, step: int, profiles: list[dict], trainer: dict | None = None, optimizer=None
) -> None:
    """model.safetensors, its prompt files (prompt/) and the optimizer state of the same step
    (trainer_state-STEP.pt). The new state is written before the checkpoint is committed and the old one
    removed only after, so whenever the run is cut short the checkpoint on disk has its own state."""
    import shutil

    from safetensors.torch import save_file

    from dataengine.core.layout import canonical_layout

    out.mkdir(parents=True, exist_ok=True)
    state = {
        k: v.detach().cpu().contiguous()
        for k, v in model.state_dict().items()
        if not k.startswith("teacher.")
    }
    prompt = _save_prompt_files(out, model)
    meta = {
        "config": json.dumps(model.cfg.to_dict()),
        "layout": json.dumps(canonical_layout().to_dict()),
        "profiles": json.dumps(profiles),
        "step": str(step),
        "trainer": json.dumps(trainer or {}),
        "prompt": prompt,  # "prompt" when the tokenizer / image processor files are in out/prompt
    }
    if optimizer is not None:
        st = _state_file(out, step)
        tmp_state = st.with_suffix(".tmp")
        torch.save({"optimizer": optimizer.state_dict(), "step": step}, tmp_state)
        tmp_state.replace(st)
    tmp = out / (CKPT + ".tmp")
    save_file(state, str(tmp), metadata=meta)
    tmp.replace(out / CKPT)
    for old in out.glob("trainer_state-*.pt"):
        if old.name != _state_file(out, step).name:
            old.unlink()
    if not prompt and (out / "prompt").is_dir():
        shutil.rmtree(out / "prompt")  # a previous run's into the same directory: not this model's


def _save_prompt_files(out: Path, model: MMABC) -> str:
    """The tokenizer and image processor the model was trained with, in out/prompt (replaced whole), so
    the checkpoint is self-contained. Returns "prompt", or "" when the model has none (byte prompts)."""
    import shutil

    p = model.prompt
    if p.processor is None and p.tokenizer is None and p.image_processor is None:
        return ""
    tmp = out / "prompt.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    if p.processor is not None:
        p.processor.save_pretrained(str(tmp))
    else:
        if p.tokenizer is not None:
            p.tokenizer.save_pretrained(str(tmp))
        if p.image_processor is not None:
            p.image_processor.save_pretrained(str(tmp))
    shutil.rmtree(out / "prompt", ignore_errors=True)
    tmp.replace(out / "prompt")
    return "prompt"


def _read(path: Path) -> tuple[dict, dict, Path]:
    from safetensors import safe_open
    from safetensors.torch import load_file

    path = Path(path)
    f = path / CKPT if path.is_dir() else path
    if not f.is_file():
        raise FileNotFoundError(f"{f}: no checkpoint")
    with safe_open(str(f), "pt") as h:
        meta = h.metadata()
    return load_file(str(f)), meta, f


def _future_key(k: str) -> bool:
    return k.startswith("expert.future_") or ".streams.2." in k


def _fit(model: MMABC, state: dict, f: Path) -> None:
    if not model.expert.has_future:  # inference: the training-only future stream is not built
        state = {k: v for k, v in state.items() if not _future_key(k)}
    missing, unexpected = model.load_state_dict(state, strict=False)
    bad = [k for k in missing if not k.startswith("teacher.")]
    if bad or unexpected:
        raise RuntimeError(
            f"{f}: checkpoint does not fit the model (missing {bad[:3]}, unexpected {unexpected[:3]})"
        )


def checkpoint_config(path: Path) -> ModelConfig:
    """The model config of a checkpoint, from its metadata alone (no tensor is read)."""
    from safetensors import safe_open

    path = Path(path)
    f = path / CKPT if path.is_dir() else path
    if not f.is_file():
        raise FileNotFoundError(f"{f}: no checkpoint")
    with safe_open(str(f), "pt") as h:
        meta = h.metadata()
    return _trained_config(meta, f.parent)


def load_checkpoint(path: Path, with_future: bool = False, teacher=None) -> tuple[MMABC, dict]:
    """The trained model: its backbone is rebuilt from the architecture in the config and filled from the
    checkpoint (the original backbone files are not needed), its prompt from the files saved beside it."""
    state, meta, f = _read(path)
    cfg = _trained_config(meta, f.parent)
    model = MMABC(cfg, with_future=with_future, teacher=teacher)
    _fit(model, state, f)
    return model, {
        "step": int(meta["step"]),
        "profiles": json.loads(meta["profiles"]),
        "config": cfg,
        "trainer": json.loads(meta.get("trainer") or "{}"),
    }


def _check_resume(out: Path, meta: dict, now: dict) -> dict:
    """The optimizer state of the checkpoint's step, once the run's settings are checked to match."""
    step = int(meta["step"])
    was = json.loads(meta.get("trainer") or "{}")
    for key, value in now.items():
        if key in was and was[key] != value:
            raise ValueError(
                f"{out / CKPT}: trained with --{key.replace('_', '-')} {was[key]}, not {value}: "
                "resume would not replay the same data, noise and targets"
            )
    st = _state_file(out, step)
    if not st.is_file():
        raise FileNotFoundError(f"{st}: missing, so step {step}'s optimizer state cannot be resumed")
    saved = torch.load(st, weights_only=False)
    if saved.get("step") != step:
        raise ValueError(f"{st}: holds the optimizer state of step {saved.get('step')}, not {step}")
    return saved


def _trained_config(meta: dict, here: Path) -> ModelConfig:
    """The checkpoint's config, its prompt files (when the metadata says it has them) from beside it."""
    cfg = ModelConfig.from_dict(json.loads(meta["config"]))
    prompt = here / meta["prompt"] if meta.get("prompt") else None
    if prompt is not None and not prompt.is_dir():
        raise FileNotFoundError(f"{prompt}: the checkpoint's tokenizer and image processor are missing")
    return dataclasses.replace(cfg, backbone_path=None, processor_path=str(prompt) if prompt else None)


def _architecture(cfg: ModelConfig) -> dict:
    d = json.loads(json.dumps(cfg.to_dict()))  # as it reads back from a checkpoint (int keys become str)
    d.pop("backbone_path"), d.pop("processor_path")
    return d


def _profiles(ds) -> list[dict]:
    """Each profile's dataset and its normalisation itself (not a path): a checkpoint stays usable after the
    datasets move."""
    out = []
    for p in ds.profiles:
        out.append(
            {
                "name": p.name,
                "dataset": str(p.root),
                "mode": "quantile",  # the loader's default, which training uses
                "normalization": p.normalization,
            }
        )
    return out


def _distributed() -> tuple[int, int, torch.device, bool]:
    """(world size, rank, device, whether this call started the process group) from torchrun's env."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    device = (
        torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")))
        if torch.cuda.is_available()
        else torch.device("cpu")
    )
    own_group = world > 1 and not torch.distributed.is_initialized()
    if own_group:
        torch.distributed.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return world, rank, device, own_group


def _model_config(
    config: str, loss_weighting: str | None, pred: str | None, backbone: str | None
) -> ModelConfig:
    cfg = CONFIGS[config]()
    if loss_weighting is not None:
        cfg = dataclasses.replace(cfg, loss_weighting=loss_weighting)
    if pred is not None:
        cfg = dataclasses.replace(cfg, pred=pred)
    if backbone:
        cfg = from_checkpoint(cfg, backbone)
    return cfg


def _resume_point(out: Path, resume: bool, force: bool, cfg: ModelConfig):
    """(the checkpoint to continue as (state, meta, file), or None; the config to train): a checkpoint in
    `out` is continued only when asked, and replaced only when forced."""
    refuse_overwrite(out, resume, force)
    if not (resume and (out / CKPT).is_file()):
        return None, cfg
    state, meta, f = _read(out)
    saved = _trained_config(meta, f.parent)
    if _architecture(saved) != _architecture(cfg):
        raise ValueError(f"{f}: trained with another model config; resume with its --config and --backbone")
    return (state, meta, f), saved  # the backbone's weights come from the checkpoint, not from --backbone


def _optimizer(model: MMABC, lr_backbone: float, lr_expert: float) -> torch.optim.AdamW:
    back = [p for n, p in model.named_parameters() if n.startswith("backbone.") and p.requires_grad]
    rest = [p for n, p in model.named_parameters() if not n.startswith("backbone.") and p.requires_grad]
    return torch.optim.AdamW([{"params": back, "lr": lr_backbone}, {"params": rest, "lr": lr_expert}])


def _run_settings(batch_size: int, seed: int, teacher: str | None, mixture: Path, holdout: float) -> dict:
    """What the data and noise streams depend on: a resume must match them (_check_resume)."""
    return {
        "batch_size": batch_size,
        "seed": seed,
        "teacher": str(Path(teacher).resolve()) if teacher else "random",
        "mixture": _mixture_identity(mixture),
        "holdout": holdout,
    }


def _sample_stream(
    mixture: Path, seed: int, rank: int, world: int, cfg: ModelConfig, holdout: float, skip: int
):
    """(dataset, this rank's draws, the profiles for the checkpoint). The draws: positions rank, rank + W,
    ... of the global sequence, past the `skip` a resumed run has consumed."""
    from dataengine.readers.loader import MixtureIterableDataset

    ds = MixtureIterableDataset(
        mixture, seed=seed, rank=rank, world_size=world, image_size=cfg.image_size, holdout=holdout
    )
    draws = ds.draws(rank, world)
    profiles = _profiles(ds)  # as the loader read them at the start
    for _ in range(skip):
        next(draws)
    return ds, draws, profiles


def _open_loss_log(out: Path, resuming: bool, start: int, rank: int):
    """(file, csv writer) of loss.csv on rank 0 (devnull elsewhere), the header and, on resume, the rows up
    to the checkpoint written."""
    log_path = out / "loss.csv"
    out.mkdir(parents=True, exist_ok=True)
    kept = []
    if resuming and log_path.is_file() and rank == 0:
        # steps logged after the last checkpoint are trained again: drop them rather than log them twice
        with open(log_path, newline="") as fh:
            kept = [r for r in list(csv.reader(fh))[1:] if r and int(r[0]) <= start]
    log = open(log_path, "w", newline="") if rank == 0 else open(os.devnull, "w")
    writer = csv.writer(log)
    writer.writerow(["step", "loss", "action", "future"])
    writer.writerows(kept)
    return log, writer


@dataclasses.dataclass(frozen=True)
class _StepSpec:
    """What every optimiser step of a run shares."""

    rows: list[int]
    batch_size: int  # the global batch
    device: torch.device
    bf16: bool
    clip: float


def _step(wrapped, model: MMABC, opt, batch: dict, gen: torch.Generator, spec: _StepSpec) -> list[float]:
    """One optimiser step on this rank's part of the batch; (loss, action loss, future loss)."""
    batch = {k: v.to(spec.device) if torch.is_tensor(v) else v for k, v in batch.items()}
    with torch.autocast(spec.device.type, dtype=torch.bfloat16, enabled=spec.bf16):
        out_l = wrapped(batch, gen, spec.rows, spec.batch_size)
    opt.zero_grad(set_to_none=True)
    out_l["loss"].backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), spec.clip)
    opt.step()
    return [float(out_l["loss"].detach()), float(out_l["action"]), float(out_l["future"])]


def train(
    mixture: Path,
    out: Path,
    config: str = "tiny",
    steps: int = 100,
    batch_size: int = 8,
    resume: bool = False,
    backbone: str | None = None,
    teacher: str | None = None,
    lr_backbone: float = 1e-5,
    lr_expert: float = 1e-4,
    seed: int = 0,
    clip: float = 1.0,
    bf16: bool | None = None,
    ckpt_every: int = 50,
    progress=None,
    force: bool = False,
    holdout: float = 0.0,
    loss_weighting: str | None = None,
    pred: str | None = None,
) -> dict:
    """`holdout` keeps the last fraction of each dataset's episodes out of training (recorded in the
    checkpoint, so `mmabc eval` scores exactly those)."""
    from dataengine.readers.loader import collate

    out = Path(out)
    world, rank, device, own_group = _distributed()
    cfg = _model_config(config, loss_weighting, pred, backbone)
    geometry = load_teacher(teacher, cfg) if teacher else None
    if batch_size % world:
        raise ValueError(f"batch size {batch_size} does not split over {world} ranks")
    local = batch_size // world
    resumed, cfg = _resume_point(out, resume, force, cfg)
    torch.manual_seed(seed)  # the initial weights
    model = MMABC(cfg, teacher=geometry).to(device)
    start = 0
    if resumed:
        state, meta, f = resumed
        _fit(model, state, f)
        start = int(meta["step"])
    opt = _optimizer(model, lr_backbone, lr_expert)
    settings = _run_settings(batch_size, seed, teacher, mixture, holdout)
    if resumed:
        opt.load_state_dict(_check_resume(out, meta, settings)["optimizer"])
    wrapped = _LossModule(model)
    if world > 1:
        wrapped = nn.parallel.DistributedDataParallel(wrapped, find_unused_parameters=True)
    ds, draws, profiles = _sample_stream(mixture, seed, rank, world, cfg, holdout, start * local)
    use_bf16 = (device.type == "cuda") if bf16 is None else bf16
    rows = [rank + world * j for j in range(local)]  # this rank's examples within the global batch
    spec = _StepSpec(rows, batch_size, device, use_bf16, clip)
    log, writer = _open_loss_log(out, resumed is not None, start, rank)
    history, action_history = [], []
    model.train()
    for step in range(start, steps):
        batch = collate([ds.builder.build(*next(draws)) for _ in range(local)])
        vals = _step(wrapped, model, opt, batch, torch.Generator().manual_seed(seed * 1_000_003 + step), spec)
        history.append(vals[0])
        action_history.append(vals[1])
        if rank == 0:
            writer.writerow([step + 1, *vals])
            log.flush()
            if progress:
                progress(step + 1, steps, vals[0])
            if (step + 1) % ckpt_every == 0 or step + 1 == steps:
                save_checkpoint(out, model, step + 1, profiles, settings, opt)
    log.close()
    if own_group:
        torch.distributed.destroy_process_group()
    return {
        "steps": steps,
        "start": start,
        "resumed": resumed is not None,
        "history": history,
        "action": action_history,
        "out": str(out),
    }


def _mixture_identity(mixture: Path) -> str:
    """What the data stream depends on: a mixture file's own sha256 (its profiles and probabilities), or a
    dataset's resolved path."""
    p = Path(mixture)
    if p.is_file():
        try:
            return str(json.loads(p.read_text()).get("sha256") or p.resolve())
        except (OSError, ValueError):
            return str(p.resolve())
    return str(p.resolve())
