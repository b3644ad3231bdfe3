"""MM-ABC invariants on the tiny config: exact last Euler step, cached context K/V, zero gates, stream
isolation, temporal masking, masked entries, inactive body stream, and the paper config's size."""

import pytest
import torch

from model.config import paper, tiny
from model.mmapt import FAR, FUT, MMAPT, NEAR, B, M, joint_mask
from model.policy import MMABC

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def setup(synth_dataset):
    from dataengine.readers.loader import EpisodeDataset, collate

    cfg = tiny()
    torch.manual_seed(0)
    m = MMABC(cfg).eval()
    ds = EpisodeDataset(synth_dataset, image_size=cfg.image_size)
    batch = collate([ds[i] for i in (0, 150, 400, len(ds) - 10)])
    return cfg, m, batch


def _gen(seed=0):
    return torch.Generator().manual_seed(seed)


def test_last_euler_step_returns_x_hat_exactly(setup):
    cfg, m, b = setup
    ctx, ok = m.encode_batch(b)
    kv = m.expert.context_kv(ctx)
    g = _gen(3)
    z = torch.randn(b["action_mask"].shape, generator=g)
    steps = cfg.euler_steps
    for i in range(steps - 1):
        t = torch.full((len(z),), i / steps)
        x_hat, _ = m.denoise(z, t, b, kv, ok)
        z = z + (1.0 / steps) * (x_hat - z) / m.d(t)[:, None, None]
    last, _ = m.denoise(z, torch.full((len(z),), (steps - 1) / steps), b, kv, ok)
    out = m.sample(b, generator=_gen(3))
    assert torch.equal(out, last)


def test_cached_context_kv_equals_recomputing(setup):
    cfg, m, b = setup
    ctx, ok = m.encode_batch(b)
    cached = m.sample(b, generator=_gen(1), kv=(m.expert.context_kv(ctx), ok))
    fresh = m.sample(b, generator=_gen(1))
    assert torch.equal(cached, fresh)


def test_zero_gates_make_early_layers_irrelevant(setup):
    cfg, m, b = setup
    hs = [torch.randn(2, 7, cfg.hidden) for _ in cfg.taps]
    other = [h + torch.randn_like(h) for h in hs[:-1]] + [hs[-1]]
    assert all(torch.equal(a, b) for a, b in zip(m.context(hs), m.context(other), strict=True))
    with torch.no_grad():
        m.context.gates.fill_(0.1)
    try:
        assert not torch.allclose(m.context(hs)[-1], m.context(other)[-1])
    finally:
        with torch.no_grad():
            m.context.gates.zero_()


def test_block_i_reads_context_i_and_later_blocks_c2():
    """eq. deepstack: C_i feeds block i for i = 0, 1, 2; later blocks retain C_2."""
    from model.config import ModelConfig
    from model.mmapt import DeepStackContext

    cfg = ModelConfig.from_dict({**tiny().to_dict(), "taps": [0, 1, 2, 3], "blocks": 4})
    torch.manual_seed(0)
    ctx, expert = DeepStackContext(cfg), MMAPT(cfg, future=False)
    with torch.no_grad():
        ctx.gates.fill_(0.5)
    hs = [torch.randn(1, 5, cfg.hidden) for _ in cfg.taps]

    def keys(states):
        return [k for k, _ in expert.context_kv(ctx(states))]

    base = keys(hs)
    for i in range(3):  # perturb H^{l_i}: blocks before i are untouched, block i and every later one change
        other = list(hs)
        other[i] = hs[i] + 1.0
        changed = [not torch.equal(a, b) for a, b in zip(base, keys(other), strict=True)]
        assert changed == [j >= i for j in range(4)], (i, changed)
    cs = ctx(hs)
    torch.testing.assert_close(cs[0], hs[3] + 0.5 * ctx.proj[0](ctx.norms[0](hs[0])))
    torch.testing.assert_close(cs[2], cs[1] + 0.5 * ctx.proj[2](ctx.norms[2](hs[2])))


