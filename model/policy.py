"""The MM-ABC policy: backbone -> DeepStack context -> MM-APT, trained by flow matching on clean chunks.

Flow (paper eq. flow, toy_heads, action_loss, total_loss): z_t = (1 - t) eps + t x, t ~ Beta(1.5, 1) clipped
at 0.999, so t = 1 is clean. The x-head predicts x directly (the `v` option predicts v = x - eps and converts
x_hat = z_t + d(t) v_hat, the paper's ablation); d(t) = max(1 - t, 0.05). The masked action loss weighs each
example by d(t)^-2 normalised to unit minibatch mean and gives each active stream (M, B) equal weight; it is
averaged over `draws` noise/time draws that share one context. L = 1.0 L_action + 0.05 L_future.
Masked and padded entries of the noisy input are zeroed, so they cannot influence anything.

Sampling: `euler_steps` uniform Euler steps from Gaussian noise with velocity (x_hat - z_t) / d(t); the last
step (t = 1 - 1/steps, where d(t) = 1/steps as long as 1/steps >= d_min) lands exactly on x_hat, which is
returned as is.
"""

from __future__ import annotations

import torch
from torch import nn

from .backbone import build_backbone, tapped_states
from .config import ModelConfig
from .mmapt import MMAPT, DeepStackContext
from .prompt import PromptBuilder, instruction
from .teacher import GeometryTeacher, RandomConvTeacher


def prompt_texts(batch: dict) -> list[str]:
    """Each example's instruction with its embodiment and control metadata (paper, Section 4.1)."""
    n = len(batch["task"])
    emb = batch.get("embodiment") or [""] * n
    ctl = batch.get("control") or [""] * n
    hz = batch["control_hz"].tolist() if "control_hz" in batch else [0.0] * n
    return [instruction(batch["task"][k], emb[k], ctl[k], hz[k]) for k in range(n)]


class MMABC(nn.Module):
    def __init__(
        self,
        cfg: ModelConfig,
        with_future: bool = True,
        backbone_device=None,
        teacher: GeometryTeacher | None = None,
    ):
        super().__init__()
        self.cfg = cfg
        self.backbone = build_backbone(cfg, backbone_device)
        self.prompt = PromptBuilder(cfg)
        self.context = DeepStackContext(cfg)
        self.expert = MMAPT(cfg, future=with_future)
        # training only: the future stream's frozen teacher (the random-conv stand-in unless one is given);
        # `sample` never needs it
        self.teacher = (teacher if teacher is not None else RandomConvTeacher(cfg)) if with_future else None
        if self.teacher is not None:
            self.teacher.requires_grad_(False)

    # --- observation -> context ---
    def encode(self, images, image_mask, texts):
        prompt, ok = self.prompt(images, image_mask, texts)
        prompt = {k: v.to(images.device) for k, v in prompt.items()}
        states = tapped_states(self.backbone, prompt, self.cfg.taps)
        ctx = self.context(states)
        return ctx, ok.to(images.device)

    def encode_batch(self, batch: dict):
        """The context of a loader batch: its views and its instructions with their metadata."""
        return self.encode(batch["images"], batch["image_mask"], prompt_texts(batch))

    @staticmethod
    def body_active(action_mask: torch.Tensor, cfg: ModelConfig) -> torch.Tensor:
        return action_mask[:, :, cfg.manip_dims :].any(dim=(1, 2))

    def d(self, t: torch.Tensor) -> torch.Tensor:
        return flow_d(t, self.cfg.d_min)

    def denoise(self, z, t, batch, kv, ctx_ok, future=False):
        """x_hat from z_t (the head's output converted for `pred: v`)."""
        mask = batch["action_mask"]
        z = z * mask
        out, fut = self.expert(
            z,
            t,
            batch["state"],
            batch["state_mask"],
            batch["action_is_pad"],
            self.body_active(mask, self.cfg),
            kv,
            ctx_ok,
            future=future,
        )
        if self.cfg.pred == "v":
            out = z + self.d(t)[:, None, None] * out
        return out * mask, fut

    def action_loss(self, x_hat, x, mask, t, w_mean=None) -> torch.Tensor:
        cfg = self.cfg
        return endpoint_loss(x_hat, x, mask, t, cfg.manip_dims, cfg.d_min, w_mean, cfg.loss_weighting)

    def future_loss(self, pred, batch) -> torch.Tensor:
        """eq. future_loss: masked mean of 1 - stabilised cosine against the frozen teacher's grids."""
        cfg = self.cfg
        fi, fm = batch["future_images"], batch["future_mask"]  # (B, V, R, 3, H, W), (B, V, R)
        b, v, r = fm.shape
        with torch.no_grad():
            feats = self.teacher(fi.reshape(b * v * r, *fi.shape[3:])).float()  # (N, cells, D)
        cells = feats.shape[1]
        target = feats.reshape(b, v, r, cells, -1).permute(0, 2, 1, 3, 4).reshape(b, r, v * cells, -1)
        q = fm.permute(0, 2, 1)[..., None].expand(b, r, v, cells).reshape(b, r, v * cells)
        q = q & torch.isfinite(target).all(-1)
        target = torch.where(q[..., None], target, torch.zeros((), device=target.device))  # NaN * 0 is NaN
        per_h = cfg.future_queries
        # fp32 even under autocast: 2048-d dot products and 1 - cos near 0 lose too much in bf16
        pred = pred.float().reshape(b, r, per_h, -1)[:, :, : v * cells]
        delta = cfg.cos_delta
        cos = (pred * target).sum(-1) / (
            torch.sqrt((pred**2).sum(-1) + delta) * torch.sqrt((target**2).sum(-1) + delta)
        )
        cos = torch.where(q, cos, torch.ones((), device=cos.device))
        qf = q.float()
        count = qf.sum().detach()
        dist = torch.distributed
        if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1:
            # normalise by the global count, as one process would; DDP then averages over ranks
            dist.all_reduce(count)
            count = count / dist.get_world_size()
        return ((1 - cos) * qf).sum() / count.clamp(min=1)

    def loss(
        self, batch, generator: torch.Generator | None = None, rows=None, global_batch: int | None = None
    ) -> dict:
        """`rows` (with `global_batch`) pick this process's examples out of noise drawn for the global batch,
        so data-parallel ranks see exactly the noise a single process would."""
        cfg = self.cfg
        x, mask = batch["actions"], batch["action_mask"]
        ctx, ctx_ok = self.encode_batch(batch)
        kv = self.expert.context_kv(ctx)  # once per observation: shared by the draws
        beta = torch.distributions.Beta(cfg.t_alpha, cfg.t_beta)
        bsz = x.shape[0]
        g_b = global_batch or bsz
        rows = torch.arange(bsz) if rows is None else torch.as_tensor(rows)
        l_action = 0.0
        fut_pred = None
        for k in range(cfg.draws):
            t_all = torch.clamp(beta_icdf(beta, torch.rand(g_b, generator=generator)), max=cfg.t_clip)
            t = t_all[rows].to(x.device)
            w_mean = (self.d(t_all) ** -2).mean().to(x.device)  # the global minibatch's, on every rank
            eps = torch.randn((g_b, *x.shape[1:]), generator=generator)[rows].to(x.device)
            z = (1 - t)[:, None, None] * eps + t[:, None, None] * x
            want_future = self.teacher is not None and k == 0  # future supervision is evaluated once
            x_hat, fut = self.denoise(z, t, batch, kv, ctx_ok, future=want_future)
            if want_future:
                fut_pred = fut
            l_action = l_action + self.action_loss(x_hat, x, mask, t, w_mean) / cfg.draws
        l_future = self.future_loss(fut_pred, batch) if fut_pred is not None else torch.zeros(())
        total = cfg.w_action * l_action + cfg.w_future * l_future
        return {"loss": total, "action": l_action.detach(), "future": l_future.detach()}

    @torch.no_grad()
    def sample(self, batch, steps: int | None = None, generator: torch.Generator | None = None, kv=None):
        """A clean chunk (B, T, 80) in the normalised space, from Gaussian noise in `steps` Euler steps."""
        steps = steps or self.cfg.euler_steps
        x = batch["action_mask"]
        if kv is None:
            ctx, ctx_ok = self.encode_batch(batch)
            kv = (self.expert.context_kv(ctx), ctx_ok)
        kvs, ctx_ok = kv
        z = torch.randn(x.shape, generator=generator).to(x.device)
        bsz = x.shape[0]
        # the last step lands exactly on x_hat when d(1 - 1/steps) = 1/steps, i.e. 1/steps >= d_min
        exact_last = 1.0 / steps >= self.cfg.d_min
        for i in range(steps):
            t = torch.full((bsz,), i / steps, device=z.device)
            x_hat, _ = self.denoise(z, t, batch, kvs, ctx_ok)
            if i == steps - 1 and exact_last:
                return x_hat  # z + (1/steps) (x_hat - z) / (1/steps) is x_hat itself
            z = z + (1.0 / steps) * (x_hat - z) / self.d(t)[:, None, None]
        return z


