"""The Qwen3-VL backbone: prompt building (images and the instruction, by hand: the full processor needs
torchvision), the forward pass and the tapped hidden states.

Hidden-state convention: HF's `hidden_states[k]` is the output of layer k - 1 (index 0 is the embeddings),
and its last entry is the output of the last layer *after* the final norm. We use H^l = hidden_states[l + 1]
for every tapped layer, so H^{35} (the context's base) is the post-norm output of layer 35; a test pins it.

Tokens: a byte-level vocabulary (byte b is token b + 3; 0 pad, 1 bos, 2 sep) for the instruction, plus
Qwen3-VL's vision start / image / vision end tokens. Every view always has its image tokens, so all prompts
have one layout; a missing view's tokens are marked invalid in the context mask.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import ModelConfig

PAD, BOS, SEP = 0, 1, 2
IMG, VID, VS, VE = 1000, 1001, 1002, 1003
MEAN, STD = 0.5, 0.5  # Qwen2-VL image normalisation: (x / 255 - 0.5) / 0.5


def build_backbone(cfg: ModelConfig, device: str | torch.device | None = None) -> nn.Module:
    from transformers import Qwen3VLConfig, Qwen3VLForConditionalGeneration

    if cfg.backbone_path:
        return Qwen3VLForConditionalGeneration.from_pretrained(cfg.backbone_path)
    qcfg = Qwen3VLConfig(
        **cfg.backbone,
        image_token_id=IMG,
        video_token_id=VID,
        vision_start_token_id=VS,
        vision_end_token_id=VE,
    )
    if device == "meta":
        with torch.device("meta"):
            return Qwen3VLForConditionalGeneration(qcfg)
    return Qwen3VLForConditionalGeneration(qcfg)


def patchify(images: torch.Tensor, cfg: ModelConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 3, H, W) uint8 -> Qwen2-VL pixel_values (N * gh * gw, 3 * 2 * p * p) and image_grid_thw, in the
    image processor's patch order (2x2 merge groups contiguous); the frame is repeated over the temporal patch."""
    n, c, h, w = images.shape
    p, m, tp = cfg.patch, cfg.merge, 2
    x = (images.float() / 255.0 - MEAN) / STD
    x = x.unsqueeze(1).expand(n, tp, c, h, w)
    gh, gw = h // p, w // p
    x = x.reshape(n, 1, tp, c, gh // m, m, p, gw // m, m, p)
    x = x.permute(0, 1, 4, 7, 5, 8, 3, 2, 6, 9)  # n, t, h/m, w/m, m, m, c, tp, p, p
    pv = x.reshape(n * gh * gw, c * tp * p * p)
    grid = torch.tensor([[1, gh, gw]] * n, dtype=torch.long)
    return pv, grid


_TOKENIZERS: dict = {}


def tokens_of(text: str, max_text: int, backbone_path: str | None = None) -> tuple[list[int], int]:
    """The instruction's tokens: the checkpoint's own tokenizer when one is given and loads (untested here:
    no real checkpoint is available), otherwise bytes (token = byte + 3)."""
    tok = None
    if backbone_path:
        if backbone_path not in _TOKENIZERS:
            try:
                from transformers import AutoTokenizer

                _TOKENIZERS[backbone_path] = AutoTokenizer.from_pretrained(backbone_path)
            except Exception:  # no tokenizer files beside the weights
                _TOKENIZERS[backbone_path] = None
        tok = _TOKENIZERS[backbone_path]
    if tok is not None:
        ids = tok(text, add_special_tokens=False)["input_ids"][:max_text]
        return ids + [tok.pad_token_id or 0] * (max_text - len(ids)), len(ids)
    ids = [b + 3 for b in text.encode("utf-8")][:max_text]
    return ids + [PAD] * (max_text - len(ids)), len(ids)


def build_prompt(images: torch.Tensor, image_mask: torch.Tensor, tasks: list[str], cfg: ModelConfig):
    """input_ids, attention_mask, mm_token_type_ids, pixel_values, image_grid_thw and the context validity
    mask (B, L): text padding and missing views are invalid context."""
    b, v = images.shape[:2]
    per = (cfg.image_size // cfg.patch) ** 2 // cfg.merge**2
    ids, valid = [], []
    for k in range(b):
        row, ok = [BOS], [True]
        for j in range(v):
            row += [VS] + [IMG] * per + [VE]
            ok += [bool(image_mask[k, j])] * (per + 2)
        text, real = tokens_of(tasks[k], cfg.max_text, cfg.backbone_path)
        row += [SEP] + text
        ok += [True] + [i < real for i in range(len(text))]
        ids.append(row)
        valid.append(ok)
    input_ids = torch.tensor(ids, dtype=torch.long)
    valid_t = torch.tensor(valid, dtype=torch.bool)
    pv, grid = patchify(images.reshape(b * v, *images.shape[2:]), cfg)
    return {
        "input_ids": input_ids,
        "attention_mask": torch.ones_like(input_ids),  # every position is computed; invalid ones are not read
        "mm_token_type_ids": (input_ids == IMG).int(),
        "pixel_values": pv,
        "image_grid_thw": grid,
    }, valid_t


def tapped_states(backbone: nn.Module, prompt: dict, taps: tuple[int, ...]) -> list[torch.Tensor]:
    out = backbone(**prompt, output_hidden_states=True)
    hs = out.hidden_states
    return [hs[layer + 1] for layer in taps]