def test_inference_expert_has_no_future_stream(setup):
    cfg, m, _ = setup
    inf = MMABC(cfg, with_future=False)
    names = [n for n, _ in inf.named_parameters()]
    assert inf.teacher is None and not any(
        n.startswith("expert.future_") or ".streams.2." in n for n in names
    )
    full = sum(p.numel() for n, p in m.named_parameters() if not n.startswith("teacher."))
    assert sum(p.numel() for p in inf.parameters()) < full


def test_future_loss_ignores_invalid_teacher_vectors(setup):
    cfg, m, b = setup
    bsz, v, r = b["future_mask"].shape
    pred = torch.randn(bsz, r * cfg.future_queries, cfg.teacher_dim)
    clean = m.future_loss(pred, b)
    assert torch.isfinite(clean)
    real = m.teacher

    class Broken(torch.nn.Module):  # one cell's vector is NaN and another's inf: q masks both
        def forward(self, images):
            f = real(images)
            f[0, 0, 0], f[1, 3, 5] = float("nan"), float("inf")
            return f

    try:
        m.teacher = Broken()
        loss = m.future_loss(pred, b)
    finally:
        m.teacher = real
    assert torch.isfinite(loss) and abs(float(loss) - float(clean)) < 0.05


def test_sampling_with_many_steps_takes_the_last_euler_step(setup):
    """Past 1/steps < d_min the last step no longer lands on x_hat: the sampler must take it."""
    cfg, m, b = setup
    steps = 25  # d(1 - 1/25) = 0.05 > 1/25
    ctx, ok = m.encode_batch(b)
    kv = m.expert.context_kv(ctx)
    g = _gen(5)
    z = torch.randn(b["action_mask"].shape, generator=g)
    with torch.no_grad():
        for i in range(steps):
            t = torch.full((len(z),), i / steps)
            x_hat, _ = m.denoise(z, t, b, kv, ok)
            z = z + (1.0 / steps) * (x_hat - z) / m.d(t)[:, None, None]
    torch.testing.assert_close(m.sample(b, steps=steps, generator=_gen(5)), z)
    assert not torch.allclose(z, x_hat)


def _expert_inputs(cfg, bsz=2, body=True):
    T, D = cfg.chunk, cfg.state_dims
    z = torch.randn(bsz, T, D, requires_grad=True)
    kw = dict(
        t=torch.rand(bsz),
        state=torch.randn(bsz, D),
        state_mask=torch.ones(bsz, D, dtype=torch.bool),
        pad=torch.zeros(bsz, T, dtype=torch.bool),
        body_active=torch.full((bsz,), body),
    )
    ctx = torch.randn(bsz, 9, cfg.hidden, requires_grad=True)
    return z, kw, ctx


def test_no_gradient_path_between_future_and_actions():
    cfg = tiny()
    torch.manual_seed(0)
    e = MMAPT(cfg)
    z, kw, ctx = _expert_inputs(cfg)
    chunk, fut = e(z, ctx_kv=e.context_kv(ctx), ctx_ok=torch.ones(2, 9, dtype=torch.bool), future=True, **kw)
    g = torch.autograd.grad(chunk.sum(), e.future_q, retain_graph=True, allow_unused=True)[0]
    assert g is None or torch.count_nonzero(g) == 0  # the future queries do not reach the action outputs
    g = torch.autograd.grad(fut.sum(), z, retain_graph=True, allow_unused=True)[0]
    assert g is None or torch.count_nonzero(g) == 0  # the noisy actions do not reach the future outputs
    g = torch.autograd.grad(fut.sum(), ctx, retain_graph=True)[0]
    assert torch.count_nonzero(g) > 0  # both read the shared context


def test_near_outputs_ignore_far_tokens():
    cfg = tiny()
    torch.manual_seed(0)
    e = MMAPT(cfg).eval()
    z, kw, ctx = _expert_inputs(cfg)
    kv, ok = e.context_kv(ctx), torch.ones(2, 9, dtype=torch.bool)
    a, _ = e(z.detach(), ctx_kv=kv, ctx_ok=ok, **kw)
    z2 = z.detach().clone()
    z2[:, cfg.near :] += torch.randn_like(z2[:, cfg.near :]) * 5
    b, _ = e(z2, ctx_kv=kv, ctx_ok=ok, **kw)
    torch.testing.assert_close(a[:, : cfg.near], b[:, : cfg.near], rtol=0, atol=1e-6)
    assert not torch.allclose(a[:, cfg.near :], b[:, cfg.near :])


