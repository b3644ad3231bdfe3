"""The paper's Section 3 study: clean-action (x) against velocity (v) prediction on a synthetic two-stream
task whose Bayes-optimal denoiser is known in closed form.

Task (paper eq. toy_data). Paired chunks x_M (16 x 58) and x_B (16 x 22), laid out as one 16 x 80 canonical
chunk with a channel mask. A condition c0 ~ N(0, I_12) maps to a task vector tau = g(c0) in R^8 (a fixed
random tanh layer, scaled to unit RMS per coordinate); an equiprobable mode m in {0, 1} sets the arm share
alpha_m in {0.35, 0.65}. For embodiment profile e (one of 6; profiles 4 and 5 supervise no body channel):

    vec(x_s) = a_{e,s} Q_{e,s} [rho_s(m) tau; b_s (2m - 1); u_s],   s in {M, B},
    rho_M = alpha_m, rho_B = 1 - alpha_m, b_M = 0.12, b_B = 1.60, u_s ~ N(0, I_4),

where Q_{e,s} (16 D_s x 13) has orthonormal columns supported on the profile's valid channels, each a
QR-orthonormalised sum of separable columns (a smooth temporal profile of the 4 lowest cosines times a
random channel direction), and a_{e,s} = kappa_{e,s} sqrt(n_{e,s} / 13) with kappa in [0.8, 1.2] and
n_{e,s} the valid entries, so every valid entry has variance of order 1. The bases, the map g and the
amplitudes are fixed by `task_seed`; training seeds vary initialisation, batches, noise and t.

Bayes-optimal denoiser. Write Q = [Q_tau | Q_b | Q_u] (8, 1 and 4 columns) and a = a_{e,s}. Given
(c0, e, m) the stream is Gaussian: x = mu + a Q_u u with mu = a (Q_tau rho tau + Q_b b (2m - 1)), and with
z_t = (1 - t) eps + t x (eps ~ N(0, I), sigma = 1 - t) the pair (u, z_t) is jointly Gaussian with
Cov(u, z) = t a Q_u^T and Cov(z) = t^2 a^2 Q_u Q_u^T + sigma^2 I. Because Q_u has orthonormal columns, with
P = Q_u Q_u^T, (t^2 a^2 P + sigma^2 I)^-1 = (I - P) / sigma^2 + P / (t^2 a^2 + sigma^2), so

    E[u | z_t] = t a Q_u^T (z_t - t mu) / (t^2 a^2 + sigma^2)
    x*(z_t) = E[x | z_t, c0, e, m] = mu + t a^2 P (z_t - t mu) / (t^2 a^2 + sigma^2),

and its risk is E||x - x*||^2 = 4 a^2 sigma^2 / (t^2 a^2 + sigma^2) per stream (the posterior variance
a^2 sigma^2 / (t^2 a^2 + sigma^2) in each of the 4 private directions). Entries off the valid channels are
0 in x and never read: P has zero rows there. The streams are independent given the condition, so the
joint denoiser is the pair of per-stream ones. `ToyTask.bayes` is this formula; `ToyTask.bayes_risk` is
its risk; the tests check both against the generic Gaussian conditional mean and against Monte Carlo.

Network. The policy's own action expert (model.mmapt.MMAPT, without the future stream): separate stream
transformations for M and B, masked joint attention between them (an unsupervised body stream is never
read), and a decoder that reads only the final token features, so no raw-input skip. Its chunk is 16
steps, all in one temporal segment; the "state" token carries the channel mask, and (c0, e, m) reach
every block as three context tokens. Both heads see (z_M, z_B, t, c0, e, m) with the channel masks.

Objective (paper eq. toy_heads). x_hat(x) = f(z_t, t, c) and x_hat(v) = z_t + d(t) g(z_t, t, c),
d(t) = max(1 - t, 0.05), both trained on the policy's masked endpoint MSE with d(t)^-2 weights normalised
to unit minibatch mean (model.policy.endpoint_loss), t ~ Beta(1.5, 1). A paired run trains both heads in
lockstep from one initialisation on the same batches, noise and flow times.

Panels: (a) normalised singular values of centred x, v = x - eps and eps for one profile's flattened
928-dimensional manipulation chunks; (b) endpoint-estimate variance across 24 noises with the clean chunk
fixed, over the clean chunk's variance; (c) excess endpoint MSE over x* (same inputs), as v/x ratio;
(d) task-allocation error and off-subspace mass of chunks sampled with uniform Euler steps. The
allocation error reads each active stream's share of tau out of the known basis, rho_hat_s =
<l_s[:8], tau> / |tau|^2 with l_s = Q^T vec(x_s) / a, and takes the distance to the nearest valid pair
(alpha_m', 1 - alpha_m') averaged over the active streams, so a chunk whose two streams claim the same
share counts as a coordination error even inside the subspace. Off-subspace mass is
|(I - Q Q^T) vec(x_s)|^2 / |vec(x_s)|^2, averaged over active streams.
"""

