"""The Section 3 toy study: the generator's geometry, the closed-form Bayes denoiser (against the generic
Gaussian conditional mean, Monte Carlo and trained networks), the allocation readout, paired runs, and
`mmabc toy` end to end on the smoke config."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
import torch

from model import toy

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def task():
    return toy.ToyTask(0)


def test_profiles_and_bases(task):
    assert task.profiles == 6
    no_body = [e for e in range(6) if not task.mask[e, toy.DM :].any()]
    assert len(no_body) == 2
    for e in range(6):
        for s, (lo, hi, width) in enumerate(((0, toy.DM, toy.DM), (toy.DM, toy.D, toy.DB))):
            if s == 1 and e in no_body:
                assert task.a[e, s] == 0
                continue
            Q = task.basis(e, s)
            assert Q.shape == (toy.T * width, toy.RANK)
            np.testing.assert_allclose(Q.T @ Q, np.eye(toy.RANK), atol=1e-10)
            # supported on the profile's valid channels only
            off = ~task.mask[e, lo:hi]
            assert not off.any() or np.abs(Q.reshape(toy.T, width, toy.RANK)[:, off]).max() == 0
            # temporally smooth: second differences carry a small share of each column's energy (white
            # noise would carry about 6x its energy; our columns live on the 4 lowest cosines)
            cols = Q.reshape(toy.T, width, toy.RANK)
            rough = (np.diff(cols, n=2, axis=0) ** 2).sum((0, 1))
            assert rough.max() < 0.2, rough.max()


def test_panel_a_clean_spectrum_ends_at_rank_13(task):
    s = toy.spectrum(task, n=1024)
    assert s["rank_x"] == 13
    x = np.asarray(s["x"])
    assert x[12] > 1e-3 and x[13] < 1e-10
    # velocity and noise keep variation across the 928-d ambient space
    for k in ("v", "eps"):
        assert (np.asarray(s[k]) > 1e-3).sum() == toy.T * toy.DM, k


def _generic_posterior_mean(task, d, z, t):
    """E[x | z_t] by the textbook Gaussian formula with explicit covariances (one example)."""
    e = d["e"]
    lat = [task.latent_mean(d["tau"], d["m"], s) for s in (0, 1)]
    mu = task.chunks(e, *lat).reshape(-1)
    cols = []
    for s in (0, 1):
        for j in range(toy.PRIVATE):
            unit = [np.zeros((1, toy.RANK)), np.zeros((1, toy.RANK))]
            unit[s][0, toy.TAU + 1 + j] = 1
            cols.append(task.chunks(e, *unit).reshape(-1))
    A = np.stack(cols, 1)  # x = mu + A u, u ~ N(0, I_8)
    cov_z = t**2 * A @ A.T + (1 - t) ** 2 * np.eye(len(mu))
    return mu + t * A @ A.T @ np.linalg.solve(cov_z, z.reshape(-1) - t * mu)


@pytest.mark.parametrize(("e", "t"), [(0, 0.01), (1, 0.3), (3, 0.7), (4, 0.5), (5, 0.95)])
def test_bayes_denoiser_is_the_gaussian_conditional_mean(task, e, t):
    rng = np.random.default_rng(e)
    d = task.draw(1, rng, e=np.array([e]))
    z = (1 - t) * rng.normal(size=d["x"].shape) + t * d["x"]
    got = task.bayes(z, np.array([t]), d)
    want = _generic_posterior_mean(task, d, z, t).reshape(got.shape)
    valid = np.broadcast_to(d["mask"][:, None], got.shape)
    np.testing.assert_allclose(got[valid], want[valid], atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("t", [0.01, 0.2, 0.6, 0.9])
def test_bayes_risk_matches_monte_carlo_and_nothing_nearby_beats_it(task, t):
    rng = np.random.default_rng(7)
    n = 4000
    d = task.draw(n, rng, e=np.full(n, 2))
    z = (1 - t) * rng.normal(size=d["x"].shape) + t * d["x"]
    xb = task.bayes(z, np.full(n, t), d)
    mc = ((xb - d["x"]) ** 2).sum((1, 2))
    assert abs(mc.mean() - task.bayes_risk(t, 2)) < 4 * mc.std() / np.sqrt(n)
    # shrinking or inflating the posterior correction, or dropping it, is worse
    mu = task.bayes(np.zeros_like(z), np.full(n, 0.0), d)  # t = 0: the conditional mean itself
    for k in (0.0, 0.8, 1.25):
        other = mu + k * (xb - mu)
        assert ((other - d["x"]) ** 2).sum((1, 2)).mean() > mc.mean()


def test_readout_counts_coordination_errors(task):
    rng = np.random.default_rng(3)
    d = task.draw(256, rng)
    r = task.readout(d["x"], d)
    assert r["allocation"].max() < 1e-9 and np.abs(r["off_subspace"]).max() < 1e-9
    # both streams claiming the arm share of the other mode: inside the subspace, but mis-allocated
    wrong = dict(d, m=1 - d["m"])
    lat_m = task.latent_mean(d["tau"], wrong["m"], 0)
    lat_m[:, toy.TAU + 1 :] = d["u"][0]
    lat_b = task.latent_mean(d["tau"], d["m"], 1)
    lat_b[:, toy.TAU + 1 :] = d["u"][1]
    x = task.chunks(d["e"], lat_m, lat_b)
    r = task.readout(x, d)
    body = task.mask[d["e"], toy.DM :].any(1)
    # with a body the pair (alpha, alpha) is 0.15 from the nearest valid pair; without one, M alone is valid
    np.testing.assert_allclose(r["allocation"][body], 0.15, atol=1e-9)
    assert r["allocation"][~body].max() < 1e-9
    assert np.abs(r["off_subspace"]).max() < 1e-9
    noisy = task.readout(d["x"] + 0.3 * rng.normal(size=d["x"].shape), d)
    assert noisy["off_subspace"].min() > 0.01


@pytest.fixture(scope="module")
def trained(task):
    cfg = replace(toy.smoke(), updates=120, warmup=20)
    return cfg, toy.train_pair(task, cfg, seed=0)


def test_paired_runs_share_initialisation(task):
    cfg = toy.smoke()
    a = toy.train_pair(task, replace(cfg, updates=1), seed=5)
    torch.manual_seed(5)
    init = toy.ToyDenoiser(cfg, "x").state_dict()
    # one update from the same start, on the same batch, noise and t: close to the initialisation, and the
    # two heads moved differently only because their outputs differ
    for k, v in init.items():
        for head in ("x", "v"):
            assert (a[head].state_dict()[k] - v).abs().max() < 0.05
    b = toy.train_pair(task, replace(cfg, updates=1), seed=5)
    for head in ("x", "v"):
        for k, v in a[head].state_dict().items():
            assert torch.equal(v, b[head].state_dict()[k])


def test_bayes_denoiser_beats_trained_networks(task, trained):
    cfg, nets = trained
    rng = np.random.default_rng(99)
    held = task.draw(512, rng)
    for t in (0.01, 0.1, 0.5, 0.9):
        z = (1 - t) * rng.normal(size=held["x"].shape) + t * held["x"]
        tt = np.full(len(z), t)
        bayes = toy.masked_mse(task.bayes(z, tt, held), held["x"], held["mask"])
        for head, net in nets.items():
            got = toy.masked_mse(toy.estimate(net, z, tt, held), held["x"], held["mask"])
            assert bayes < got, (t, head, bayes, got)


def test_v_head_converts_through_d(task, trained):
    """The v-head's endpoint estimate is z_t + d(t) g: at t = 0.5 its raw head output is (x_hat - z) / 0.5."""
    cfg, nets = trained
    b = toy.tensors(task.draw(4, np.random.default_rng(0)))
    z = torch.randn(b["x"].shape)
    t = torch.full((4,), 0.5)
    with torch.no_grad():
        x_hat = nets["v"](z, t, b["c0"], b["e"], b["m"], b["mask"])
        nets["v"].pred = "x"
        try:
            g = nets["v"](z, t, b["c0"], b["e"], b["m"], b["mask"])
        finally:
            nets["v"].pred = "v"
    torch.testing.assert_close(x_hat, (z * b["mask"] + 0.5 * g) * b["mask"])