def flow_d(t: torch.Tensor, d_min: float) -> torch.Tensor:
    """d(t) = max(1 - t, d_min): the endpoint-to-velocity divisor."""
    return torch.clamp(1 - t, min=d_min)


def endpoint_loss(
    x_hat, x, mask, t, manip_dims: int, d_min: float, w_mean=None, weighting: str = "inverse_d2"
) -> torch.Tensor:
    """Masked endpoint MSE (paper eq. action_loss): each example weighted by d(t)^-2 normalised to unit
    minibatch mean (`w_mean` overrides the mean, for data-parallel ranks), each active stream (M = the first
    `manip_dims` channels, B the rest) weighted equally. Shared by the policy and the Section 3 toy study.
    `weighting="uniform"` gives every example weight 1 (not the paper's; see ModelConfig.loss_weighting)."""
    if weighting == "uniform":
        w = torch.ones_like(t)
    elif weighting == "inverse_d2":
        w = flow_d(t, d_min) ** -2
        w = w / (w.mean() if w_mean is None else w_mean)
    else:
        raise ValueError(f"loss weighting {weighting!r}: choose inverse_d2 or uniform")
    per_stream, active = [], []
    for sl in (slice(0, manip_dims), slice(manip_dims, None)):
        m = mask[..., sl].float()
        cnt = m.sum(dim=(1, 2))
        err = ((x_hat[..., sl] - x[..., sl]) ** 2 * m).sum(dim=(1, 2))
        per_stream.append(torch.where(cnt > 0, err / cnt.clamp(min=1), torch.zeros_like(err)))
        active.append(cnt > 0)
    n_active = torch.stack(active, 1).float().sum(1)
    per_example = torch.stack(per_stream, 1).sum(1) / n_active.clamp(min=1)
    return (w * per_example * (n_active > 0)).mean()


def beta_icdf(beta: torch.distributions.Beta, u: torch.Tensor) -> torch.Tensor:
    """Beta(a, 1) samples by inversion (u^(1/a)), so a torch.Generator controls them; other shapes use
    torch's sampler."""
    a, b = float(beta.concentration1), float(beta.concentration0)
    if b == 1.0:
        return u ** (1.0 / a)
    return beta.sample(u.shape)
