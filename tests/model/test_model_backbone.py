"""The model's inputs from a local Qwen3-VL checkpoint directory and its teachers.

A tiny random Qwen3-VL is saved the way a real checkpoint is laid out (config.json + safetensors, a
byte-level BPE tokenizer with Qwen's special tokens at ids of its own, a Qwen2-VL image processor config
that resizes), so the real-checkpoint code paths run offline: the architecture and vision token ids come
from the checkpoint, its tokenizer and image processor build the prompt, HF's own Qwen3VLProcessor gives the
same inputs as our hand expansion, training starts from the checkpoint's weights and a trained checkpoint
is self-contained. Teachers: a torch.export program and the VGGT adapter (against a stand-in with VGGT's
aggregator interface: no real VGGT weights are here)."""

import json
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch

from model.backbone import build_backbone, from_checkpoint
from model.config import tiny
from model.prompt import PromptBuilder, instruction, patchify

torch.set_num_threads(1)

SPECIALS = ["<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>"]
SPECIALS += ["<|image_pad|>", "<|video_pad|>"]


def _tokenizer():
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers
    from transformers import PreTrainedTokenizerFast

    vocab = {c: i for i, c in enumerate(sorted(pre_tokenizers.ByteLevel.alphabet()))}
    tk = Tokenizer(models.BPE(vocab=vocab, merges=[]))
    tk.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tk.decoder = decoders.ByteLevel()
    tok = PreTrainedTokenizerFast(tokenizer_object=tk, pad_token="<|endoftext|>", eos_token="<|im_end|>")
    tok.add_special_tokens({"additional_special_tokens": SPECIALS[1:]})
    return tok


def _image_processor(side: int | None):
    from transformers import Qwen2VLImageProcessorPil

    px = side * side if side else None
    kw = {"size": {"shortest_edge": px, "longest_edge": px}} if side else {"do_resize": False}
    return Qwen2VLImageProcessorPil(
        patch_size=16, merge_size=2, temporal_patch_size=2, image_mean=[0.5] * 3, image_std=[0.5] * 3, **kw
    )


@pytest.fixture(scope="module")
def qwen_dir(tmp_path_factory):
    """A Qwen3-VL checkpoint directory whose processor resizes 64 x 64 frames to 96 x 96."""
    from transformers import Qwen3VLConfig, Qwen3VLForConditionalGeneration

    d = tmp_path_factory.mktemp("qwen3vl")
    tok = _tokenizer()
    ids = dict(zip(SPECIALS, tok.convert_tokens_to_ids(SPECIALS), strict=True))
    arch = dict(tiny().backbone)
    arch.update(
        image_token_id=ids["<|image_pad|>"],
        video_token_id=ids["<|video_pad|>"],
        vision_start_token_id=ids["<|vision_start|>"],
        vision_end_token_id=ids["<|vision_end|>"],
    )
    torch.manual_seed(11)
    Qwen3VLForConditionalGeneration(Qwen3VLConfig.from_dict(arch)).save_pretrained(str(d))
    tok.save_pretrained(str(d))
    _image_processor(96).save_pretrained(str(d))
    return d


