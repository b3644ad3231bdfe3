"""Sparse DeepStack context and MM-APT, the two-stream masked joint-attention action transformer.

Context (paper eq. deepstack): C_{-1} = H^{35}; C_i = C_{i-1} + g_i * P_i(LN(H^{l_i})) for (l_0, l_1, l_2) =
(11, 19, 27), with zero-initialised gates g_i (the projections P_i are not). Block i reads C_i for i = 0, 1,
2 and later blocks retain C_2; each block projects its context to its own K/V once per observation. The
context is read-only: no action token writes to it.

Streams: M (manipulation, 58 dims) and B (body, 22 dims), each 65 tokens (state token + 64 actions), and
during training F (future queries, 192 per horizon). Each stream has its own LayerNorms, Q/K/V, output
projection and SwiGLU FFN; one joint masked attention runs over all tokens plus the context K/V.

Mask, from token group ids and an allowed-pairs table:
- M and B read each other both ways, within the temporal order;
- temporal order: near queries (state token + first 32 actions; future horizon n+32) read near keys only;
  far queries (last 32 actions; horizon n+64) read near and far keys;
- F exchanges nothing with M or B, in either direction;
- every token reads the valid context tokens;
- padded action steps are never read as keys, and an inactive body stream (no supervised body dim) is not
  read by M.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from .config import ModelConfig

M, B, FUT = 0, 1, 2  # stream ids
NEAR, FAR = 0, 1
# allowed (query stream, key stream) pairs; the temporal rule applies on top
ALLOWED = {(M, M), (M, B), (B, M), (B, B), (FUT, FUT)}


def timestep_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    half = dim // 2
    freqs = torch.exp(-math.log(10_000.0) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    a = t.float()[:, None] * 1000.0 * freqs[None]
    return torch.cat([torch.cos(a), torch.sin(a)], dim=-1)


class SwiGLU(nn.Module):
    def __init__(self, width: int, hidden: int):
        super().__init__()
        self.w12 = nn.Linear(width, 2 * hidden)
        self.out = nn.Linear(hidden, width)

    def forward(self, x):
        a, b = self.w12(x).chunk(2, dim=-1)
        return self.out(F.silu(a) * b)


class DeepStackContext(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        n = len(cfg.taps) - 1
        self.norms = nn.ModuleList([nn.LayerNorm(cfg.hidden) for _ in range(n)])
        self.proj = nn.ModuleList([nn.Linear(cfg.hidden, cfg.hidden) for _ in range(n)])
        self.gates = nn.Parameter(torch.zeros(n, cfg.hidden))  # zero: the context starts as H^35 alone

    def forward(self, states: list[torch.Tensor]) -> list[torch.Tensor]:
        """[C_0, C_1, C_2] from [H^{l_0}, H^{l_1}, H^{l_2}, H^{35}]: block i reads entry min(i, 2)."""
        *early, last = states
        c, out = last, []
        for i, h in enumerate(early):
            c = c + self.gates[i] * self.proj[i](self.norms[i](h))
            out.append(c)
        return out or [last]


class StreamParams(nn.Module):
    """The per-stream half of one block: norms, Q/K/V, output projection and FFN."""

    def __init__(self, width: int, ffn: int):
        super().__init__()
        self.ln1, self.ln2 = nn.LayerNorm(width), nn.LayerNorm(width)
        self.qkv = nn.Linear(width, 3 * width)
        self.out = nn.Linear(width, width)
        self.ffn = SwiGLU(width, ffn)


class Block(nn.Module):
    def __init__(self, cfg: ModelConfig, streams: int):
        super().__init__()
        self.heads, self.width = cfg.heads, cfg.width
        self.streams = nn.ModuleList([StreamParams(cfg.width, cfg.ffn) for _ in range(streams)])
        self.ctx_kv = nn.Linear(cfg.hidden, 2 * cfg.width)

    def context_kv(self, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        k, v = self.ctx_kv(context).chunk(2, dim=-1)
        return self._heads(k), self._heads(v)

    def _heads(self, x):
        b, n, _ = x.shape
        return x.view(b, n, self.heads, self.width // self.heads).transpose(1, 2)

    def forward(self, xs: list[torch.Tensor], ctx_kv, mask: torch.Tensor) -> list[torch.Tensor]:
        qs, ks, vs = [], [], []
        for x, p in zip(xs, self.streams, strict=False):
            q, k, v = p.qkv(p.ln1(x)).chunk(3, dim=-1)
            qs.append(self._heads(q))
            ks.append(self._heads(k))
            vs.append(self._heads(v))
        ck, cv = ctx_kv
        q = torch.cat(qs, dim=2)
        k = torch.cat([*ks, ck], dim=2)
        v = torch.cat([*vs, cv], dim=2)
        att = F.scaled_dot_product_attention(q, k, v, attn_mask=mask[:, None])
        att = att.transpose(1, 2).reshape(q.shape[0], q.shape[2], self.width)
        out, start = [], 0
        for x, p in zip(xs, self.streams, strict=False):
            n = x.shape[1]
            h = x + p.out(att[:, start : start + n])
            out.append(h + p.ffn(p.ln2(h)))
            start += n
        return out


def joint_mask(
    groups: list[tuple[int, torch.Tensor]], key_ok: torch.Tensor, ctx_ok: torch.Tensor
) -> torch.Tensor:
    """(B, Lq, Lk + Lc) bool: True where a query may read a key. `groups` gives per stream its id and the
    temporal segment of each of its tokens (L,), `key_ok` (B, Lq) which tokens are readable as keys
    (padding, inactive streams), `ctx_ok` (B, Lc) the valid context tokens."""
    sid = torch.cat([torch.full_like(seg, s) for s, seg in groups])
    seg = torch.cat([seg for _, seg in groups])
    allowed = torch.zeros(3, 3, dtype=torch.bool, device=sid.device)
    for a, b in ALLOWED:
        allowed[a, b] = True
    pair = allowed[sid[:, None], sid[None, :]]
    temporal = seg[None, :] <= seg[:, None]  # near reads near; far reads near and far
    tok = (pair & temporal)[None] & key_ok[:, None, :]
    n = len(sid)
    self_ok = torch.eye(n, dtype=torch.bool, device=sid.device)[None].expand_as(tok)
    tok = tok | self_ok  # every token reads itself: no query row is ever empty
    return torch.cat([tok, ctx_ok[:, None, :].expand(-1, n, -1)], dim=-1)


class MMAPT(nn.Module):
    """`future=False` builds no future stream at all (inference: its queries, per-block parameters and
    decoder do not exist)."""

    def __init__(self, cfg: ModelConfig, future: bool = True):
        super().__init__()
        self.has_future = future
        self.cfg = cfg
        w, T = cfg.width, cfg.chunk
        self.dims = (cfg.manip_dims, cfg.body_dims)
        self.enc_in = nn.ModuleList([nn.Linear(d, w) for d in self.dims])
        self.enc_fuse = nn.ModuleList(
            [nn.Sequential(nn.Linear(2 * w, w), nn.SiLU(), nn.Linear(w, w)) for _ in self.dims]
        )
        self.state_enc = nn.ModuleList(
            [nn.Sequential(nn.Linear(2 * cfg.state_dims, w), nn.SiLU(), nn.Linear(w, w)) for _ in self.dims]
        )
        self.pos = nn.Parameter(torch.randn(2, T + 1, w) * 0.02)
        self.segment = nn.Parameter(torch.randn(2, 2, w) * 0.02)
        if future:
            self.future_q = nn.Parameter(torch.randn(cfg.horizons, cfg.future_queries, w) * 0.02)
        self.blocks = nn.ModuleList([Block(cfg, 3 if future else 2) for _ in range(cfg.blocks)])
        self.dec = nn.ModuleList(
            [nn.Sequential(nn.LayerNorm(w), nn.Linear(w, w), nn.SiLU(), nn.Linear(w, d)) for d in self.dims]
        )
        if future:
            self.future_dec = nn.Sequential(nn.LayerNorm(w), nn.Linear(w, cfg.teacher_dim))
        seg = torch.full((T + 1,), FAR)
        seg[: cfg.near + 1] = NEAR
        self.register_buffer("action_seg", seg, persistent=False)

    def context_kv(self, contexts: list[torch.Tensor] | torch.Tensor):
        """Per-block context K/V: computed once per observation, reused across draws and Euler steps. Block i
        projects contexts[min(i, last)] (a single tensor serves every block)."""
        cs = [contexts] if torch.is_tensor(contexts) else contexts
        return [blk.context_kv(cs[min(i, len(cs) - 1)]) for i, blk in enumerate(self.blocks)]

    def forward(
        self,
        z: torch.Tensor,  # (B, T, 80) noisy chunk in canonical layout
        t: torch.Tensor,  # (B,)
        state: torch.Tensor,  # (B, 80)
        state_mask: torch.Tensor,  # (B, 80) bool
        pad: torch.Tensor,  # (B, T) bool
        body_active: torch.Tensor,  # (B,) bool
        ctx_kv,
        ctx_ok: torch.Tensor,  # (B, Lc) bool
        future: bool = False,
        cond: torch.Tensor | None = None,  # (B, width): added to the flow-time embedding of every action
    ):
        """`cond` is for conditions that are not context tokens (the Section 3 toy's (c0, e, m)); the
        policy conditions through its context alone and passes None."""
        cfg, T = self.cfg, self.cfg.chunk
        bsz = z.shape[0]
        parts = (z[..., : cfg.manip_dims], z[..., cfg.manip_dims :])
        temb = timestep_embedding(t, cfg.width)
        if cond is not None:
            temb = temb + cond
        temb = temb[:, None].expand(bsz, T, cfg.width)
        s_in = torch.cat([state, state_mask.float()], dim=-1)
        xs = []
        for i, part in enumerate(parts):
            a = self.enc_fuse[i](torch.cat([self.enc_in[i](part), temb], dim=-1))
            tok = torch.cat([self.state_enc[i](s_in)[:, None], a], dim=1)
            xs.append(tok + self.pos[i][None] + self.segment[i][self.action_seg][None])
        groups = [(M, self.action_seg), (B, self.action_seg)]
        ok_m = torch.cat([torch.ones(bsz, 1, dtype=torch.bool, device=z.device), ~pad], dim=1)
        ok_b = ok_m & body_active[:, None]
        key_ok = [ok_m, ok_b]
        if future and not self.has_future:
            raise ValueError("this expert was built without the future stream (inference)")
        if future:
            fq = self.future_q.reshape(-1, cfg.width)[None].expand(bsz, -1, -1)
            xs.append(fq)
            fseg = (
                torch.arange(cfg.horizons, device=z.device)
                .repeat_interleave(cfg.future_queries)
                .clamp(max=FAR)
            )
            groups.append((FUT, fseg))
            key_ok.append(torch.ones(bsz, len(fseg), dtype=torch.bool, device=z.device))
        mask = joint_mask(groups, torch.cat(key_ok, dim=1), ctx_ok)
        for blk, kv in zip(self.blocks, ctx_kv, strict=True):
            xs = blk(xs, kv, mask)
        out = [self.dec[i](xs[i][:, 1:]) for i in range(2)]  # the state token is dropped
        chunk = torch.cat(out, dim=-1)
        fut = self.future_dec(xs[2]) if future else None
        return chunk, fut