from __future__ import annotations

import copy
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from .config import ModelConfig
from .mmapt import MMAPT
from .policy import beta_icdf, endpoint_loss, flow_d

T, DM, DB = 16, 58, 22
D = DM + DB
RANK, TAU, PRIVATE = 13, 8, 4
ALPHA = (0.35, 0.65)
B_SHIFT = (0.12, 1.60)  # b_M, b_B
PROFILE_DIMS = ((58, 22), (46, 14), (38, 8), (29, 4), (24, 0), (12, 0))  # valid (M, B) channels
T_VARIANCE = (0.01, 0.05, 0.1, 0.2, 0.5)  # panel (b)
T_EXCESS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.7, 0.9)  # panel (c)
EULER_STEPS = (1, 2, 5, 8, 16)  # panel (d)
NOISES = 24
PAPER = {  # the paper's Section 3 figures (x, v)
    "variance_t0.01": (0.023, 0.54),
    "variance_t0.2": (0.35, 0.63),
    "excess_ratio_t0.01": 1.64,
    "allocation_5_steps": (0.0090, 0.0106),
    "off_subspace_5_steps": (0.095, 0.104),
}


@dataclass(frozen=True)
class ToyConfig:
    width: int
    blocks: int
    heads: int
    ffn: int
    updates: int
    batch: int
    lr: float
    seeds: int
    warmup: int = 100
    task_seed: int = 0
    eval_chunks: int = 32  # clean chunks of panel (b), each with NOISES noises
    eval_batch: int = 1024  # held-out examples per t of panel (c)
    samples: int = 512  # sampled chunks per step budget of panel (d)
    t_clip: float = 0.999
    d_min: float = 0.05
    # the paper's d(t)^-2 weights; "uniform" is a diagnostic, not the paper's study (README)
    loss_weighting: str = "inverse_d2"

    def expert(self) -> ModelConfig:
        return ModelConfig(
            hidden=self.width,
            width=self.width,
            blocks=self.blocks,
            heads=self.heads,
            ffn=self.ffn,
            chunk=T,
            near=T,  # one temporal segment: every token reads every other
            manip_dims=DM,
            body_dims=DB,
            state_dims=D,
            d_min=self.d_min,
            t_clip=self.t_clip,
        )


def cpu() -> ToyConfig:
    """Sized for this 2-core machine: 4 paired seeds in well under 30 minutes."""
    return ToyConfig(width=64, blocks=2, heads=4, ffn=128, updates=4000, batch=32, lr=2e-3, seeds=4)


def paper() -> ToyConfig:
    """The paper's: 4 blocks of width 512, 12,000 updates of batch 256, 8 paired seeds (a GPU's work)."""
    return ToyConfig(
        width=512, blocks=4, heads=8, ffn=2048, updates=12_000, batch=256, lr=3e-4, seeds=8, warmup=500
    )


def smoke() -> ToyConfig:
    """Seconds, not minutes: checks the pipeline end to end; its numbers mean nothing."""
    return ToyConfig(
        width=32,
        blocks=1,
        heads=2,
        ffn=64,
        updates=20,
        batch=32,
        lr=1e-3,
        seeds=2,
        warmup=5,
        eval_chunks=4,
        eval_batch=64,
        samples=32,
    )


CONFIGS = {"cpu": cpu, "paper": paper, "smoke": smoke}


# --- the task ------------------------------------------------------------------------------------------------


