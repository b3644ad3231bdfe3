"""`dataengine-validate` on LeRobot datasets this engine did not write (v2.0, v2.1, v3.0).

The real fixtures' findings are asserted exactly, as read from the files themselves (see SOURCES.md):
- SO-101 v3: the state and the action never change, while the stored std is not 0;
- Reachy2 v3: total_frames and splits describe 50 episodes, 3 are there, and the video file is absent;
- the G1 v2.1 subset: 2 of the 100 episodes its metadata lists.
Clean copies of each version, built from those real episodes with their metadata recomputed here by numpy,
validate with no failure; each planted defect is caught by the check aimed at it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import foreign_lerobot as foreign
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from validator.core import validate

G1 = "lerobot/unitree_g1_inspire_v21_subset"
SKIPPED_FOREIGN = {"manifest.sha256", "contract.slots", "rot.orthonormal", "values.masked_zero", "time.gap"}


def _run(root: Path):
    return validate([root], workers=1)


def _failed(rep) -> dict[str, int]:
    return {c: t.failed for c, t in rep.tallies.items() if t.failed}


def _lines(rep, check: str) -> list[str]:
    return [f.line() for f in rep.failures if f.check == check]


# --- the real fixtures, as they are ---


@pytest.mark.slow
def test_so101_state_never_changes_and_its_stored_std_is_not_zero(shared_data):
    rep = _run(shared_data / "lerobot/so101_v30")
    assert _failed(rep) == {"values.state_frozen": 6, "stats.match": 14}
    assert [f.episode for f in rep.failures if f.check == "values.state_frozen"] == [0, 1, 2, 3, 4, 5]
    assert "all 6 channels identical on all 383 frames" in _lines(rep, "values.state_frozen")[0]
    # every stats.match failure is a std: the data are constant, the stored spread is not
    assert all(".std" in f.where or "/std" in f.where for f in rep.failures if f.check == "stats.match")
    assert any("meta/stats.json observation.state.std[1]" in x for x in _lines(rep, "stats.match"))
    assert rep.tallies["values.constant"].warned == 6  # the action: 6 of 6 channels, in every episode
    for check in ("video.frames", "video.pts", "video.seek", "video.black", "video.span", "time.sync"):
        assert rep.tallies[check].checked and not rep.tallies[check].failed, check
    for check in SKIPPED_FOREIGN:
        assert rep.tallies[check].checked == 0 and rep.tallies[check].skipped, check
    assert any("LeRobot v3.0 dataset not written by this engine" in n for n in rep.notes)


def test_reachy2_counts_disagree_and_its_video_is_missing(shared_data):
    rep = _run(shared_data / "lerobot/reachy2_apple_storage_v30")
    assert _failed(rep) == {"schema.counts": 2, "video.open": 1}
    counts = _lines(rep, "schema.counts")
    assert any("total_frames: expected 899" in x and "got 14983" in x for x in counts)
    assert any("splits.train: expected a:b within the 3 episodes, got 0:50" in x for x in counts)
    assert "videos/observation.image/chunk-000/file-000.mp4" in _lines(rep, "video.open")[0]
    assert "missing for episodes 0..2" in _lines(rep, "video.open")[0]
    assert rep.tallies["stats.match"].checked > 20  # per-episode and stats.json: they match
    assert rep.tallies["video.frames"].skipped == "no video file to decode (see video.open)"
    # the action channel 7 never moves in any episode: a warning, a failure only under --strict
    assert [f.where.split()[-1] for f in rep.warnings] == ["action[7]"] * 3


def test_g1_subset_is_two_of_a_hundred_episodes(shared_data):
    rep = _run(shared_data / G1)
    assert _failed(rep) == {"schema.parquet": 1, "video.open": 1}
    (line,) = _lines(rep, "schema.parquet")
    assert "100 episodes" in line and "none for episodes 0..28, 31..99" in line
    assert "episode_000000.parquet is missing" in line
    assert "missing for episodes 0..28, 31..99" in _lines(rep, "video.open")[0]
    assert rep.episodes_checked == 2  # 29 and 30, fully: their index starts at 10640, their stats match
    assert rep.tallies["stats.match"].checked >= 16 and rep.tallies["schema.index"].checked == 2
    assert rep.tallies["video.frames"].checked == 2 and not rep.warnings


# --- clean copies of each version, from real episodes ---


def _write_rows(path: Path, t: pa.Table) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(t, path)


def _set(t: pa.Table, name: str, values) -> pa.Table:
    i = t.column_names.index(name)
    return t.set_column(i, name, pa.array(values, type=t.schema.field(name).type))


def _numeric_stats(t: pa.Table, features: dict) -> dict:
    """LeRobot's per-episode statistics, by numpy, of every non-video feature."""
    out = {}
    for key, f in features.items():
        if f["dtype"] == "video":
            continue
        col = t.column(key).combine_chunks()
        while pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
            col = col.flatten()
        v = col.to_numpy(zero_copy_only=False).astype(np.float64).reshape(t.num_rows, -1)
        out[key] = {
            "min": v.min(0).tolist(),
            "max": v.max(0).tolist(),
            "mean": v.mean(0).tolist(),
            "std": v.std(0).tolist(),
            "count": [t.num_rows],
        }
    return out


