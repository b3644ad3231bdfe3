"""The training loader: chunks equal the parquet rows, padding and q at episode ends, frame content, mixture
frequencies (chi-square), disjoint deterministic streams, masks and exact denormalisation."""

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from scipy.stats import chisquare

from dataengine.core.layout import canonical_layout
from dataengine.readers.loader import (
    CHUNK,
    SPLIT,
    VIEWS,
    EpisodeDataset,
    MixtureIterableDataset,
    Normalizer,
    collate,
    make_dataloader,
)
from dataengine.synth.pattern import decode_frame

LAY = canonical_layout()


@pytest.fixture(scope="module")
def ds(synth_dataset):
    return EpisodeDataset(synth_dataset, image_size=96)


def _rows(ep):
    t = pq.read_table(ep.data).slice(ep.data_row, ep.length)
    assert set(t.column("episode_index").to_pylist()) == {ep.index}
    return (
        np.stack(t.column("observation.state").to_numpy(zero_copy_only=False)).astype(np.float64),
        np.stack(t.column("action").to_numpy(zero_copy_only=False)).astype(np.float64),
    )


def test_chunk_equals_the_parquet_rows_denormalised(ds):
    p = ds.profiles[0]
    for i in (0, 17, 200, len(ds) - 70):
        pi, ei, n = ds.locate(i)
        s = ds[i]
        st, ac = _rows(p.episodes[ei])
        m = s["action_mask"]
        back = p.action_norm.denormalize(s["actions"].astype(np.float64), m)
        steps = n + np.arange(CHUNK)
        ok = ~s["action_is_pad"]
        np.testing.assert_allclose(back[ok][:, m[0]], ac[steps[ok]][:, m[0]], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(
            p.state_norm.denormalize(s["state"].astype(np.float64), s["state_mask"])[s["state_mask"]],
            st[n][s["state_mask"]],
            rtol=1e-5,
            atol=1e-6,
        )
        assert s["n"] == n and s["episode_uid"] and s["task"]


def test_padding_and_future_availability_at_the_episode_end(ds):
    p = ds.profiles[0]
    ep = p.episodes[0]
    L = ep.length
    start = int(ds.offsets[0])
    last = ds[start + L - 1]
    assert not last["action_is_pad"][0] and last["action_is_pad"][1:].all()
    assert not last["action_mask"][1:].any() and (last["actions"][1:] == 0).all()
    assert not last["future_mask"].any() and (last["future_images"] == 0).all()
    assert last["image_mask"].all()
    mid = ds[start + L - 40]  # n + 32 exists, n + 64 does not: never clamped to the last frame
    assert mid["future_mask"][:, 0].all() and not mid["future_mask"][:, 1].any()
    assert mid["action_is_pad"].sum() == CHUNK - 40
    first = ds[start]
    assert first["future_mask"].all() and not first["action_is_pad"].any()


def test_frames_show_the_requested_step(ds, synth_dataset):
    """Synthetic frames code the camera frame index; truth.json says which camera frame each source step
    shows, and the manifest maps dataset rows to source steps."""
    truth = json.loads((synth_dataset.parent / "src" / "truth.json").read_text())
    rows = pq.read_table(synth_dataset / "meta" / "manifest.parquet").to_pylist()
    by_index = {r["episode_index"]: r for r in rows if r["status"] == "retained"}
    p = ds.profiles[0]
    checked = 0
    for i in (0, 50, 333, 600, len(ds) - 1):
        pi, ei, n = ds.locate(i)
        s = ds[i]
        r = by_index[p.episodes[ei].index]
        t = next(e for e in truth["episodes"] if f"episode_{e['index']:03d}" == r["episode_key"])
        for v, view in enumerate(VIEWS):
            expect = t["camera_frame"][view][r["retained_start"] + n]
            assert decode_frame(s["images"][v].transpose(1, 2, 0)) == expect, (i, view)
            for j, f in enumerate((32, 64)):
                if s["future_mask"][v, j]:
                    fut = t["camera_frame"][view][r["retained_start"] + n + f]
                    assert decode_frame(s["future_images"][v, j].transpose(1, 2, 0)) == fut
                    checked += 1
    assert checked >= 6


def test_masked_dims_are_zero_and_denormalize_is_the_exact_inverse(ds, synth_dataset):
    s = ds[5]
    assert (s["state"][~s["state_mask"]] == 0).all()
    assert (s["actions"][~s["action_mask"]] == 0).all()
    norm = json.loads((synth_dataset / "meta" / "normalization.json").read_text())
    rng = np.random.default_rng(0)
    for mode in ("quantile", "mean_std"):
        for feat in ("observation.state", "action"):
            nz = Normalizer(norm, feat, mode)
            x = rng.normal(0, 3, (100, LAY.dims))
            y = nz.normalize(x)
            assert (y[:, ~nz.mask] == 0).all()
            np.testing.assert_allclose(nz.denormalize(y)[:, nz.mask], x[:, nz.mask], rtol=1e-12, atol=1e-12)
    f = norm["features"]["action"]
    nz = Normalizer(norm, "action", "quantile")
    d = int(np.flatnonzero(nz.mask & ~np.asarray(norm["identity"]))[0])
    lo, hi = f["quantile"]["low"][d], f["quantile"]["high"][d]
    v = np.zeros((2, LAY.dims))
    v[:, d] = [lo, hi]
    np.testing.assert_allclose(nz.normalize(v)[:, d], [-1, 1])
    assert SPLIT["manipulation"].stop == 58 and SPLIT["body"].stop - SPLIT["body"].start == 22


def _mixture(synth_dataset, tmp_path, probs):
    m = {"alpha": 0.4, "cap": 1.0, "profiles": []}
    for k, pr in enumerate(probs):
        m["profiles"].append({"profile": f"p{k}", "dataset": str(synth_dataset), "probability": pr})
    path = tmp_path / "mixture.json"
    path.write_text(json.dumps(m))
    return path


def test_profile_and_episode_frequencies_follow_the_mixture(synth_dataset, tmp_path):
    probs = [0.5, 0.3, 0.15, 0.05]
    mds = MixtureIterableDataset(_mixture(synth_dataset, tmp_path, probs), seed=7, limit=20_000)
    draws = np.array(list(mds.draws(0, 1)))
    counts = np.bincount(draws[:, 0], minlength=4)
    assert chisquare(counts, np.array(probs) * len(draws)).pvalue > 0.01
    lengths = np.array([e.length for e in mds.profiles[0].episodes], dtype=float)
    sel = draws[draws[:, 0] == 0]
    ep_counts = np.bincount(sel[:, 1], minlength=len(lengths))
    assert chisquare(ep_counts, lengths / lengths.sum() * len(sel)).pvalue > 0.01
    ns = sel[sel[:, 1] == 0][:, 2]
    assert ns.min() >= 0 and ns.max() < lengths[0]


def test_streams_are_disjoint_deterministic_and_together_the_single_stream(synth_dataset, tmp_path):
    path = _mixture(synth_dataset, tmp_path, [0.6, 0.4])
    single = list(MixtureIterableDataset(path, seed=3, limit=400).draws(0, 1))
    S = 4  # world size 2 x 2 workers
    streams = [list(MixtureIterableDataset(path, seed=3, limit=100).draws(s, S)) for s in range(S)]
    for s in range(S):
        assert streams[s] == single[s::S]  # each stream: its own positions of the global sequence
        assert streams[s] == list(MixtureIterableDataset(path, seed=3, limit=100).draws(s, S))
    other = list(MixtureIterableDataset(path, seed=3, epoch=1, limit=400).draws(0, 1))
    assert other != single


def test_dataloader_with_workers_and_ranks(synth_dataset, tmp_path):
    path = _mixture(synth_dataset, tmp_path, [0.6, 0.4])
    seen = []
    for rank in (0, 1):
        dl = make_dataloader(
            path, batch_size=4, num_workers=2, seed=1, rank=rank, world_size=2, image_size=64, limit=4
        )
        for b in dl:
            assert b["images"].shape == (4, 3, 3, 64, 64) and str(b["images"].dtype) == "torch.uint8"
            assert b["actions"].shape == (4, CHUNK, 80) and str(b["actions"].dtype) == "torch.float32"
            assert b["future_images"].shape == (4, 3, 2, 3, 64, 64) and b["future_mask"].shape == (4, 3, 2)
            assert b["action_mask"].dtype.is_floating_point is False and len(b["episode_uid"]) == 4
            seen += list(zip(b["profile_id"].tolist(), b["episode_uid"], b["n"].tolist(), strict=True))
    assert len(seen) == 16  # 2 ranks x 2 workers x 4 samples
    mds = MixtureIterableDataset(path, seed=1, limit=16)
    expect = []
    for pi, ei, n in mds.draws(0, 1):
        expect.append((pi, mds.profiles[pi].episodes[ei].uid, n))
    assert sorted(seen) == sorted(expect)


def test_collate_keeps_strings_as_lists(ds):
    b = collate([ds[0], ds[1]])
    assert b["state"].shape == (2, 80) and b["task"] == [ds[0]["task"], ds[1]["task"]]


@pytest.mark.slow
def test_sample_command_draws_a_grid(synth_dataset, tmp_path):
    pytest.importorskip("matplotlib")  # the [report] extra draws the grid
    import subprocess
    import sys

    import cv2

    out = tmp_path / "samples.png"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "dataengine.cli",
            "sample",
            str(synth_dataset),
            "--n",
            "2",
            "--save",
            str(out),
            "--image-size",
            "64",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    img = cv2.imread(str(out))
    assert img is not None and img.shape[1] > 1000 and img.std() > 20