def test_masked_and_padded_entries_do_not_change_the_loss(setup):
    cfg, m, b = setup
    ref = m.loss(b, _gen(5))["loss"]
    bad = dict(b)
    noise = torch.randn(b["actions"].shape) * 10
    bad["actions"] = torch.where(b["action_mask"], b["actions"], noise)
    assert torch.equal(m.loss(bad, _gen(5))["loss"], ref)
    assert b["action_is_pad"].any()  # the last sample runs past its episode end


def test_inactive_body_stream_is_masked():
    seg = torch.tensor([NEAR, NEAR, FAR])
    groups = [(M, seg), (B, seg), (FUT, torch.tensor([NEAR, FAR]))]
    key_ok = torch.ones(1, 8, dtype=torch.bool)
    key_ok[0, 3:6] = False  # the body stream is inactive
    mk = joint_mask(groups, key_ok, torch.ones(1, 2, dtype=torch.bool))[0]
    assert not mk[0:3, 3:6].any()  # M never reads the inactive B
    assert mk[0:3, 0:3].tril().diagonal().all()
    assert not mk[0:6, 6:8].any() and not mk[6:8, 0:6].any()  # future <-> actions: nothing either way
    assert mk[6, 7] == False and mk[7, 6]  # noqa: E712  horizon n+32 never reads n+64
    assert mk[:, 8:].all()  # every token reads the valid context
    cfg = tiny()
    e = MMAPT(cfg).eval()
    z, kw, ctx = _expert_inputs(cfg, body=False)
    kv, ok = e.context_kv(ctx), torch.ones(2, 9, dtype=torch.bool)
    a, _ = e(z.detach(), ctx_kv=kv, ctx_ok=ok, **kw)
    z2 = z.detach().clone()
    z2[..., cfg.manip_dims :] += 3.0
    kw2 = dict(kw, state=kw["state"])
    b2, _ = e(z2, ctx_kv=kv, ctx_ok=ok, **kw2)
    torch.testing.assert_close(a[..., : cfg.manip_dims], b2[..., : cfg.manip_dims], rtol=0, atol=1e-6)


def test_paper_config_parameter_count():
    cfg = paper()
    with torch.device("meta"):
        expert = MMAPT(cfg)
    n_expert = sum(p.numel() for p in expert.parameters())
    from model.backbone import build_backbone

    n_backbone = sum(p.numel() for p in build_backbone(cfg, "meta").parameters())
    print(
        f"paper(): backbone {n_backbone / 1e9:.3f} B, MM-APT (with the future stream) {n_expert / 1e6:.1f} M"
    )
    assert 4.0e9 < n_backbone < 5.0e9  # Qwen3-VL-4B
    assert n_expert == expert_params_by_hand(cfg)
    with torch.device("meta"):
        n_inference = sum(p.numel() for p in MMAPT(cfg, future=False).parameters())
    assert n_inference == expert_params_by_hand(cfg, future=False)


def expert_params_by_hand(c, future: bool = True) -> int:
    w, f, h, T = c.width, c.ffn, c.hidden, c.chunk
    lin = lambda i, o: i * o + o  # noqa: E731
    stream = 2 * (2 * w) + lin(w, 3 * w) + lin(w, w) + lin(w, 2 * f) + lin(f, w)
    block = (3 if future else 2) * stream + lin(h, 2 * w)
    enc = sum(lin(d, w) + lin(2 * w, w) + lin(w, w) for d in (c.manip_dims, c.body_dims))
    state = 2 * (lin(2 * c.state_dims, w) + lin(w, w))
    embed = 2 * (T + 1) * w + 2 * 2 * w + (c.horizons * c.future_queries * w if future else 0)
    dec = sum(2 * w + lin(w, w) + lin(w, d) for d in (c.manip_dims, c.body_dims))
    dec += 2 * w + lin(w, c.teacher_dim) if future else 0
    return c.blocks * block + enc + state + embed + dec