def _g1_v2(shared: Path, out: Path, version: str) -> Path:
    """The G1 subset's two episodes as a complete v2.0 or v2.1 dataset of episodes 0 and 1."""
    src = shared / G1
    info = json.loads((src / "meta/info.json").read_text())
    tables, eps, ep_stats = [], [], []
    start = 0
    for new, old in enumerate((29, 30)):
        t = pq.read_table(src / f"data/chunk-000/episode_{old:06d}.parquet")
        t = _set(t, "episode_index", [new] * t.num_rows)
        t = _set(t, "index", list(range(start, start + t.num_rows)))
        start += t.num_rows
        _write_rows(out / f"data/chunk-000/episode_{new:06d}.parquet", t)
        video = out / f"videos/chunk-000/observation.images.cam_high/episode_{new:06d}.mp4"
        video.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src / f"videos/chunk-000/observation.images.cam_high/episode_{old:06d}.mp4", video)
        tables.append(t)
        eps.append(
            {"episode_index": new, "tasks": ["Pick up the yellow bottle on the table."], "length": t.num_rows}
        )
        ep_stats.append({"episode_index": new, "stats": _numeric_stats(t, info["features"])})
    info.update(
        codebase_version=version,
        total_episodes=2,
        total_frames=start,
        total_videos=2,
        splits={"train": "0:2"},
    )
    (out / "meta").mkdir(parents=True, exist_ok=True)
    (out / "meta/info.json").write_text(json.dumps(info, indent=2))
    (out / "meta/episodes.jsonl").write_text("".join(json.dumps(e) + "\n" for e in eps))
    shutil.copy(src / "meta/tasks.jsonl", out / "meta/tasks.jsonl")
    if version == "v2.1":
        (out / "meta/episodes_stats.jsonl").write_text("".join(json.dumps(e) + "\n" for e in ep_stats))
    else:
        (out / "meta/stats.json").write_text(
            json.dumps(_numeric_stats(pa.concat_tables(tables), info["features"]))
        )
    return out


def _reachy2_v3(shared: Path, out: Path) -> Path:
    """Reachy2 with its counts corrected and its absent video feature dropped: a consistent v3.0 dataset."""
    src = shared / "lerobot/reachy2_apple_storage_v30"
    shutil.copytree(src, out)
    info = json.loads((out / "meta/info.json").read_text())
    info["features"].pop("observation.image")
    info.update(total_frames=899, splits={"train": "0:3"})
    (out / "meta/info.json").write_text(json.dumps(info, indent=2))
    p = out / "meta/episodes/chunk-000/file-000.parquet"
    t = pq.read_table(p)
    pq.write_table(t.select([c for c in t.column_names if "observation.image" not in c]), p)
    stats = json.loads((out / "meta/stats.json").read_text())
    stats.pop("observation.image")
    (out / "meta/stats.json").write_text(json.dumps(stats))
    return out