class ToyTask:
    """Profiles, bases, amplitudes and the task map, all fixed by `seed`. Arrays are float64 numpy; `sample`
    returns torch float32 tensors."""

    def __init__(self, seed: int = 0):
        rng = np.random.default_rng(seed)
        self.mask = np.zeros((len(PROFILE_DIMS), D), dtype=bool)
        self.Q = np.zeros((len(PROFILE_DIMS), 2, T * max(DM, DB), RANK))  # per (e, s), rows of vec(x_s)
        self.a = np.zeros((len(PROFILE_DIMS), 2))
        for e, (km, kb) in enumerate(PROFILE_DIMS):
            for s, (k, width, off) in enumerate(((km, DM, 0), (kb, DB, DM))):
                if k == 0:
                    continue
                ch = np.sort(rng.choice(width, size=k, replace=False))
                self.mask[e, off + ch] = True
                self.Q[e, s, : T * width] = _smooth_basis(rng, ch, width)
                self.a[e, s] = rng.uniform(0.8, 1.2) * math.sqrt(T * k / RANK)
        self.W = rng.normal(size=(TAU, 12)) / math.sqrt(12)
        probe = np.tanh(rng.normal(size=(100_000, 12)) @ self.W.T)
        self.tau_scale = 1.0 / np.sqrt((probe**2).mean(0))

    @property
    def profiles(self) -> int:
        return len(PROFILE_DIMS)

    def basis(self, e: int, s: int) -> np.ndarray:
        """Q_{e,s}: (16 D_s, 13), orthonormal columns; zero for a stream the profile does not supervise."""
        return self.Q[e, s, : T * (DM, DB)[s]]

    def tau(self, c0: np.ndarray) -> np.ndarray:
        return np.tanh(c0 @ self.W.T) * self.tau_scale

    def latent_mean(self, tau: np.ndarray, m: np.ndarray, s: int) -> np.ndarray:
        """[rho_s(m) tau; b_s (2m - 1); 0] for each example: (n, 13)."""
        a_m = np.where(m == 1, ALPHA[1], ALPHA[0])
        rho = a_m if s == 0 else 1 - a_m
        out = np.zeros((len(m), RANK))
        out[:, :TAU] = rho[:, None] * tau
        out[:, TAU] = B_SHIFT[s] * (2 * m - 1)
        return out

    def chunks(self, e, latent_m, latent_b) -> np.ndarray:
        """(n, 16, 80) chunks from per-stream latents (n, 13)."""
        n = len(e)
        x = np.zeros((n, T, D))
        for s, lat, sl, width in ((0, latent_m, slice(0, DM), DM), (1, latent_b, slice(DM, D), DB)):
            Q = self.Q[e, s, : T * width]  # (n, 16 D_s, 13)
            vec = self.a[e, s][:, None] * np.einsum("nij,nj->ni", Q, lat)
            x[:, :, sl] = vec.reshape(n, T, width)
        return x

    def draw(self, n: int, rng: np.random.Generator, e: np.ndarray | None = None) -> dict:
        """n examples: conditions, latents and clean chunks (numpy)."""
        e = rng.integers(0, self.profiles, size=n) if e is None else np.asarray(e)
        m = rng.integers(0, 2, size=n)
        c0 = rng.normal(size=(n, 12))
        tau = self.tau(c0)
        u = rng.normal(size=(2, n, PRIVATE))
        lat = []
        for s in (0, 1):
            v = self.latent_mean(tau, m, s)
            v[:, TAU + 1 :] = u[s]
            lat.append(v)
        return {"e": e, "m": m, "c0": c0, "tau": tau, "u": u, "x": self.chunks(e, *lat), "mask": self.mask[e]}

    def bayes(self, z: np.ndarray, t: np.ndarray, d: dict) -> np.ndarray:
        """x*(z_t) = E[x | z_t, c0, e, m] (the module docstring's formula), (n, 16, 80)."""
        z, t = np.asarray(z, dtype=np.float64), np.asarray(t, dtype=np.float64)
        e, n = d["e"], len(d["e"])
        mu = self.chunks(e, self.latent_mean(d["tau"], d["m"], 0), self.latent_mean(d["tau"], d["m"], 1))
        out = mu.copy()
        for s, sl, width in ((0, slice(0, DM), DM), (1, slice(DM, D), DB)):
            Qu = self.Q[e, s, : T * width, TAU + 1 :]  # (n, 16 D_s, 4)
            a = self.a[e, s]
            r = (z[:, :, sl] - t[:, None, None] * mu[:, :, sl]).reshape(n, -1)
            gain = t * a**2 / (t**2 * a**2 + (1 - t) ** 2)
            proj = np.einsum("nij,nj->ni", Qu, np.einsum("nij,ni->nj", Qu, r))
            out[:, :, sl] += (gain[:, None] * proj).reshape(n, T, width)
        return out

    def bayes_risk(self, t: float, e: int) -> float:
        """E|x - x*|^2 summed over both streams of profile e."""
        sig2 = (1 - t) ** 2
        return float(
            sum(
                PRIVATE * self.a[e, s] ** 2 * sig2 / (t**2 * self.a[e, s] ** 2 + sig2)
                for s in (0, 1)
                if self.a[e, s] > 0
            )
        )

    def readout(self, x: np.ndarray, d: dict) -> dict:
        """Per example: task-allocation error and off-subspace mass of chunks x (n, 16, 80)."""
        e, n = d["e"], len(d["e"])
        shares, off, active = np.zeros((n, 2)), np.zeros((n, 2)), self.a[e] > 0
        tau2 = (d["tau"] ** 2).sum(1)
        for s, sl, width in ((0, slice(0, DM), DM), (1, slice(DM, D), DB)):
            Q = self.Q[e, s, : T * width]
            vec = x[:, :, sl].reshape(n, -1) * self.mask[e][:, None, sl].repeat(T, 1).reshape(n, -1)
            coef = np.einsum("nij,ni->nj", Q, vec)
            lat = coef / np.where(active[:, s], self.a[e, s], 1.0)[:, None]
            shares[:, s] = (lat[:, :TAU] * d["tau"]).sum(1) / tau2
            inside = (coef**2).sum(1)
            total = (vec**2).sum(1)
            off[:, s] = np.where(total > 0, 1 - inside / np.maximum(total, 1e-30), 0.0)
        err = []
        for a_m in ALPHA:
            dev = np.abs(shares - np.array([a_m, 1 - a_m])[None]) * active
            err.append(dev.sum(1) / active.sum(1))
        return {
            "allocation": np.minimum(*err),
            "off_subspace": (off * active).sum(1) / active.sum(1),
        }


