"""Statistics: mergeable accumulators (exact for count/min/max, stable mean/var), quantiles within the
sketch's stated bound, masked entries excluded, and stats.json recomputed from what was written."""

import json

import numpy as np
import ondisk
import pytest

from dataengine.contract import load_contract
from dataengine.core.layout import canonical_layout
from dataengine.dataset import stats
from dataengine.episode.canonicalize import canonicalize, profile_masks
from dataengine.episode.episode_sync import sync_episode
from dataengine.episode.sources import list_episodes, read_episode


def _data(seed=0, n=4000, d=6):
    rng = np.random.default_rng(seed)
    x = np.c_[
        rng.standard_t(2, n) * 3,  # heavy tails, both signs
        rng.normal(1e3, 1.0, n),  # large offset, small spread (naive variance would cancel)
        np.where(rng.random(n) < 0.3, 0.0, rng.exponential(1e-3, n)),  # exact zeros and tiny values
        -rng.lognormal(0, 2, n),  # negative only, wide range
        rng.integers(0, 3, n).astype(float),  # ties
        rng.normal(0, 1, n),  # masked entirely below
    ][:, :d]
    mask = rng.random((n, d)) < 0.9
    mask[:, 5] = False
    return x, mask


def test_merge_is_exact_for_counts_extremes_and_sketch():
    x, mask = _data()
    whole = stats.FeatureStats(6)
    whole.add(x, mask)
    rng = np.random.default_rng(1)
    cuts = np.sort(rng.choice(np.arange(1, len(x)), 6, replace=False))
    parts = []
    for a, b in zip(np.r_[0, cuts], np.r_[cuts, len(x)], strict=True):
        p = stats.FeatureStats(6)
        p.add(x[a:b], mask[a:b])
        parts.append(p)
    merged = stats.FeatureStats(6)
    for p in reversed(parts):  # any order
        merged.merge(p)
    np.testing.assert_array_equal(merged.count, whole.count)
    np.testing.assert_array_equal(merged.min, whole.min)
    np.testing.assert_array_equal(merged.max, whole.max)
    np.testing.assert_array_equal(merged.sketch, whole.sketch)
    for q in stats.QUANTILES.values():
        np.testing.assert_array_equal(merged.quantile(q), whole.quantile(q))
    for d in range(5):
        v = x[mask[:, d], d]
        assert merged.count[d] == len(v)
        np.testing.assert_allclose(merged.mean[d], v.mean(), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(merged.std[d], v.std(), rtol=1e-9, atol=1e-15)
    # the large-offset column keeps its small variance (Chan's update, not sum of squares)
    np.testing.assert_allclose(merged.std[1], x[mask[:, 1], 1].std(), rtol=1e-9)


def test_quantiles_within_the_stated_bound():
    x, mask = _data(seed=2, n=20000)
    acc = stats.FeatureStats(6)
    acc.add(x, mask)
    for name, q in stats.QUANTILES.items():
        got = acc.quantile(q)
        for d in range(5):
            v = np.sort(x[mask[:, d], d])
            true = v[int(np.floor(q * (len(v) - 1)))]
            bound = stats.ALPHA * abs(true) + stats.ZERO_THRESHOLD
            assert abs(got[d] - true) <= bound, (name, d, got[d], true)


def test_masked_entries_never_count():
    x, mask = _data(seed=3, n=500)
    x = x.copy()
    x[~mask] = 1e6  # garbage where masked
    x[0, 0] = np.nan  # a non-finite unmasked value is not counted either
    acc = stats.FeatureStats(6)
    acc.add(x, mask)
    s = acc.summary()
    assert acc.count[5] == 0 and s["mean"][5] == 0 and s["std"][5] == 0 and s["q99"][5] == 0
    assert max(s["max"][:5]) < 1e6
    assert acc.count[0] == mask[:, 0].sum() - 1


def _frames(ds):
    tabs = [ondisk.episode_table(ds, k) for k in range(len(ondisk.episodes(ds)))]
    out = {}
    for key, mkey in stats.FEATURES.items():
        x = np.concatenate([np.stack(t.column(key).to_numpy(zero_copy_only=False)) for t in tabs])
        m = np.concatenate([np.stack(t.column(mkey).to_numpy(zero_copy_only=False)) for t in tabs])
        out[key] = (x.astype(np.float64), m)
    return out


def test_written_stats_equal_a_recomputation_from_the_parquet(synth_dataset):
    st = json.loads((synth_dataset / "meta" / "stats.json").read_text())
    norm = json.loads((synth_dataset / "meta" / "normalization.json").read_text())
    lay = canonical_layout()
    for key, (x, m) in _frames(synth_dataset).items():
        s = st[key]
        assert s["count"] == [len(x)] == [730]
        for d in range(lay.dims):
            v = np.sort(x[m[:, d], d])
            assert s["count_per_dim"][d] == len(v)
            if not len(v):
                assert s["mean"][d] == s["min"][d] == s["max"][d] == 0
                assert not norm["features"][key]["mask"][d]
                continue
            assert s["min"][d] == v[0] and s["max"][d] == v[-1]
            np.testing.assert_allclose(s["mean"][d], v.mean(), rtol=1e-9, atol=1e-12)
            np.testing.assert_allclose(s["std"][d], v.std(), rtol=1e-6, atol=1e-12)
            for name, q in stats.QUANTILES.items():
                true = v[int(np.floor(q * (len(v) - 1)))]
                assert abs(s[name][d] - true) <= stats.ALPHA * abs(true) + stats.ZERO_THRESHOLD
        f = norm["features"][key]
        assert f["quantile"]["low"] == s["q01"] and f["quantile"]["high"] == s["q99"]
        assert f["mean_std"]["mean"] == s["mean"]
    ident = np.array(norm["identity"])
    assert ident[lay.slice("left.eef_rot6d")].all() and ident[lay.slice("left.gripper")].all()
    assert not ident[lay.slice("left.joints")].any()


def test_per_episode_stats_columns_are_each_episodes_own(synth_dataset):
    """meta/episodes carries LeRobot v3's stats/<feature>/<stat> for every episode, recomputed here from
    its rows by numpy; the engine's own readers never load them (they are most of the file)."""
    import pyarrow.parquet as pq

    from dataengine.dataset.meta import DatasetMeta

    f = pq.ParquetFile(synth_dataset / "meta/episodes/chunk-000/file-000.parquet")
    rows = f.read().to_pylist()
    assert f.metadata.num_row_groups == -(-len(rows) // stats.EPISODE_ROW_GROUP)
    data = pq.read_table(synth_dataset / "data/chunk-000/file-000.parquet")
    for r in rows:
        part = data.slice(r["dataset_from_index"], r["length"])
        for key in ("observation.state", "action_mask", "index", "source_timestamp_ns"):
            col = part.column(key).to_numpy(zero_copy_only=False)
            x = (np.stack(col) if col.dtype == object else col[:, None]).astype(np.float64)
            srt = np.sort(x, axis=0)
            assert r[f"stats/{key}/count"] == [r["length"]]
            assert r[f"stats/{key}/min"] == srt[0].tolist() and r[f"stats/{key}/max"] == srt[-1].tolist()
            np.testing.assert_allclose(r[f"stats/{key}/mean"], x.mean(0), rtol=1e-12)
            np.testing.assert_allclose(r[f"stats/{key}/std"], x.std(0), rtol=1e-9, atol=1e-12)
            assert r[f"stats/{key}/q50"] == srt[int(np.floor(0.5 * (len(x) - 1)))].tolist()
    assert not any(k.startswith("stats/") for k in DatasetMeta(synth_dataset).episode_rows[0])


def test_episode_summaries_stream_through_side_files_in_row_groups(synth_dataset, tmp_path, monkeypatch):
    """Per-episode summaries never gather per data file: they go through a side file in row groups, then
    into meta/episodes in row groups. With groups of 2 (5 episodes in one data file), the columns are the
    same values as the one-group build's, in 3 row groups, and no side file is left behind; a table of
    summaries that crosses a row group's end is split where it must be."""
    import shutil

    import pyarrow.parquet as pq

    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    episodes = ds / "meta/episodes/chunk-000/file-000.parquet"
    want = pq.read_table(episodes)
    monkeypatch.setattr(stats, "EPISODE_ROW_GROUP", 2)
    stats.compute(ds, workers=1)
    got = pq.ParquetFile(episodes)
    assert got.metadata.num_row_groups == 3 and got.metadata.num_rows == 5
    assert got.read().equals(want)
    assert not list(ds.rglob(".*.tmp-*"))
    # the writer itself, fed tables of 3 and 2 summaries: the first crosses its group of 2
    summaries = pq.read_table(episodes).select(
        ["episode_index", *[c for c in want.column_names if c.startswith("stats/")]]
    )
    w = stats.EpisodeStatsWriter(ds)
    w.push(summaries.slice(0, 3))
    w.push(summaries.slice(3))
    w.close()
    assert pq.ParquetFile(episodes).metadata.num_row_groups == 3 and pq.read_table(episodes).equals(want)
    w = stats.EpisodeStatsWriter(ds)
    with pytest.raises(stats.EngineError, match="row 1 is episode 1, but the data files hold episode 2 next"):
        w.push(summaries.take([0, 2]))
    w.abort()
    assert pq.read_table(episodes).equals(want) and not list(ds.rglob(".*.tmp-*"))


def test_stats_command_refuses_data_out_of_episode_order(synth_dataset, tmp_path):
    """Rows of two episodes swapped in their data file: no statistics are written, one line says why."""
    import shutil
    import subprocess
    import sys

    import pyarrow as pa
    import pyarrow.parquet as pq

    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    path = ds / "data/chunk-000/file-000.parquet"
    t = pq.read_table(path)
    ep = pq.read_table(ds / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    a, b = ep[0]["length"], ep[1]["length"]
    pq.write_table(pa.concat_tables([t.slice(a, b), t.slice(0, a), t.slice(a + b)]), path)
    before = (ds / "meta/episodes/chunk-000/file-000.parquet").read_bytes()
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "stats", str(ds)], capture_output=True, text=True
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "row 0 is episode 0, but the data files hold episode 1 next" in r.stderr
    assert (ds / "meta/episodes/chunk-000/file-000.parquet").read_bytes() == before
    assert not list((ds / "meta").rglob(".*.tmp-*"))


def test_stats_command_rewrites_identically(synth_dataset, tmp_path):
    import shutil
    import subprocess
    import sys

    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    before = (ds / "meta" / "stats.json").read_bytes()
    episodes = ds / "meta/episodes/chunk-000/file-000.parquet"
    columns = episodes.read_bytes()
    (ds / "meta" / "stats.json").write_text("{}")
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "stats", str(ds)], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert (ds / "meta" / "stats.json").read_bytes() == before
    assert episodes.read_bytes() == columns  # the per-episode columns too


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["ros2-mcap", "hdf5", "lerobot"])
def test_profile_masks_are_the_masks_canonicalize_sets(tmp_path, fmt):
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp_path / "s", SynthConfig(fmt=fmt, episodes=4, seed=2, defects=True))
    lc = load_contract(tmp_path / "s" / "contract.yaml", semantic=False)
    sm, am = profile_masks(lc.contract)
    seen = 0
    for ref in list_episodes(lc).refs:
        raw = read_episode(lc, ref)
        if not raw.ok:
            continue
        ce = canonicalize(lc, sync_episode(lc, raw))
        np.testing.assert_array_equal(ce.state_mask, sm)
        np.testing.assert_array_equal(ce.action_mask, am)
        seen += 1
    assert seen >= 2
