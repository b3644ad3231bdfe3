"""Observations -> Qwen3-VL inputs: the views' pixels, the prompt's token ids and the context validity mask.

The prompt is one user turn: every view as `<vision_start> <image_pad> x N <vision_end>`, then the embodiment and
control metadata and the instruction the paper's Section 4.1 adds to it (`instruction`). Every view always
has its image tokens, so all prompts share one layout; a missing view (zero pixels) and padding are marked
invalid in the context mask, so the expert never reads them.

Three ways to build it, chosen by what the model's processor source (a Qwen3-VL checkpoint directory, or a
trained checkpoint that carries its tokenizer) provides:

1. the checkpoint's own `AutoProcessor`, whenever it imports and loads (it needs torchvision for Qwen3-VL's
   video processor, which is absent beside torch 2.13, so here this path is only exercised by tests);
2. otherwise the checkpoint's tokenizer and image processor (`AutoImageProcessor`, which falls back to
   `Qwen2VLImageProcessorPil` without torchvision), with the image tokens expanded by hand, exactly as the
   processor does;
3. with no checkpoint (the random `tiny()` backbone): a byte vocabulary (byte b is token b + 3; 0 pad, 1 bos,
   2 sep) and our own patchify of the already-resized frames, in the image processor's patch order.

The vision token ids always come from the backbone's config; tests check 1 and 2 give identical inputs, and
that 3's patchify equals the image processor's pixels.
"""

from __future__ import annotations

import os

import numpy as np
import torch

from .config import ModelConfig

PAD, BOS, SEP = 0, 1, 2
# vision token ids of the random backbones (a real checkpoint's config brings its own)
IMG, VID, VS, VE = 1000, 1001, 1002, 1003
MEAN, STD = 0.5, 0.5  # Qwen3-VL's image normalisation, (x / 255 - 0.5) / 0.5, for path 3
USER, END = "<|im_start|>user\n", "<|im_end|>\n"


def instruction(task: str, embodiment: str = "", control: str = "", hz: float = 0.0) -> str:
    """The instruction with embodiment and control metadata, e.g. 'robot: piper; control: joint at 30 Hz\npick
    the cup'. The metadata comes first, so a long instruction loses its end to `max_text`, not the metadata;
    empty metadata is left out."""
    meta = []
    if embodiment:
        meta.append(f"robot: {embodiment}")
    if control or hz:
        meta.append("control: " + " at ".join(x for x in (control, f"{hz:g} Hz" if hz else "") if x))
    return ("; ".join(meta) + "\n" if meta else "") + task.strip()


def vision_ids(cfg: ModelConfig) -> dict[str, int]:
    b = cfg.backbone
    return {
        "image": int(b.get("image_token_id", IMG)),
        "video": int(b.get("video_token_id", VID)),
        "start": int(b.get("vision_start_token_id", VS)),
        "end": int(b.get("vision_end_token_id", VE)),
    }


_LOADED: dict[tuple[str, str, int], object] = {}


def _load(kind: str, source: str | None, loader):
    """A loaded processor part, cached per (kind, directory, its modification time): a directory
    replaced by a later save is loaded again. Failures are not cached: files may appear later."""
    if not source:
        return None
    try:
        stamp = os.stat(source).st_mtime_ns
    except OSError:
        return None
    key = (kind, str(source), stamp)
    if key not in _LOADED:
        try:
            value = loader(source)
        except Exception:  # absent files, or (for the processor) torchvision missing
            return None
        if value is None:
            return None
        _LOADED[key] = value
    return _LOADED[key]


def load_processor(source: str | None):
    """The checkpoint's own processor, or None when it does not import or load here."""

    def load(src):
        from transformers import AutoProcessor, ProcessorMixin

        proc = AutoProcessor.from_pretrained(src)
        # without processor files AutoProcessor falls back to the bare tokenizer or image processor
        return proc if isinstance(proc, ProcessorMixin) else None

    return _load("processor", source, load)


def load_tokenizer(source: str | None):
    def load(src):
        from transformers import AutoTokenizer

        return AutoTokenizer.from_pretrained(src)

    return _load("tokenizer", source, load)


def load_image_processor(source: str | None):
    def load(src):
        from transformers import AutoImageProcessor

        return AutoImageProcessor.from_pretrained(src)

    return _load("image_processor", source, load)