def _images(b=2, v=3, side=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return torch.randint(0, 256, (b, v, 3, side, side), generator=g, dtype=torch.uint8)


def test_checkpoint_supplies_architecture_tokens_and_weights(qwen_dir):
    from safetensors.torch import load_file

    cfg = from_checkpoint(tiny(), qwen_dir)
    saved = json.loads((qwen_dir / "config.json").read_text())
    assert cfg.backbone["image_token_id"] == saved["image_token_id"] != 1000
    assert (cfg.hidden, cfg.num_layers) == (128, 4) and cfg.backbone_path == str(qwen_dir)
    pb = PromptBuilder(cfg)
    assert pb.mode in ("tokenizer", "processor")  # "processor" only where torchvision is installed
    mask = torch.tensor([[True, True, False], [True, False, True]])
    texts = ["pick the cup", "robot: r1; control: joint at 15 Hz\nopen the drawer"]
    inputs, valid = pb(_images(), mask, texts)
    ids = inputs["input_ids"]
    # the processor resized 64 -> 96: (96 / 32)^2 = 9 merged tokens per view, not the 4 of 64 x 64
    assert inputs["image_grid_thw"].tolist() == [[1, 6, 6]] * 6
    assert ((ids == cfg.backbone["image_token_id"]).sum(1) == 27).all()
    # text round-trips through the checkpoint's tokenizer; padding and the missing views are invalid
    tok = _tokenizer()
    for k, t in enumerate(texts):
        assert t in tok.decode(ids[k][inputs["attention_mask"][k].bool()])
    img = ids == cfg.backbone["image_token_id"]
    assert valid[0][img[0]].tolist() == [True] * 18 + [False] * 9
    assert valid[1][img[1]].tolist() == [True] * 9 + [False] * 9 + [True] * 9
    assert not valid[0][~inputs["attention_mask"][0].bool()].any()
    # the backbone runs on these inputs with the checkpoint's weights
    bb = build_backbone(cfg).eval()
    want = load_file(str(qwen_dir / "model.safetensors"))
    got = bb.state_dict()
    assert all(torch.equal(got[k], v) for k, v in want.items() if k in got)
    with torch.no_grad():
        hs = bb(**inputs, output_hidden_states=True).hidden_states
    assert len(hs) == 5 and torch.isfinite(hs[-1]).all()


def test_hf_processor_and_hand_expansion_agree(qwen_dir, monkeypatch):
    """HF's Qwen3VLProcessor (what a machine with torchvision loads) and our expansion give equal inputs."""
    from transformers import Qwen3VLProcessor, processing_utils

    cfg = from_checkpoint(tiny(), qwen_dir)
    hand = PromptBuilder(cfg)
    if hand.mode == "processor":
        pytest.skip("the processor imports here; nothing to compare against")
    # its constructor checks the video processor's class in a registry that needs torchvision
    monkeypatch.setattr(processing_utils.ProcessorMixin, "check_argument_for_proper_class", lambda *a: None)
    real = PromptBuilder(cfg)
    real.processor = Qwen3VLProcessor(image_processor=_image_processor(96), tokenizer=_tokenizer())
    assert real.mode == "processor"
    images, mask = _images(seed=4), torch.tensor([[True, False, True], [True, True, True]])
    texts = ["put the red block in the bowl", "wipe"]
    a, va = hand(images, mask, texts)
    b, vb = real(images, mask, texts)
    for key in ("input_ids", "attention_mask", "mm_token_type_ids", "image_grid_thw"):
        assert torch.equal(a[key], b[key]), key
    torch.testing.assert_close(a["pixel_values"], b["pixel_values"], rtol=0, atol=0)
    assert torch.equal(va, vb)


def test_own_patchify_equals_the_image_processor():
    cfg = tiny()
    images = _images(b=1, v=4, seed=2)[0]
    pv, grid = patchify(images, cfg)
    ref = _image_processor(None)(images=[im.permute(1, 2, 0).numpy() for im in images], return_tensors="pt")
    assert torch.equal(grid, ref["image_grid_thw"])
    torch.testing.assert_close(pv, ref["pixel_values"], rtol=0, atol=1e-6)


def test_byte_prompt_without_a_checkpoint_keeps_one_layout():
    cfg = tiny()
    inputs, valid = PromptBuilder(cfg)(_images(), torch.tensor([[1, 1, 0], [1, 1, 1]]).bool(), ["a", "abcd"])
    assert inputs["input_ids"].shape == (2, 1 + 3 * (4 + 2) + 1 + 4)  # padded to the longest text
    assert inputs["input_ids"][0, -4:].tolist() == [ord("a") + 3, 0, 0, 0]
    assert valid[0].tolist() == [True] * 13 + [False] * 6 + [True, True] + [False] * 3
    assert inputs["attention_mask"][0].tolist() == [1] * 21 + [0] * 3


def test_tokenizer_disagreeing_with_the_config_is_refused(qwen_dir, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(qwen_dir, bad)
    c = json.loads((bad / "config.json").read_text())
    c["image_token_id"] = 300
    (bad / "config.json").write_text(json.dumps(c))
    with pytest.raises(ValueError, match="vision tokens"):
        PromptBuilder(from_checkpoint(tiny(), bad))
    with pytest.raises(FileNotFoundError, match="no config.json"):
        from_checkpoint(tiny(), tmp_path)


def test_instruction_carries_embodiment_and_control(synth_dataset):
    from dataengine.readers.loader import EpisodeDataset, collate
    from model.policy import prompt_texts

    assert instruction("pick", "piper", "joint", 30.0) == "robot: piper; control: joint at 30 Hz\npick"
    assert instruction(" pick ") == "pick"
    ds = EpisodeDataset(synth_dataset, image_size=64)
    (text,) = prompt_texts(collate([ds[0]]))
    assert text.endswith("\n" + ds[0]["task"]) and text.startswith("robot: synth_dual_arm_mobile; control: ")


@pytest.fixture(scope="module")
def mixture(synth_dataset, tmp_path_factory):
    from dataengine.corpus.mixture import build

    p = tmp_path_factory.mktemp("mmb") / "mixture.json"
    p.write_text(json.dumps(build([synth_dataset], cap=1.0)))
    return p


@pytest.mark.slow
def test_training_starts_from_the_checkpoint_and_stays_self_contained(
    qwen_dir, mixture, synth_dataset, tmp_path
):
    from safetensors.torch import load_file

    from model.train import load_checkpoint, train

    own = tmp_path / "qwen"
    shutil.copytree(qwen_dir, own)
    ck = tmp_path / "ck"
    train(mixture, ck, "tiny", 2, 2, backbone=str(own), lr_backbone=0.0, ckpt_every=2)
    # with a zero backbone learning rate the trained checkpoint holds exactly the checkpoint's weights
    start = load_file(str(own / "model.safetensors"))
    trained = load_file(str(ck / "model.safetensors"))
    assert all(torch.equal(trained["backbone." + k], v) for k, v in start.items())
    assert (ck / "prompt" / "tokenizer_config.json").is_file()
    assert (ck / "prompt" / "preprocessor_config.json").is_file()
    # resuming with the same backbone continues (its config reads back equal from the checkpoint)
    r = train(mixture, ck, "tiny", 3, 2, backbone=str(own), lr_backbone=0.0, resume=True, ckpt_every=3)
    assert r["start"] == 2 and len(r["history"]) == 1
    shutil.rmtree(own)  # the checkpoint no longer needs the original files
    model, info = load_checkpoint(ck)
    assert model.prompt.mode != "bytes" and info["config"].backbone_path is None
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "sample",
            "--checkpoint",
            str(ck),
            "--dataset",
            str(synth_dataset),
        ],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "OMP_NUM_THREADS": "1"},
    )
    assert r.returncode == 0, r.stderr
    assert "MSE over" in r.stdout
    # resuming under another config is refused, naming the checkpoint
    with pytest.raises(ValueError, match="another model config"):
        train(mixture, ck, "tiny", 4, 2, resume=True)
    # a fresh byte-prompt run into the same directory does not inherit the old tokenizer
    with pytest.raises(ValueError, match=r"holds a checkpoint \(step 3\); pass --resume .* or --force"):
        train(mixture, ck, "tiny", 1, 2, ckpt_every=1)
    train(mixture, ck, "tiny", 1, 2, ckpt_every=1, force=True)
    assert not (ck / "prompt").exists() and load_checkpoint(ck)[0].prompt.mode == "bytes"