def test_summary_directions_follow_the_numbers():
    def run(x_var, v_var, x_exc, v_exc, x_alloc, v_alloc):
        return {
            "variance": {str(t): {"x": x_var, "v": v_var, "bayes": 0.0} for t in toy.T_VARIANCE},
            "excess": {str(t): {"x": x_exc, "v": v_exc} for t in toy.T_EXCESS},
            "sampling": {
                str(n): {
                    "x": {"allocation": x_alloc, "off_subspace": 0.1},
                    "v": {"allocation": v_alloc, "off_subspace": 0.2},
                }
                for n in toy.EULER_STEPS
            },
        }

    s = toy.summarise([run(0.1, 0.5, 0.2, 0.4, 0.01, 0.02), run(0.2, 0.4, 0.3, 0.2, 0.03, 0.02)])
    d = s["directions"]
    assert d["b: x below v at every t"] and d["b: seeds with x below v at every t"] == 2
    assert d["c: seeds with ratio above 1 at t=0.01"] == 1
    np.testing.assert_allclose(s["excess_ratio"]["0.01"]["mean"], (2 + 2 / 3) / 2)
    assert not d["d: x below v in allocation error at 5 steps"]  # 0.02 vs 0.02
    assert d["d: seeds with x below v at 5 steps"] == 1


@pytest.mark.slow
def test_mmabc_toy_smoke_writes_every_panel(tmp_path):
    out = tmp_path / "toy"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "model.cli",
            "toy",
            "--config",
            "smoke",
            "--seeds",
            "2",
            "--jobs",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "(a) clean spectrum rank 13" in r.stdout and "direction" in r.stdout
    for p in "abcd":
        assert (out / f"panel_{p}.png").stat().st_size > 5000
        data = json.loads((out / f"panel_{p}.json").read_text())
        assert data
    full = json.loads((out / "toy.json").read_text())
    assert len(full["runs"]) == 2 and full["config"]["seeds"] == 2
    assert set(full["summary"]["variance"]) == {str(t) for t in toy.T_VARIANCE}


@pytest.mark.slow
def test_mmabc_toy_refuses_an_unknown_config(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "model.cli", "toy", "--config", "huge", "--out", str(tmp_path / "t")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "--config 'huge'" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "t").exists()
    r = subprocess.run(
        [sys.executable, "-m", "model.cli", "toy", "--loss-weighting", "cubic", "--out", str(tmp_path / "t")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "--loss-weighting 'cubic'" in r.stderr
    assert not (tmp_path / "t").exists()