def _smooth_basis(rng: np.random.Generator, ch: np.ndarray, width: int) -> np.ndarray:
    """13 orthonormal, temporally smooth columns of vec(16 x width) on channels `ch`."""
    steps = (np.arange(T) + 0.5) / T
    cos = np.stack([np.cos(math.pi * f * steps) for f in range(4)], 1)  # (16, 4)
    cols = []
    for _ in range(RANK):
        prof = cos @ (rng.normal(size=4) / (1 + np.arange(4)))
        w = np.zeros(width)
        w[ch] = rng.normal(size=len(ch))
        cols.append(np.outer(prof, w).reshape(-1))
    q, r = np.linalg.qr(np.stack(cols, 1))
    assert np.abs(np.diag(r)).min() > 1e-8, "degenerate toy basis"
    off = np.ones(width, dtype=bool)
    off[ch] = False
    q = q.reshape(T, width, RANK)
    q[:, off] = 0.0  # exactly: Householder QR leaves 1e-17 residue on rows that were zero
    return q.reshape(T * width, RANK)


# --- the network ---------------------------------------------------------------------------------------------


class ToyDenoiser(nn.Module):
    """MM-APT on the toy's 16 x 80 chunks, conditioned on (t, c0, e, m); `pred` picks the head."""

    def __init__(self, cfg: ToyConfig, pred: str):
        super().__init__()
        if pred not in ("x", "v"):
            raise ValueError(f"pred {pred!r}: choose x or v")
        self.pred, self.d_min = pred, cfg.d_min
        ec = cfg.expert()
        self.expert = MMAPT(ec, future=False)
        w = ec.hidden
        self.c0_tok = nn.Sequential(nn.Linear(12, w), nn.SiLU(), nn.Linear(w, w))
        self.e_tok = nn.Embedding(len(PROFILE_DIMS), w)
        self.m_tok = nn.Embedding(2, w)
        # the same condition, added to every action token's flow-time embedding: attention to the context
        # alone learns it too slowly at CPU scale (high-t examples, which need no condition, carry most of
        # the loss weight)
        self.cond = nn.Sequential(nn.Linear(12 + len(PROFILE_DIMS) + 1, w), nn.SiLU(), nn.Linear(w, w))

    def forward(self, z, t, c0, e, m, mask):
        bsz = z.shape[0]
        z = z * mask
        ctx = torch.stack([self.c0_tok(c0), self.e_tok(e), self.m_tok(m)], dim=1)
        kv = self.expert.context_kv(ctx)
        ok = torch.ones(bsz, ctx.shape[1], dtype=torch.bool)
        chan = mask[:, 0]  # (B, 80): the profile's channel mask, on the state token
        out, _ = self.expert(
            z,
            t,
            torch.zeros_like(chan, dtype=z.dtype),
            chan,
            torch.zeros(bsz, T, dtype=torch.bool),
            chan[:, DM:].any(1),
            kv,
            ok,
            cond=self.cond(
                torch.cat(
                    [c0, nn.functional.one_hot(e, len(PROFILE_DIMS)).to(c0.dtype), m[:, None].to(c0.dtype)], 1
                )
            ),
        )
        if self.pred == "v":
            out = z + flow_d(t, self.d_min)[:, None, None] * out
        return out * mask


def tensors(d: dict) -> dict:
    return {
        "x": torch.as_tensor(d["x"], dtype=torch.float32),
        "mask": torch.as_tensor(d["mask"], dtype=torch.float32)[:, None].expand(-1, T, -1),
        "c0": torch.as_tensor(d["c0"], dtype=torch.float32),
        "e": torch.as_tensor(d["e"], dtype=torch.long),
        "m": torch.as_tensor(d["m"], dtype=torch.long),
    }


def estimate(net: ToyDenoiser, z: np.ndarray, t: np.ndarray, d: dict, batch: int = 1024) -> np.ndarray:
    tt = tensors(d)
    out = []
    with torch.no_grad():
        for i in range(0, len(z), batch):
            s = slice(i, i + batch)
            out.append(
                net(
                    torch.as_tensor(z[s], dtype=torch.float32),
                    torch.as_tensor(t[s], dtype=torch.float32),
                    tt["c0"][s],
                    tt["e"][s],
                    tt["m"][s],
                    tt["mask"][s],
                ).numpy()
            )
    return np.concatenate(out).astype(np.float64)