@pytest.fixture(scope="module")
def clean(shared_data, tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("clean_lerobot")
    return {
        "v2.0": _g1_v2(shared_data, base / "g1_v20", "v2.0"),
        "v2.1": _g1_v2(shared_data, base / "g1_v21", "v2.1"),
        "v3.0": _reachy2_v3(shared_data, base / "reachy2_v30"),
    }


@pytest.mark.parametrize("version", ["v2.0", "v2.1", "v3.0"])
def test_clean_copy_of_each_version_is_valid(clean, version):
    rep = _run(clean[version])
    assert rep.ok, [f.line() for f in rep.failures]
    assert rep.episodes_checked == (2 if version != "v3.0" else 3)
    assert rep.tallies["stats.match"].checked >= 7 and rep.tallies["schema.index"].checked
    if version != "v3.0":  # the G1 camera: decoded, counted and seeked
        assert rep.tallies["video.frames"].checked == 2 and rep.tallies["video.seek"].checked >= 2


def test_our_own_dataset_without_its_sidecars_is_a_valid_lerobot_dataset(synth_dataset, tmp_path):
    """Both halves of the validator agree on what this engine writes: stripped of canonical.json, the
    contract and the manifest, it passes LeRobot's rules (per-episode stats columns and the pooled
    quantiles of stats.json included)."""
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    for rel in ("meta/canonical.json", "meta/contract.yaml", "meta/manifest.parquet"):
        (ds / rel).unlink()
    rep = _run(ds)
    assert rep.ok, [f.line() for f in rep.failures]
    assert rep.tallies["stats.match"].checked > 5 * 10 and rep.tallies["video.frames"].checked
    assert all(f.check == "values.constant" for f in rep.warnings)  # the masked (padding) slots


# --- planted defects: (name, versions, edit, the check that must catch it) ---


def _rows(ds: Path, version: str, episode: int = 0) -> Path:
    return ds / (
        f"data/chunk-000/episode_{episode:06d}.parquet"
        if version != "v3.0"
        else "data/chunk-000/file-000.parquet"
    )


def _edit_column(ds, version, name, fn, episode=0):
    p = _rows(ds, version, episode)
    t = pq.read_table(p)
    col = t.column(name).combine_chunks()
    if pa.types.is_list(col.type) or pa.types.is_fixed_size_list(col.type):
        v = np.stack(col.to_numpy(zero_copy_only=False)).astype(np.float32)
        fn(v)
        arr = pa.array(list(v), type=col.type)
    else:
        v = col.to_numpy(zero_copy_only=False).copy()
        fn(v)
        arr = pa.array(v, type=col.type)
    pq.write_table(t.set_column(t.column_names.index(name), name, arr), p)


def _edit_json(ds, rel, fn):
    p = ds / rel
    d = json.loads(p.read_text())
    fn(d)
    p.write_text(json.dumps(d))


def _frozen(v):  # 3.3 s at 30 fps: past the engine's frozen_max_s of 2 s, while the action goes on
    v[60:160] = v[60]


def _spike(v):
    v[80, 9] += 1.5


def _jitter(v):
    v[10:] += 0.01


def _duplicate_episode(ds, version):  # Reachy2 episodes 1 and 2 both have 300 frames
    p = _rows(ds, version)
    t = pq.read_table(p)
    for name in ("observation.state", "action"):
        v = t.column(name).to_pylist()
        v[599:899] = v[299:599]
        t = _set(t, name, v)
    pq.write_table(t, p)


def _swap_videos(ds, version):
    d = ds / "videos/chunk-000/observation.images.cam_high"
    a, b = d / "episode_000000.mp4", d / "episode_000001.mp4"
    tmp = d / "x.mp4"
    a.rename(tmp), b.rename(a), tmp.rename(b)


def _undeclared_column(ds, version):
    p = _rows(ds, version)
    t = pq.read_table(p)
    pq.write_table(t.append_column("extra", pa.array(np.zeros(t.num_rows))), p)


def _unlisted_task(ds, version):
    p = ds / "meta/episodes.jsonl"
    p.write_text(p.read_text().replace("Pick up the yellow bottle", "Pick up the red bottle", 1))


V2 = ("v2.0", "v2.1")
ALL = ("v2.0", "v2.1", "v3.0")
DEFECTS = [
    (
        "total_frames off",
        ALL,
        lambda ds, v: _edit_json(
            ds, "meta/info.json", lambda d: d.update(total_frames=d["total_frames"] + 1)
        ),
        "schema.counts",
    ),
    (
        "split beyond the episodes",
        ALL,
        lambda ds, v: _edit_json(ds, "meta/info.json", lambda d: d.update(splits={"train": "0:9"})),
        "schema.counts",
    ),
    (
        "unknown codebase_version",
        ALL,
        lambda ds, v: _edit_json(ds, "meta/info.json", lambda d: d.update(codebase_version="v1.6")),
        "schema.info",
    ),
    ("info.json not JSON", ALL, lambda ds, v: (ds / "meta/info.json").write_text("{not json"), "meta.files"),
    ("tasks file missing", V2, lambda ds, v: (ds / "meta/tasks.jsonl").unlink(), "meta.files"),
    ("data file missing", V2, lambda ds, v: _rows(ds, v, 1).unlink(), "schema.parquet"),
    (
        "video file missing",
        V2,
        lambda ds, v: (ds / "videos/chunk-000/observation.images.cam_high/episode_000001.mp4").unlink(),
        "video.open",
    ),
    ("videos of two episodes swapped", V2, _swap_videos, "video.frames"),
    ("undeclared column", ALL, _undeclared_column, "schema.parquet"),
    (
        "frame_index off",
        ALL,
        lambda ds, v: _edit_column(ds, v, "frame_index", lambda x: x.__setitem__(5, 6)),
        "schema.index",
    ),
    (
        "global index shifted",
        ALL,
        lambda ds, v: _edit_column(ds, v, "index", lambda x: x.__iadd__(1)),
        "schema.index",
    ),
    (
        "task_index not listed",
        ALL,
        lambda ds, v: _edit_column(ds, v, "task_index", lambda x: x.__setitem__(3, 7)),
        "schema.index",
    ),
    ("episode task not in the tasks file", V2, _unlisted_task, "schema.index"),
    ("timestamps jump 10 ms", ALL, lambda ds, v: _edit_column(ds, v, "timestamp", _jitter), "time.sync"),
    (
        "NaN in the state",
        ALL,
        lambda ds, v: _edit_column(ds, v, "observation.state", lambda x: x.__setitem__((7, 2), np.nan)),
        "values.finite",
    ),
    (
        "state frozen 100 frames",
        ALL,
        lambda ds, v: _edit_column(ds, v, "observation.state", _frozen),
        "values.state_frozen",
    ),
    (
        "one-frame spike in the action",
        ALL,
        lambda ds, v: _edit_column(ds, v, "action", _spike),
        "values.spike",
    ),
    (
        "action frozen, state moving",
        V2,
        lambda ds, v: _edit_column(ds, v, "action", lambda x: x.__setitem__((slice(None), 10), x[0, 10])),
        "values.action_frozen",
    ),
    ("duplicate episode", ("v3.0",), _duplicate_episode, "values.duplicate_episode"),
    (
        "stored mean off",
        ("v2.1",),
        lambda ds, v: (ds / "meta/episodes_stats.jsonl").write_text(
            (ds / "meta/episodes_stats.jsonl").read_text().replace('"count": [221]', '"count": [220]', 1)
        ),
        "stats.match",
    ),
    (
        "stats.json mean off",
        ("v2.0", "v3.0"),
        lambda ds, v: _edit_json(
            ds, "meta/stats.json", lambda d: d["action"]["mean"].__setitem__(3, d["action"]["mean"][3] + 0.1)
        ),
        "stats.match",
    ),
]
DATA_EDITS = {"stats.match"}  # a changed value also changes its statistics


@pytest.mark.parametrize(
    ("name", "version", "edit", "check"),
    [(n, v, e, c) for n, vs, e, c in DEFECTS for v in vs],
    ids=[f"{v}-{n}" for n, vs, _, _ in DEFECTS for v in vs],
)
def test_planted_defect_is_caught_by_its_check(clean, tmp_path, name, version, edit, check):
    ds = tmp_path / "ds"
    shutil.copytree(clean[version], ds)
    edit(ds, version)
    rep = _run(ds)
    failed = set(_failed(rep))
    assert check in failed, (name, [f.line() for f in rep.failures])
    allowed = {check} | DATA_EDITS | ({"schema.counts"} if check == "schema.parquet" else set())
    assert failed <= allowed | ({"video.open", "schema.counts"} if name == "data file missing" else set()), (
        failed
    )
    if check == "time.sync":
        assert "needs tolerance_s >= 0.01" in _lines(rep, "time.sync")[0]


# --- the command line ---


def _cli(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "validator.cli", *map(str, args)], capture_output=True, text=True
    )


