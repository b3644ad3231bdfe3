"""What a checkpoint directory holds, read without torch: a command that refuses (an --out that already holds
a checkpoint) says so before the model libraries are imported, which takes seconds."""

from __future__ import annotations

from pathlib import Path

CKPT = "model.safetensors"


def checkpoint_step(path: Path) -> int:
    """The training step a checkpoint (its directory or file) was saved at, from its safetensors metadata."""
    from safetensors import safe_open

    path = Path(path)
    f = path / CKPT if path.is_dir() else path
    with safe_open(str(f), "np") as h:  # the metadata header only: no tensor is loaded
        return int(h.metadata()["step"])


def refuse_overwrite(out: Path, resume: bool, force: bool) -> None:
    """A checkpoint in `out` is continued only when asked (--resume), and replaced only when forced."""
    if not resume and not force and (Path(out) / CKPT).is_file():
        raise ValueError(
            f"{out}: holds a checkpoint (step {checkpoint_step(out)}); pass --resume to continue it or "
            "--force to start over"
        )