def _subset(d: dict, idx) -> dict:
    return {k: (v[:, idx] if k == "u" else v[idx]) for k, v in d.items()}


# --- one paired run ------------------------------------------------------------------------------------------


def train_pair(task: ToyTask, cfg: ToyConfig, seed: int, log=None) -> dict[str, ToyDenoiser]:
    """Both heads from one initialisation, stepped in lockstep on the same batches, noise and flow times."""
    torch.manual_seed(seed)
    nets = {"x": ToyDenoiser(cfg, "x")}
    nets["v"] = copy.deepcopy(nets["x"])
    nets["v"].pred = "v"
    opts = {
        k: torch.optim.AdamW(n.parameters(), lr=cfg.lr, betas=(0.9, 0.95), weight_decay=0.0)
        for k, n in nets.items()
    }
    rng = np.random.default_rng(10_000 + seed)
    gen = torch.Generator().manual_seed(20_000 + seed)
    beta = torch.distributions.Beta(1.5, 1.0)
    for step in range(cfg.updates):
        lr = cfg.lr * _schedule(step, cfg)
        b = tensors(task.draw(cfg.batch, rng))
        t = torch.clamp(beta_icdf(beta, torch.rand(cfg.batch, generator=gen)), max=cfg.t_clip)
        eps = torch.randn(b["x"].shape, generator=gen)
        z = (1 - t)[:, None, None] * eps + t[:, None, None] * b["x"]
        for k, net in nets.items():
            for g in opts[k].param_groups:
                g["lr"] = lr
            x_hat = net(z, t, b["c0"], b["e"], b["m"], b["mask"])
            loss = endpoint_loss(x_hat, b["x"], b["mask"], t, DM, cfg.d_min, weighting=cfg.loss_weighting)
            opts[k].zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
            opts[k].step()
            if log is not None and (step % 250 == 0 or step == cfg.updates - 1):
                log(seed, step, k, float(loss.detach()))
    for n in nets.values():
        n.eval()
    return nets


def _schedule(step: int, cfg: ToyConfig) -> float:
    """Linear warm-up, then cosine decay to a tenth."""
    if step < cfg.warmup:
        return (step + 1) / cfg.warmup
    p = (step - cfg.warmup) / max(1, cfg.updates - cfg.warmup)
    return 0.1 + 0.45 * (1 + math.cos(math.pi * p))


def masked_mse(x_hat: np.ndarray, x: np.ndarray, mask: np.ndarray) -> float:
    """Endpoint MSE over the valid entries, pooled."""
    m = np.broadcast_to(mask[:, None], x.shape)
    return float(((x_hat - x) ** 2 * m).sum() / m.sum())


def evaluate(task: ToyTask, cfg: ToyConfig, nets: dict[str, ToyDenoiser], seed: int) -> dict:
    """Panels (b)-(d) for one paired run, on held-out draws shared by both heads and the Bayes denoiser."""
    rng = np.random.default_rng(30_000 + seed)
    out: dict = {"variance": {}, "excess": {}, "mse": {}, "sampling": {}}
    # (b) the clean chunk fixed, NOISES noises: variance across noises / the clean chunk's variance
    fixed = task.draw(cfg.eval_chunks, rng)
    rep = np.repeat(np.arange(cfg.eval_chunks), NOISES)
    d_rep = _subset(fixed, rep)
    valid = np.broadcast_to(fixed["mask"][:, None], fixed["x"].shape)
    clean_var = np.array([fixed["x"][i][valid[i]].var() for i in range(cfg.eval_chunks)])
    for t in T_VARIANCE:
        eps = rng.normal(size=d_rep["x"].shape)
        z = (1 - t) * eps + t * d_rep["x"]
        tt = np.full(len(z), t)
        ests = {k: estimate(n, z, tt, d_rep) for k, n in nets.items()}
        ests["bayes"] = task.bayes(z, tt, d_rep)
        row = {}
        for k, x_hat in ests.items():
            x_hat = x_hat.reshape(cfg.eval_chunks, NOISES, T, D)
            var = x_hat.var(axis=1)  # across noises, per entry
            per = np.array([var[i][valid[i]].mean() for i in range(cfg.eval_chunks)]) / clean_var
            row[k] = float(per.mean())
        out["variance"][str(t)] = row
    # (c) excess endpoint MSE over x* on the same inputs
    held = task.draw(cfg.eval_batch, rng)
    for t in T_EXCESS:
        eps = rng.normal(size=held["x"].shape)
        z = (1 - t) * eps + t * held["x"]
        tt = np.full(len(z), t)
        bayes = masked_mse(task.bayes(z, tt, held), held["x"], held["mask"])
        # the conditional mean alone (z ignored): what a head that learned the condition but not z scores
        mean = masked_mse(task.bayes(z, np.zeros(len(z)), held), held["x"], held["mask"])
        row = {"bayes": bayes, "condition_mean": mean}
        for k, n in nets.items():
            row[k] = masked_mse(estimate(n, z, tt, held), held["x"], held["mask"])
        out["mse"][str(t)] = row
        out["excess"][str(t)] = {k: row[k] - bayes for k in nets}
    # (d) sampled chunks, uniform Euler steps from Gaussian noise (the same noise for both heads)
    cond = task.draw(cfg.samples, rng)
    z0 = rng.normal(size=cond["x"].shape)
    for steps in EULER_STEPS:
        row = {}
        for k, n in nets.items():
            x = sample(n, z0, cond, steps)
            r = task.readout(x, cond)
            row[k] = {
                "allocation": float(r["allocation"].mean()),
                "off_subspace": float(r["off_subspace"].mean()),
            }
        out["sampling"][str(steps)] = row
    return out