def test_cli_strict_warnings_and_report(clean, tmp_path):
    ds = clean["v3.0"]
    r = _cli(ds, "--json", tmp_path / "r.json")
    assert r.returncode == 0, r.stdout
    assert "valid with 3 warnings" in r.stdout and "WARN values.constant" in r.stdout
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["checks"]["values.constant"]["status"] == "warning" and len(doc["warnings"]) == 3
    assert any("not written by this engine" in n for n in doc["notes"])
    assert doc["checks"]["schema.info"]["description"].startswith("info.json: a known codebase_version")
    strict = _cli(ds, "--strict")
    assert strict.returncode == 1 and "invalid: values.constant" in strict.stdout
    shard = _cli(ds, "--shard", "0/2", "--json", tmp_path / "p.json")
    assert shard.returncode == 2 and "validate it whole" in shard.stderr and "Traceback" not in shard.stderr


# --- datasets other writers leave: their names, folders, codecs and spans (tests/support/foreign_lerobot.py) ---

FPS = 30


def _write(tmp_path: Path, name: str = "ds", **kw) -> Path:
    return foreign.write_v3(tmp_path / name, fps=FPS, **kw)


def _frozen_state(e, st, ac):  # 80 identical frames (2.7 s) in the middle of episode 0
    if e == 0:
        st[20:100] = st[20]