# --- teachers ---------------------------------------------------------------------------------------------


def _export(module, path):
    probe = _images(b=2, v=1, seed=9)[:, 0]
    n = torch.export.Dim("n", min=1)
    torch.export.save(torch.export.export(module, (probe,), dynamic_shapes={"images": {0: n}}), str(path))


def test_exported_teacher_is_the_one_used(mixture, tmp_path):
    from model.teacher import RandomConvTeacher, load_teacher
    from model.train import train

    cfg = tiny()
    probe = _images(b=1, v=5, seed=9)[0]
    for seed in (1234, 7):
        _export(RandomConvTeacher(cfg, seed=seed), tmp_path / f"t{seed}.pt2")
    loaded = load_teacher(tmp_path / "t7.pt2", cfg)
    assert torch.equal(loaded(probe), RandomConvTeacher(cfg, seed=7)(probe))
    base = train(mixture, tmp_path / "a", "tiny", 1, 2, ckpt_every=5)
    same = train(mixture, tmp_path / "b", "tiny", 1, 2, teacher=str(tmp_path / "t1234.pt2"), ckpt_every=5)
    other = train(mixture, tmp_path / "c", "tiny", 1, 2, teacher=str(tmp_path / "t7.pt2"), ckpt_every=5)
    assert base["history"] == same["history"]  # the built-in stand-in, exported: the same loss
    assert other["history"] != base["history"]