def sample(net: ToyDenoiser, z0: np.ndarray, d: dict, steps: int) -> np.ndarray:
    """Uniform Euler steps with velocity (x_hat - z_t) / d(t), from z0 (n, 16, 80)."""
    z = z0.copy()
    for i in range(steps):
        t = np.full(len(z), i / steps)
        x_hat = estimate(net, z, t, d)
        z = z + (1.0 / steps) * (x_hat - z) / np.maximum(1 - t, net.d_min)[:, None, None]
    return z * d["mask"][:, None]


def spectrum(task: ToyTask, n: int = 2048, e: int = 0, seed: int = 0) -> dict:
    """Panel (a): normalised singular values of centred, flattened 928-d manipulation chunks."""
    rng = np.random.default_rng(40_000 + seed)
    d = task.draw(n, rng, e=np.full(n, e))
    x = d["x"][:, :, :DM].reshape(n, -1)
    eps = rng.normal(size=x.shape)
    out = {}
    for k, a in (("x", x), ("v", x - eps), ("eps", eps)):
        s = np.linalg.svd(a - a.mean(0), compute_uv=False)
        out[k] = (s / s[0]).tolist()
    out["rank_x"] = int((np.array(out["x"]) > 1e-8).sum())
    return out


# --- the study -----------------------------------------------------------------------------------------------


def _one_seed(args) -> dict:
    cfg, seed = args
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    task = ToyTask(cfg.task_seed)
    nets = train_pair(task, cfg, seed)
    t1 = time.perf_counter()
    r = evaluate(task, cfg, nets, seed)
    r["seed"], r["train_s"], r["eval_s"] = seed, t1 - t0, time.perf_counter() - t1
    return r


def summarise(runs: list[dict]) -> dict:
    """Seed means, spreads and the direction of every panel."""

    def stat(vals):
        a = np.asarray(vals, dtype=float)
        return {
            "mean": float(a.mean()),
            "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
            "seeds": a.tolist(),
        }

    s: dict = {"variance": {}, "excess": {}, "excess_ratio": {}, "sampling": {}}
    for t in map(str, T_VARIANCE):
        s["variance"][t] = {k: stat([r["variance"][t][k] for r in runs]) for k in ("x", "v", "bayes")}
    for t in map(str, T_EXCESS):
        s["excess"][t] = {k: stat([r["excess"][t][k] for r in runs]) for k in ("x", "v")}
        s["excess_ratio"][t] = stat([r["excess"][t]["v"] / r["excess"][t]["x"] for r in runs])
    for n in map(str, EULER_STEPS):
        s["sampling"][n] = {
            k: {q: stat([r["sampling"][n][k][q] for r in runs]) for q in ("allocation", "off_subspace")}
            for k in ("x", "v")
        }
    var, samp = s["variance"], s["sampling"]["5"]
    s["directions"] = {
        "b: x below v at every t": all(var[t]["x"]["mean"] < var[t]["v"]["mean"] for t in var),
        "b: seeds with x below v at every t": sum(
            all(r["variance"][t]["x"] < r["variance"][t]["v"] for t in var) for r in runs
        ),
        "c: v/x ratio above 1 at t=0.01": s["excess_ratio"]["0.01"]["mean"] > 1,
        "c: seeds with ratio above 1 at t=0.01": sum(
            r["excess"]["0.01"]["v"] > r["excess"]["0.01"]["x"] for r in runs
        ),
        "d: x below v in allocation error at 5 steps": samp["x"]["allocation"]["mean"]
        < samp["v"]["allocation"]["mean"],
        "d: seeds with x below v at 5 steps": sum(
            r["sampling"]["5"]["x"]["allocation"] < r["sampling"]["5"]["v"]["allocation"] for r in runs
        ),
        "d: x below v in off-subspace mass at 5 steps": samp["x"]["off_subspace"]["mean"]
        < samp["v"]["off_subspace"]["mean"],
    }
    return s