def _spike_in_action(e, st, ac):
    if e == 1:
        ac[50, 2] += 1.0


def _unknown_names(tmp_path):
    return _write(tmp_path, state_key="obs_vec", action_key="cmd")


def _short_episodes(tmp_path):
    return _write(tmp_path, lengths=(6, 8))


def _info_unreadable(tmp_path):
    ds = _write(tmp_path)
    (ds / "meta/info.json").write_text("{")
    return ds


def _no_data(tmp_path):
    ds = _write(tmp_path)
    (ds / "data/chunk-000/file-000.parquet").unlink()
    return ds


def _video_elsewhere(tmp_path):
    ds = _write(tmp_path, state_key="state", action_key="actions")
    (ds / "videos").rename(ds / "video")
    return ds


SKIPPING = {
    "names of its own": _unknown_names,
    "episodes of 6 and 8 frames": _short_episodes,
    "info.json unreadable": _info_unreadable,
    "no data file": _no_data,
    "videos under video/": _video_elsewhere,
}


@pytest.mark.parametrize("case", sorted(SKIPPING))
def test_every_skipped_check_names_its_reason(tmp_path, case):
    """The README's promise: no check passes silently. Whatever stops a check (no state to read, episodes
    too short, metadata that does not read, files absent), its row says why."""
    rep = _run(SKIPPING[case](tmp_path))
    silent = [c for c, t in rep.tallies.items() if t.checked == 0 and not t.skipped]
    assert not silent, silent
    assert any(t.checked == 0 for t in rep.tallies.values())


def test_every_skip_on_the_real_fixtures_and_ours_names_its_reason(shared_data, synth_dataset):
    reports = {ds.name: _run(ds) for ds in (*(shared_data / "lerobot").iterdir(), synth_dataset)}
    for name, rep in reports.items():
        silent = [c for c, t in rep.tallies.items() if t.checked == 0 and not t.skipped]
        assert not silent, (name, silent)
    # G1's videos decode: video.span is skipped because v2.1 has nothing to tile, not for want of a file
    span = reports[Path(G1).name].tallies["video.span"]
    assert span.skipped == "LeRobot v2.1: one video file per episode, nothing to tile"


def test_motion_checks_without_a_state_say_how_to_name_one(tmp_path):
    rep = _run(_unknown_names(tmp_path))
    assert rep.ok
    for code in ("values.state_frozen", "values.spike", "values.constant", "values.action_frozen"):
        assert rep.tallies[code].checked == 0 and "--state-key" in rep.tallies[code].skipped, code
    assert "observation.state, state, *.state or observation.*joint*" in rep.tallies["values.spike"].skipped


@pytest.mark.parametrize(
    ("state", "action", "read"),
    [
        ("state", "actions", "the state from state (no observation.state; the float vector named state)"),
        (
            "observation.joint_positions",
            "action",
            "the state from observation.joint_positions (no observation.state; joint positions)",
        ),
        ("observation.arm.state", "robot.action", "the action from robot.action (no action; float vectors"),
    ],
)
def test_motion_checks_read_the_features_named_like_state_and_action(tmp_path, state, action, read):
    """A state kept as `state` or `observation.joint_positions` and an action as `actions`: the motion checks
    read them, a note says which and why, and a frozen state and an action spike are caught there."""
    ds = _write(tmp_path, state_key=state, action_key=action, lengths=(120, 100), edit=_frozen_state)
    rep = _run(ds)
    assert _failed(rep) == {"values.state_frozen": 1}, [f.line() for f in rep.failures]
    assert f"frames 20.. {state}" in _lines(rep, "values.state_frozen")[0]
    assert any(read in n for n in rep.notes), rep.notes
    rep = _run(_write(tmp_path, "spike", state_key=state, action_key=action, edit=_spike_in_action))
    assert _failed(rep) == {"values.spike": 1} and f"frame 50 {action}[2]" in _lines(rep, "values.spike")[0]
    assert rep.tallies["values.action_frozen"].checked == 2  # state and action name their joints alike


