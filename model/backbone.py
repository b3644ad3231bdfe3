"""The Qwen3-VL backbone: building it (a local checkpoint, or at random from the config), adopting a
checkpoint's geometry into our config, and the tapped hidden states.

Hidden-state convention: HF's `hidden_states[k]` is the output of layer k - 1 (index 0 is the embeddings),
and its last entry is the output of the last layer *after* the final norm. We use H^l = hidden_states[l + 1]
for every tapped layer, so H^{35} (the context's base) is the post-norm output of layer 35; a test pins it.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch
from torch import nn

from .config import ModelConfig


def from_checkpoint(cfg: ModelConfig, path: str | Path) -> ModelConfig:
    """`cfg` with the backbone of a local Qwen3-VL checkpoint: its architecture (kept in the config, so a
    trained checkpoint rebuilds without the original files), width, depth and patch geometry."""
    from transformers import AutoConfig

    path = Path(path)
    if not (path / "config.json").is_file():
        raise FileNotFoundError(f"{path}: not a Hugging Face checkpoint directory (no config.json)")
    qc = AutoConfig.from_pretrained(str(path))
    if qc.model_type != "qwen3_vl":
        raise ValueError(f"{path}/config.json: model_type is {qc.model_type!r}, not 'qwen3_vl'")
    text, vision = qc.text_config, qc.vision_config
    if max(cfg.taps) >= text.num_hidden_layers:
        raise ValueError(
            f"{path}: the backbone has {text.num_hidden_layers} layers, but the config taps layers {cfg.taps}"
        )
    if vision.out_hidden_size != text.hidden_size:
        raise ValueError(f"{path}/config.json: vision out_hidden_size differs from the text hidden_size")
    arch = json.loads(
        json.dumps(qc.to_dict())
    )  # JSON-shaped (int label keys as str), as checkpoints store it
    for key in ("architectures", "transformers_version", "dtype", "torch_dtype", "_name_or_path"):
        arch.pop(key, None)
    return dataclasses.replace(
        cfg,
        backbone=arch,
        backbone_path=str(path),
        hidden=text.hidden_size,
        num_layers=text.num_hidden_layers,
        patch=vision.patch_size,
        merge=vision.spatial_merge_size,
    )


def build_backbone(cfg: ModelConfig, device: str | torch.device | None = None) -> nn.Module:
    """The checkpoint's weights (in float32: autocast handles bf16) when `backbone_path` is set, otherwise
    random weights of the architecture in `cfg.backbone` (on the meta device if asked)."""
    from transformers import Qwen3VLConfig, Qwen3VLForConditionalGeneration

    if cfg.backbone_path:
        return Qwen3VLForConditionalGeneration.from_pretrained(cfg.backbone_path, dtype=torch.float32)
    from .prompt import vision_ids

    ids = vision_ids(cfg)  # the same defaults the prompt uses, for configs that do not name them
    qcfg = Qwen3VLConfig.from_dict(
        {
            "image_token_id": ids["image"],
            "video_token_id": ids["video"],
            "vision_start_token_id": ids["start"],
            "vision_end_token_id": ids["end"],
            **cfg.backbone,
        }
    )
    if device == "meta":
        with torch.device("meta"):
            return Qwen3VLForConditionalGeneration(qcfg)
    return Qwen3VLForConditionalGeneration(qcfg)


def tapped_states(backbone: nn.Module, prompt: dict, taps: tuple[int, ...]) -> list[torch.Tensor]:
    # the inner model: the language-model head's logits over the whole vocabulary are never used
    out = backbone.model(**prompt, output_hidden_states=True)
    hs = out.hidden_states
    return [hs[layer + 1] for layer in taps]
