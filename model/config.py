"""Model configurations: `paper()` (Qwen3-VL-4B, 16 blocks of width 1024) and `tiny()` (CPU, random)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class ModelConfig:
    # backbone (Qwen3-VL); `backbone_path` loads a local checkpoint, otherwise `backbone` builds one at random
    hidden: int = 2560
    num_layers: int = 36
    taps: tuple[int, ...] = (11, 19, 27, 35)  # zero-indexed layers; the last is the context's base
    backbone: dict = field(default_factory=dict)
    backbone_path: str | None = (
        None  # weights to start from (training); never re-read from a trained checkpoint
    )
    processor_path: str | None = None  # tokenizer / image processor files; defaults to backbone_path
    image_size: int = 224
    patch: int = 16
    merge: int = 2
    max_text: int = 96  # instruction tokens (bytes without a tokenizer), metadata included
    # MM-APT
    width: int = 1024
    blocks: int = 16
    heads: int = 16
    ffn: int = 4096
    chunk: int = 64
    near: int = 32  # state token + the first `near` actions are "near", the rest "far"
    manip_dims: int = 58
    body_dims: int = 22
    state_dims: int = 80
    # future branch (training only)
    future_queries: int = 192  # 8 x 8 cells x up to 3 views, per horizon
    horizons: int = 2  # n + 32, n + 64
    teacher_dim: int = 2048
    teacher_grid: int = 8
    # flow
    pred: str = "x"  # "x": clean-chunk head (the paper); "v": the velocity-prediction ablation
    t_alpha: float = 1.5
    t_beta: float = 1.0
    t_clip: float = 0.999
    d_min: float = 0.05
    # "inverse_d2": the paper's d(t)^-2 weights, normalised to unit minibatch mean. "uniform": weight 1 for
    # every t, an option for short CPU runs, where d^-2 puts ~75% of the weight on t > 0.9 and the low-t
    # regime that the first Euler step needs is left untrained (README, "Does the policy learn?")
    loss_weighting: str = "inverse_d2"
    draws: int = 4
    euler_steps: int = 5
    w_action: float = 1.0
    w_future: float = 0.05
    cos_delta: float = 1e-6

    def to_dict(self) -> dict:
        d = asdict(self)
        d["taps"] = list(self.taps)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> ModelConfig:
        d = dict(d)
        d["taps"] = tuple(d["taps"])
        return cls(**d)


def _qwen3vl(hidden: int, layers: int, heads: int, kv: int, head_dim: int, inter: int, vision: dict) -> dict:
    half = head_dim // 2
    sec = [half - 2 * (half // 3), half // 3, half // 3]  # sums to head_dim / 2, as M-RoPE requires
    return {
        "text_config": dict(
            vocab_size=1024,
            hidden_size=hidden,
            intermediate_size=inter,
            num_hidden_layers=layers,
            num_attention_heads=heads,
            num_key_value_heads=kv,
            head_dim=head_dim,
            max_position_embeddings=4096,
            rope_parameters=dict(
                rope_type="default", rope_theta=1e6, mrope_section=sec, mrope_interleaved=True
            ),
        ),
        "vision_config": dict(vision, out_hidden_size=hidden),
        # the vision token ids of our byte vocabulary (model/prompt.py); a real checkpoint brings its own
        "image_token_id": 1000,
        "video_token_id": 1001,
        "vision_start_token_id": 1002,
        "vision_end_token_id": 1003,
    }


def paper() -> ModelConfig:
    """The paper's model. The backbone is Qwen3-VL-4B-Instruct (36 layers, width 2560): pass its local path
    as `backbone_path` to train; without one it is built at random with the same shapes (e.g. on the meta
    device, for the parameter count)."""
    vision = dict(
        depth=24,
        hidden_size=1024,
        intermediate_size=4096,
        num_heads=16,
        patch_size=16,
        spatial_merge_size=2,
        temporal_patch_size=2,
        num_position_embeddings=2304,
        deepstack_visual_indexes=[5, 11, 17],
    )
    return ModelConfig(backbone=_qwen3vl(2560, 36, 32, 8, 128, 9728, vision))


def tiny() -> ModelConfig:
    """A CPU-sized model: random 4-layer Qwen3-VL of width 128, 2 expert blocks of width 64, uniform loss
    weights over t."""
    vision = dict(
        depth=2,
        hidden_size=64,
        intermediate_size=128,
        num_heads=2,
        patch_size=16,
        spatial_merge_size=2,
        temporal_patch_size=2,
        num_position_embeddings=256,
        deepstack_visual_indexes=[0, 1],
    )
    return ModelConfig(
        hidden=128,
        num_layers=4,
        taps=(1, 2, 3),  # two injections for the two blocks (the paper: three, into blocks 0-2 of 16)
        backbone=_qwen3vl(128, 4, 4, 2, 32, 256, vision),
        image_size=64,
        width=64,
        blocks=2,
        heads=4,
        ffn=128,
        teacher_dim=32,
        # not the paper's: at a few hundred CPU steps its d^-2 weighting leaves the model ignoring its
        # observation (the t = 0 prediction equals the mean chunk); `--loss-weighting inverse_d2` restores it
        loss_weighting="uniform",
    )


CONFIGS = {"paper": paper, "tiny": tiny}