def test_joint_positions_are_the_state_not_the_velocities_beside_them(tmp_path):
    ds = _write(tmp_path, state_key="observation.joint_positions", action_key="actions")
    info = json.loads((ds / "meta/info.json").read_text())
    info["features"]["observation.joint_velocities"] = info["features"]["observation.joint_positions"]
    (ds / "meta/info.json").write_text(json.dumps(info))
    t = pq.read_table(ds / "data/chunk-000/file-000.parquet")
    pq.write_table(
        t.append_column("observation.joint_velocities", t.column("observation.joint_positions")),
        ds / "data/chunk-000/file-000.parquet",
    )
    from validator.keys import choose

    keys = choose(info["features"])
    assert keys.state == ("observation.joint_positions",) and keys.action == ("actions",)


def test_the_user_names_state_and_action_on_the_command_line(tmp_path):
    """Names no rule recognises: told with --state-key and --action-key (repeated or comma-separated), the
    motion checks run and catch a spike; a key the dataset lacks is a usage error in one line."""
    from validator.cli import _keys

    ds = _write(tmp_path, state_key="obs_vec", action_key="cmd", edit=_spike_in_action)
    assert _run(ds).ok  # nothing reads cmd: the spike goes unseen, and the table says why
    r = _cli(ds, "--state-key", "obs_vec", "--action-key", "cmd")
    assert r.returncode == 1 and "values.spike" in r.stdout and "frame 50 cmd[2]" in r.stdout, r.stdout
    assert "the action from cmd (as --action-key says)" in r.stdout
    assert _keys(["obs_vec,cmd", " extra "]) == ["obs_vec", "cmd", "extra"] and _keys([]) is None
    rep = validate([ds], workers=1, state_keys=_keys(["obs_vec,cmd"]))  # both features side by side
    assert "frame 50 cmd[2]" in _lines(rep, "values.spike")[0]
    r = _cli(ds, "--state-key", "observation.state")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert str(ds) in line and "--state-key observation.state" in line and "obs_vec" in line


def test_the_keys_of_our_own_datasets_are_fixed(synth_dataset):
    rep = validate([synth_dataset], workers=1, state_keys=["state"])
    assert rep.ok and any("--state-key not used" in n for n in rep.notes)


def test_videos_beside_the_template_are_named_once(tmp_path):
    """info.json's video_path says videos/, the files are under video/: one finding that says where."""
    ds = _video_elsewhere(tmp_path)
    rep = _run(ds)
    assert _failed(rep) == {"video.open": 1}
    (line,) = _lines(rep, "video.open")
    assert "missing for episodes 0..1" in line and "found under video/, not videos/" in line
    ds = _write(tmp_path, "chunks")  # another chunk naming: chunk-0 for chunk-000
    d = ds / f"videos/{foreign.VIEW}"
    (d / "chunk-000").rename(d / "chunk-0")
    (line,) = _lines(_run(ds), "video.open")
    assert f"found as videos/{foreign.VIEW}/chunk-0/file-000.mp4" in line