def patchify(images: torch.Tensor, cfg: ModelConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 3, H, W) uint8 -> Qwen2-VL pixel_values (N * gh * gw, 3 * 2 * p * p) and image_grid_thw, in the
    image processor's patch order (2x2 merge groups contiguous); the frame is repeated over the temporal patch."""
    n, c, h, w = images.shape
    p, m, tp = cfg.patch, cfg.merge, 2
    if h % (p * m) or w % (p * m):
        raise ValueError(f"image size {h}x{w} is not a multiple of patch x merge = {p * m}")
    x = (images.float() / 255.0 - MEAN) / STD
    x = x.unsqueeze(1).expand(n, tp, c, h, w)
    gh, gw = h // p, w // p
    x = x.reshape(n, 1, tp, c, gh // m, m, p, gw // m, m, p)
    x = x.permute(0, 1, 4, 7, 5, 8, 3, 2, 6, 9)  # n, t, h/m, w/m, m, m, c, tp, p, p
    pv = x.reshape(n * gh * gw, c * tp * p * p)
    grid = torch.tensor([[1, gh, gw]] * n, dtype=torch.long)
    return pv, grid


class PromptBuilder:
    """Call with images (B, V, 3, H, W) uint8, image_mask (B, V) and B instruction strings; returns the
    backbone's keyword inputs and the context validity mask (B, L)."""

    def __init__(self, cfg: ModelConfig):
        self.cfg = cfg
        self.ids = vision_ids(cfg)
        source = cfg.processor_path or cfg.backbone_path
        self.processor = load_processor(source)
        self.tokenizer = self.processor.tokenizer if self.processor else load_tokenizer(source)
        self.image_processor = (
            self.processor.image_processor if self.processor else load_image_processor(source)
        )
        if self.tokenizer is not None:
            have = self.tokenizer.convert_tokens_to_ids(
                ["<|image_pad|>", "<|vision_start|>", "<|vision_end|>"]
            )
            want = [self.ids["image"], self.ids["start"], self.ids["end"]]
            if have != want:
                raise ValueError(
                    f"{source}: tokenizer's vision tokens {have} differ from the backbone config's {want}"
                )

    @property
    def mode(self) -> str:
        return "processor" if self.processor else ("tokenizer" if self.tokenizer else "bytes")

    def __call__(self, images: torch.Tensor, image_mask: torch.Tensor, texts: list[str]):
        images = images.cpu()
        if self.processor is not None:
            return self._with_processor(images, image_mask, texts)
        b, v = images.shape[:2]
        flat = images.reshape(b * v, *images.shape[2:])
        if self.image_processor is not None:
            px = self.image_processor(images=list(_hwc(flat)), return_tensors="pt")
            pv, grid = px["pixel_values"], px["image_grid_thw"]
        else:
            pv, grid = patchify(flat, self.cfg)
        per = (grid.prod(-1) // self.cfg.merge**2).reshape(b, v).tolist()
        if self.tokenizer is not None:
            tok = self.tokenizer
            prefix, between, suffix = _enc(tok, USER), [], _enc(tok, END)
            pad = tok.pad_token_id if tok.pad_token_id is not None else tok.eos_token_id
            texts_ids = [_enc(tok, t)[: self.cfg.max_text] for t in texts]
        else:
            prefix, between, suffix, pad = [BOS], [SEP], [], PAD
            texts_ids = [[c + 3 for c in t.encode("utf-8")][: self.cfg.max_text] for t in texts]
        rows, valid = [], []
        for k in range(b):
            row, ok = list(prefix), [True] * len(prefix)
            for j in range(v):
                row += [self.ids["start"]] + [self.ids["image"]] * per[k][j] + [self.ids["end"]]
                ok += [bool(image_mask[k, j])] * (per[k][j] + 2)
            tail = between + texts_ids[k] + suffix
            rows.append(row + tail)
            valid.append(ok + [True] * len(tail))
        width = max(len(r) for r in rows)
        input_ids = torch.tensor([r + [pad] * (width - len(r)) for r in rows], dtype=torch.long)
        valid_t = torch.tensor([o + [False] * (width - len(o)) for o in valid], dtype=torch.bool)
        return {
            "input_ids": input_ids,
            # padding is right-aligned, so with causal attention no valid token sees it
            "attention_mask": _real(rows, width).long(),
            "mm_token_type_ids": (input_ids == self.ids["image"]).long(),
            "pixel_values": pv,
            "image_grid_thw": grid,
        }, valid_t

    def _with_processor(self, images, image_mask, texts):
        proc, tok = self.processor, self.processor.tokenizer
        b, v = images.shape[:2]
        view = proc.vision_start_token + proc.image_token + proc.vision_end_token
        prompts = [USER + view * v + tok.decode(_enc(tok, t)[: self.cfg.max_text]) + END for t in texts]
        side = tok.padding_side
        tok.padding_side = "right"
        try:
            out = proc(
                text=prompts,
                images=list(_hwc(images.reshape(b * v, *images.shape[2:]))),
                padding=True,
                return_tensors="pt",
                return_mm_token_type_ids=True,
            )
        finally:
            tok.padding_side = side
        ids = out["input_ids"]
        valid = out["attention_mask"].bool().clone()
        # the j-th <vision_start> .. <vision_end> block of each row belongs to view j
        is_end = (ids == self.ids["end"]).long()
        block = torch.cumsum((ids == self.ids["start"]).long(), dim=1) - 1
        closed = torch.cumsum(is_end, dim=1) - is_end  # blocks closed strictly before each position
        inside = (block >= 0) & (closed == block)
        for j in range(v):
            missing = ~image_mask[:, j].cpu().bool()
            valid &= ~(inside & (block == j) & missing[:, None])
        inputs = {k: out[k] for k in ("input_ids", "attention_mask", "pixel_values", "image_grid_thw")}
        inputs["mm_token_type_ids"] = out["mm_token_type_ids"].long()
        return inputs, valid


def _enc(tok, text: str) -> list[int]:
    return tok(text, add_special_tokens=False)["input_ids"]


def _hwc(images: torch.Tensor):
    return (np.ascontiguousarray(im.permute(1, 2, 0).numpy()) for im in images)


def _real(rows: list[list[int]], width: int) -> torch.Tensor:
    return torch.tensor([[i < len(r) for i in range(width)] for r in rows], dtype=torch.bool)