def run_study(cfg: ToyConfig, out: Path, jobs: int | None = None, progress=None) -> dict:
    """Spectrum, the paired seeds (in `jobs` processes), the summary, panels (a)-(d) as PNG + JSON."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    task = ToyTask(cfg.task_seed)
    spec = spectrum(task)
    jobs = max(1, min(jobs or os.cpu_count() or 1, cfg.seeds))
    runs = []
    args = [(cfg, seed) for seed in range(cfg.seeds)]
    if jobs == 1:
        for a in args:
            runs.append(_one_seed(a))
            if progress:
                progress(len(runs), cfg.seeds)
    else:
        import multiprocessing as mp

        with ProcessPoolExecutor(jobs, mp_context=mp.get_context("spawn")) as pool:
            for r in pool.map(_one_seed, args):
                runs.append(r)
                if progress:
                    progress(len(runs), cfg.seeds)
    summary = summarise(runs)
    result = {
        "config": asdict(cfg),
        "paper": PAPER,
        "spectrum": {k: v for k, v in spec.items() if k == "rank_x"}
        | {k: spec[k][:64] for k in ("x", "v", "eps")},
        "summary": summary,
        "runs": runs,
        "wall_s": time.perf_counter() - t0,
    }
    _write(out, spec, result)
    return result


def _write(out: Path, spec: dict, result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = result["summary"]
    colours = {"x": "tab:blue", "v": "tab:orange", "bayes": "0.4", "eps": "0.6"}
    panels = {
        "a": {"rank_x": spec["rank_x"], "singular_values": {k: spec[k] for k in ("x", "v", "eps")}},
        "b": {"t": list(T_VARIANCE), "normalised_variance": s["variance"]},
        "c": {"t": list(T_EXCESS), "excess": s["excess"], "ratio_v_over_x": s["excess_ratio"]},
        "d": {"steps": list(EULER_STEPS), "sampling": s["sampling"]},
    }
    fig, axes = plt.subplots(1, 4, figsize=(18, 4))
    draw = {"a": _panel_a, "b": _panel_b, "c": _panel_c, "d": _panel_d}
    for (name, data), ax in zip(panels.items(), axes, strict=True):
        draw[name](ax, data, colours)
        (out / f"panel_{name}.json").write_text(json.dumps(data, indent=1) + "\n")
        single, one = plt.subplots(figsize=(5, 4))
        draw[name](one, data, colours)
        single.tight_layout()
        single.savefig(out / f"panel_{name}.png", dpi=110)
        plt.close(single)
    fig.tight_layout()
    fig.savefig(out / "toy.png", dpi=110)
    plt.close(fig)
    (out / "toy.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "toy.md").write_text(markdown_table(result))


def _panel_a(ax, data, c):
    for k, label in (("x", "clean x"), ("v", "velocity v"), ("eps", "noise")):
        sv = np.maximum(np.asarray(data["singular_values"][k][:40]), 1e-17)
        ax.semilogy(np.arange(1, len(sv) + 1), sv, "o-", ms=3, color=c[k], label=label)
    ax.axvline(13, color="0.7", ls=":")
    ax.set(
        title=f"(a) spectrum: clean rank {data['rank_x']}",
        xlabel="index",
        ylabel="s_i / s_1",
        ylim=(1e-17, 2),
    )
    ax.legend()


def _panel_b(ax, data, c):
    ts = data["t"]
    for k in ("x", "v", "bayes"):
        m = [data["normalised_variance"][str(t)][k]["mean"] for t in ts]
        sd = [data["normalised_variance"][str(t)][k]["std"] for t in ts]
        ax.errorbar(
            ts, m, yerr=sd, marker="o", capsize=3, color=c[k], label={"bayes": "Bayes x*"}.get(k, f"{k}-pred")
        )
    ax.set(
        xscale="log",
        yscale="log",
        title="(b) endpoint variance across 24 noises",
        xlabel="t",
        ylabel="var / clean var",
    )
    ax.legend()


def _panel_c(ax, data, c):
    ts = data["t"]
    m = [data["ratio_v_over_x"][str(t)]["mean"] for t in ts]
    sd = [data["ratio_v_over_x"][str(t)]["std"] for t in ts]
    ax.errorbar(ts, m, yerr=sd, marker="o", capsize=3, color="k")
    ax.axhline(1, color="0.7", ls=":")
    ax.set(xscale="log", title="(c) excess risk over Bayes, v / x", xlabel="t", ylabel="ratio")


def _panel_d(ax, data, c):
    st = data["steps"]
    for k in ("x", "v"):
        m = [data["sampling"][str(n)][k]["allocation"]["mean"] for n in st]
        sd = [data["sampling"][str(n)][k]["allocation"]["std"] for n in st]
        ax.errorbar(st, m, yerr=sd, marker="o", capsize=3, color=c[k], label=f"{k}-pred")
    ax.set(xscale="log", title="(d) task-allocation error of samples", xlabel="Euler steps", ylabel="error")
    ax.set_xticks(st, [str(n) for n in st])
    ax.legend()


def report_lines(result: dict) -> list[str]:
    """The table `mmabc toy` prints: each panel's seed means (x, v) beside the paper's, and the directions."""
    s, p = result["summary"], PAPER
    n = len(result["runs"])

    def pm(d):
        return f"{d['mean']:.4g} ± {d['std']:.2g}"

    lines = [f"(a) clean spectrum rank {result['spectrum']['rank_x']} (prescribed 13)"]
    for t in map(str, T_VARIANCE):
        v = s["variance"][t]
        lines.append(
            f"(b) t={t:<5} endpoint variance  x {pm(v['x'])}  v {pm(v['v'])}  Bayes {v['bayes']['mean']:.3g}"
        )
    lines.append(
        f"    paper: t=0.01 x {p['variance_t0.01'][0]} v {p['variance_t0.01'][1]}; t=0.2 x {p['variance_t0.2'][0]} v {p['variance_t0.2'][1]}"
    )
    for t in map(str, T_EXCESS):
        e = s["excess"][t]
        lines.append(
            f"(c) t={t:<5} excess MSE  x {pm(e['x'])}  v {pm(e['v'])}  ratio v/x {pm(s['excess_ratio'][t])}"
        )
    lines.append(f"    paper: ratio {p['excess_ratio_t0.01']} at t=0.01")
    for k in map(str, EULER_STEPS):
        d = s["sampling"][k]
        lines.append(
            f"(d) {k:>2} steps allocation  x {pm(d['x']['allocation'])}  v {pm(d['v']['allocation'])};"
            f"  off-subspace  x {pm(d['x']['off_subspace'])}  v {pm(d['v']['off_subspace'])}"
        )
    lines.append(
        f"    paper: 5 steps allocation x {p['allocation_5_steps'][0]} v {p['allocation_5_steps'][1]}, "
        f"off-subspace x {p['off_subspace_5_steps'][0]} v {p['off_subspace_5_steps'][1]}"
    )
    for k, v in s["directions"].items():
        lines.append(f"direction {k}: {v if isinstance(v, bool) else f'{v}/{n}'}")
    return lines


def markdown_table(result: dict) -> str:
    """The README's table: seed means ± std of x and v beside the paper's, and whether the direction holds."""
    s, p, n = result["summary"], PAPER, len(result["runs"])

    def pm(d):
        return f"{d['mean']:.3g} ± {d['std']:.2g}"

    rows = [
        "| panel | quantity | x-pred | v-pred | paper (x, v) | x better? seeds |",
        "|---|---|---|---|---|---|",
    ]
    for t in map(str, T_VARIANCE):
        v = s["variance"][t]
        paper = {"0.01": p["variance_t0.01"], "0.2": p["variance_t0.2"]}.get(t)
        wins = sum(r["variance"][t]["x"] < r["variance"][t]["v"] for r in result["runs"])
        rows.append(
            f"| (b) | endpoint variance / clean variance, t = {t} (Bayes {v['bayes']['mean']:.3g}) | {pm(v['x'])} | "
            f"{pm(v['v'])} | {f'{paper[0]}, {paper[1]}' if paper else ''} | {wins}/{n} |"
        )
    for t in map(str, T_EXCESS):
        e = s["excess"][t]
        wins = sum(r["excess"][t]["x"] < r["excess"][t]["v"] for r in result["runs"])
        paper = f"ratio {p['excess_ratio_t0.01']}" if t == "0.01" else ""
        rows.append(
            f"| (c) | excess MSE over Bayes, t = {t}; ratio v/x {pm(s['excess_ratio'][t])} | {pm(e['x'])} | "
            f"{pm(e['v'])} | {paper} | {wins}/{n} |"
        )
    for k in map(str, EULER_STEPS):
        d = s["sampling"][k]
        wins = sum(
            r["sampling"][k]["x"]["allocation"] < r["sampling"][k]["v"]["allocation"] for r in result["runs"]
        )
        paper = (
            f"{p['allocation_5_steps'][0]}, {p['allocation_5_steps'][1]}; off-subspace "
            f"{p['off_subspace_5_steps'][0]}, {p['off_subspace_5_steps'][1]}"
            if k == "5"
            else ""
        )
        rows.append(
            f"| (d) | allocation error, {k} steps (off-subspace x {pm(d['x']['off_subspace'])}, v "
            f"{pm(d['v']['off_subspace'])}) | {pm(d['x']['allocation'])} | {pm(d['v']['allocation'])} | {paper} | "
            f"{wins}/{n} |"
        )
    return "\n".join(rows) + "\n"