def test_a_v2_video_folder_beside_the_template_is_named_once(clean, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(clean["v2.1"], ds)
    (ds / "videos").rename(ds / "video")
    (line,) = _lines(_run(ds), "video.open")
    assert "episode_000000.mp4 and 1 more" in line and "found under video/, not videos/" in line


def test_the_codec_is_read_from_the_file(tmp_path):
    """info.json says h264, the files hold MPEG-4 Part 2: LeRobot decodes them all the same, so for a
    dataset someone else wrote the disagreement is a warning (one, naming both codecs), failing --strict."""
    ds = _write(tmp_path, codec="mpeg4", info_codec="h264")
    rep = _run(ds)
    assert rep.ok and rep.tallies["video.codec"].checked == 2 and rep.tallies["video.codec"].warned == 1
    (w,) = [f.line() for f in rep.warnings if f.check == "video.codec"]
    assert "file-000.mp4 and 1 more files" in w and "expected h264" in w and "got mpeg4 (MPEG-4 part 2)" in w
    assert _run(_write(tmp_path, "h264", codec="libx264", info_codec="h264")).ok  # an encoder's name agrees
    r = _cli(ds, "--strict")
    assert r.returncode == 1 and "invalid: video.codec" in r.stdout


def test_a_v2_codec_is_read_from_the_file(clean, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(clean["v2.1"], ds)
    key = "observation.images.cam_high"
    _edit_json(ds, "meta/info.json", lambda d: d["features"][key]["info"].update({"video.codec": "h264"}))
    rep = _run(ds)
    assert rep.ok and rep.tallies["video.codec"].warned == 1
    assert "got av1" in [f.line() for f in rep.warnings if f.check == "video.codec"][0]


def test_our_own_datasets_must_state_their_codec(synth_dataset, tmp_path):
    """In our output, info.json records what each file holds: a wrong codec there is a failure."""
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)

    def h264(d):
        for f in d["features"].values():
            if f.get("dtype") == "video":
                f["info"]["video.codec"] = "h264"

    _edit_json(ds, "meta/info.json", h264)
    rep = _run(ds)
    assert _failed(rep) == {"video.codec": 3}, [f.line() for f in rep.failures]
    assert "got av1" in _lines(rep, "video.codec")[0]


def _to_timestamp(frames: float, episodes=None):
    def fn(rows):
        for r in rows:
            if episodes is None or r["episode_index"] in episodes:
                r[f"videos/{foreign.VIEW}/to_timestamp"] += frames / FPS

    return fn


@pytest.mark.parametrize("one_file_per_episode", [True, False], ids=["one file per episode", "packed"])
def test_a_to_timestamp_one_frame_short_is_a_warning_for_lerobot_sets(tmp_path, one_file_per_episode):
    """LeRobot's loader seeks each episode from from_timestamp and never reads to_timestamp: one frame short
    where the file holds the frames loads fine, so it is one warning. Two frames short still fails, and the
    file's own frame count is then judged against its episodes' lengths (it was once 'expected 0')."""
    ds = _write(tmp_path, one_file_per_episode=one_file_per_episode)
    foreign.edit_episodes(ds, _to_timestamp(-1))
    rep = _run(ds)
    assert rep.ok, [f.line() for f in rep.failures]
    (w,) = [f.line() for f in rep.warnings if f.check == "video.span"]
    assert "to_timestamp" in w and "up to one frame short for episodes 0..1" in w
    assert rep.tallies["video.frames"].checked >= 3 and not rep.tallies["video.frames"].failed
    foreign.edit_episodes(ds, _to_timestamp(-1, {1}))
    rep = _run(ds)
    assert _failed(rep) == {"video.span": 1} and rep.failures[0].episode == 1, [
        f.line() for f in rep.failures
    ]


def test_a_span_failure_leaves_the_file_expected_to_hold_its_episodes(tmp_path):
    """The bug a third-party set showed: a file holding exactly its one episode's frames was reported as
    'expected 0 frames (its episodes), got 48' once that episode's span failed."""
    ds = _write(tmp_path)
    foreign.edit_episodes(ds, _to_timestamp(-3, {0}))
    rep = _run(ds)
    assert _failed(rep) == {"video.span": 1}, [f.line() for f in rep.failures]
    assert not any("expected 0 frames" in f.line() for f in rep.failures)


def test_our_own_to_timestamp_one_frame_short_still_fails(synth_dataset, tmp_path):
    """Our writer states every span exactly: one frame short there is a bug of ours, and a failure; the
    packed file still holds its episodes' frames (no video.frames finding beside it)."""
    ds = tmp_path / "ds"
    shutil.copytree(synth_dataset, ds)
    fps = json.loads((ds / "meta/info.json").read_text())["fps"]
    p = next((ds / "meta/episodes").rglob("*.parquet"))
    t = pq.read_table(p)
    key = "videos/observation.images.primary/to_timestamp"
    v = t.column(key).to_pylist()
    v[0] -= 1 / fps
    pq.write_table(_set(t, key, v), p)
    rep = _run(ds)
    assert _failed(rep) == {"video.span": 1}, [f.line() for f in rep.failures]
    assert rep.failures[0].episode == 0 and not rep.warnings