def test_teacher_of_the_wrong_width_is_refused(tmp_path):
    from model.config import ModelConfig
    from model.teacher import RandomConvTeacher, load_teacher

    wide = ModelConfig.from_dict({**tiny().to_dict(), "teacher_dim": 48})
    _export(RandomConvTeacher(wide), tmp_path / "wide.pt2")
    with pytest.raises(ValueError, match=r"wide.pt2: teacher output \(1, 64, 48\).*\(1, 64, 32\)"):
        load_teacher(tmp_path / "wide.pt2", tiny())
    (tmp_path / "junk.pt2").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="junk.pt2: not a torch.export teacher program"):
        load_teacher(tmp_path / "junk.pt2", tiny())
    with pytest.raises(FileNotFoundError, match="no such teacher"):
        load_teacher(tmp_path / "absent", tiny())


STAND_IN = '''
import torch
from torch import nn

SEEN = []


class Aggregator(nn.Module):
    """VGGT's interface: (B, S, 3, H, W) in [0, 1] -> per-layer (B, S, 5 + P, 2C) tokens, patch start 5.
    Patch token (r, c) carries r in channel 0 and c in channel 1; the 5 camera/register tokens carry 1e6."""

    def forward(self, x):
        SEEN.append((tuple(x.shape), float(x.min()), float(x.max())))
        b, s, _, h, w = x.shape
        gh, gw = h // 14, w // 14
        t = torch.zeros(b, s, 5 + gh * gw, 2048)
        t[:, :, :5] = 1e6
        r, c = torch.meshgrid(torch.arange(gh), torch.arange(gw), indexing="ij")
        t[:, :, 5:, 0] = r.flatten().float()
        t[:, :, 5:, 1] = c.flatten().float()
        return [t * 0.5, t], 5


class VGGT(nn.Module):
    def __init__(self):
        super().__init__()
        self.aggregator = Aggregator()

    @classmethod
    def from_pretrained(cls, path):
        return cls()
'''


def test_vggt_teacher_pools_patch_tokens_of_the_last_layer(tmp_path, monkeypatch):
    import math

    from model.config import ModelConfig
    from model.teacher import VGGTTeacher, load_teacher

    pkg = tmp_path / "site" / "vggt" / "models"
    pkg.mkdir(parents=True)
    (pkg.parent / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "vggt.py").write_text(textwrap.dedent(STAND_IN))
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    for name in [m for m in sys.modules if m == "vggt" or m.startswith("vggt.")]:
        monkeypatch.delitem(sys.modules, name)
    (tmp_path / "weights").mkdir()
    cfg = ModelConfig.from_dict({**tiny().to_dict(), "teacher_dim": 2048})
    teacher = load_teacher(tmp_path / "weights", cfg)
    assert isinstance(teacher, VGGTTeacher)
    from vggt.models.vggt import SEEN

    out = teacher(torch.full((2, 3, 64, 64), 255, dtype=torch.uint8))
    shape, lo, hi = SEEN[-1]
    assert shape == (2, 1, 3, 518, 518)  # one image per sequence, resized
    assert lo == pytest.approx(1.0, abs=1e-6) and hi == pytest.approx(1.0, abs=1e-6)  # scaled to [0, 1]
    assert out.shape == (2, 64, 2048)
    grid = out[0].reshape(8, 8, 2048)
    side = 518 // 14  # 37 x 37 patches pooled to 8 x 8, camera tokens dropped
    for i in range(8):
        lo, hi = (i * side) // 8, math.ceil((i + 1) * side / 8)
        want = float(np.mean(np.arange(lo, hi)))
        assert torch.allclose(grid[i, :, 0], torch.tensor(want)) and torch.allclose(
            grid[:, i, 1], torch.tensor(want)
        )
    assert float(out.abs().max()) < side
    with pytest.raises(ValueError, match=r"gave \(1369, 2048\) patch tokens, expected \(1369, 32\)"):
        load_teacher(tmp_path / "weights", tiny())
