"""Data no detector was tuned on (issue 32): real recordings whose parts hold still by design, streams
irregular in their own way, and the patterns of third-party datasets reproduced on synthetic sources.
Clean data must convert whole and validate; a genuinely suspect channel is masked, not the episode dropped."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from dataengine.base.paths import contracts_dir
from dataengine.core.layout import canonical_layout
from dataengine.episode.tiers import timing_masks
from dataengine.passes.plan import plan

LAY = canonical_layout()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *args], capture_output=True, text=True)


def _validate(ds: Path):
    return subprocess.run([sys.executable, "-m", "validator.cli", str(ds)], capture_output=True, text=True)


def _rows(out: Path) -> list[dict]:
    return pq.read_table(out / "meta" / "manifest.parquet").to_pylist()


def _codes(row: dict) -> list[str]:
    return [f["code"] for f in json.loads(row["findings"])]


def _shipped(name: str, tmp: Path) -> Path:
    text = (contracts_dir() / f"{name}.yaml").read_text()
    text = text.replace("../../shared/data", str((contracts_dir() / "../../shared/data").resolve()))
    (tmp / f"{name}.yaml").write_text(text)
    return tmp / f"{name}.yaml"


# --- timing judged against the stream's own scale ------------------------------------------------------------


def test_a_stream_irregular_throughout_is_judged_against_itself_and_a_burst_still_counts():
    """The WidowX bus delivers a message late every ten or so (20 ms then 3 ms at 100 Hz): background, not
    sustained jitter. A burst of irregular intervals in an otherwise regular stream still is (inside a stream
    irregular throughout, it cannot be told from the background)."""
    rng = np.random.default_rng(0)
    dt = np.full(6000, 10_000_000)
    late = rng.choice(np.arange(1, 5999, 2), 600, replace=False)  # 10% of messages a period late
    dt[late], dt[late + 1] = 20_000_000, 2_000_000  # and the next one catches up
    stamps = np.r_[0, np.cumsum(dt)]
    grid = np.arange(0, stamps[-1], 10_000_000)
    _, jit, _, _ = timing_masks(stamps, grid, 3.0, 0.5, 10, 3, 0.2, 0.01)
    assert not jit.any()
    _, jit_old, _, _ = timing_masks(stamps, grid, 3.0, 0.5, 10, 3)  # the count alone: splits the stream
    assert jit_old.any()
    burst = np.full(6000, 10_000_000)  # a regular stream...
    burst[3000:3010] = [4_000_000, 16_000_000] * 5  # ...with ten irregular intervals in a row
    stamps = np.r_[0, np.cumsum(burst)]
    _, jit, _, _ = timing_masks(stamps, grid, 3.0, 0.5, 10, 3, 0.2, 0.01)
    assert jit.any() and jit.sum() < 50


def test_a_hole_shorter_than_the_streams_max_age_is_bridged_a_longer_one_is_a_gap():
    dt = np.full(2000, 10_000_000)
    dt[500] = 64_000_000  # the WidowX bag's one 64 ms hole
    dt[1500] = 300_000_000
    stamps = np.r_[0, np.cumsum(dt)]
    grid = np.arange(0, stamps[-1], 10_000_000)
    gap, _, largest, _ = timing_masks(stamps, grid, 3.0, 0.5, 10, 3, 0.2, 0.01)
    t_hole = stamps[500]
    assert not gap[(grid > t_hole) & (grid < t_hole + 64_000_000)].any()
    assert gap[(grid > stamps[1500]) & (grid < stamps[1501])].all() and largest == pytest.approx(0.3)


# --- the real WidowX 200 diagnostic bag --------------------------------------------------------------------


@pytest.mark.slow
def test_the_widowx_200_bag_keeps_its_whole_recording_and_validates(shared_data, tmp_path):
    """106 s where the waist swings and every other joint holds by design: before, 25.1 s were kept (the
    wrist 'frozen', a 64 ms hole and 19 jittered frames each cut it)."""
    out = tmp_path / "wx200"
    r = _cli("convert", str(_shipped("interbotix_wx200_waist", tmp_path)), "-o", str(out))
    assert r.returncode == 0, r.stderr
    (row,) = _rows(out)
    kept = (row["retained_stop"] - row["retained_start"]) / 100.0
    assert row["status"] == "retained" and kept >= 100.0, (kept, row["findings"])
    assert not {"t1_frozen", "t2_jitter", "t2_gap", "t1_action_frozen"} & set(_codes(row))
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


def test_the_widowx_200_draft_from_the_audit_keeps_the_recording(shared_data, tmp_path):
    """The README's path: audit with the URDF, take every suggestion, name the robot and the task."""
    from drafts import fill

    bag = shared_data / "rosbag1" / "interbotix_xsarm" / "waist_diagnostics.bag"
    urdf = shared_data / "urdf" / "interbotix_xsarm" / "wx200_DERIVED.urdf"
    draft = tmp_path / "wx200.yaml"
    r = _cli("audit", str(bag), "--urdf", str(urdf), "--draft-contract", str(draft))
    assert r.returncode == 0, r.stderr
    answers = [
        ("robot name", "wx200"),
        ("profile id", "wx200_arm"),
        ("the instruction", "swing the waist"),
        (r"joint \| eef", "joint"),
        (r"right\.joints \|", "right.joints"),
    ]
    draft.write_text(fill(draft.read_text(), answers))
    s = plan(draft, tmp_path / "out", workers=1)
    (row,) = _rows(tmp_path / "out")
    assert row["status"] == "retained" and row["retained_stop"] - row["retained_start"] >= 10_000, s


# --- idle channels and one suspect channel, end to end --------------------------------------------------------


def _synth_hdf5(tmp: Path, edit) -> Path:
    import h5py

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp / "s", SynthConfig(fmt="hdf5", episodes=2, seed=8, duration_s=6, width=32, height=32))
    with h5py.File(tmp / "s/source/episode_001.hdf5", "a") as h:
        edit(h["data/demo_0"])
    return tmp / "s/contract.yaml"


def _idle_left_arm(demo):
    """The dual-arm LeRobot set's pattern: the left arm unused, flickering by one encoder count (its state
    spans 0.09 deg), its commands constant."""
    count = 360 / 4096
    q = demo["obs/left_joint_pos"][()]
    flicker = np.random.default_rng(3).integers(-1, 2, q.shape) * count
    q[:] = np.round(q[0] / count) * count + flicker
    demo["obs/left_joint_pos"][...] = q
    for key in ("obs/left_flange_pos", "obs/left_flange_quat"):
        x = demo[key][()]
        x[:] = x[0]
        demo[key][...] = x
    a = demo["actions"][()]
    a[:, 0:6] = np.round(a[0, 0:6] / count) * count
    demo["actions"][...] = a


@pytest.mark.slow
def test_an_idle_arm_with_constant_commands_is_kept_whole_and_validates(tmp_path):
    c = _synth_hdf5(tmp_path, _idle_left_arm)
    out = tmp_path / "out"
    r = _cli("convert", str(c), "-o", str(out))
    assert r.returncode == 0, r.stderr
    row = next(x for x in _rows(out) if "episode_001" in x["source"])
    assert row["status"] == "retained", row["findings"]
    assert not {"t1_frozen", "t1_action_frozen", "t1_spike"} & set(_codes(row)), row["findings"]
    assert row["masked_slots"] is None
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


@pytest.mark.slow
def test_a_masked_command_channel_is_masked_in_the_rows_the_validator_and_the_loader(tmp_path):
    def freeze(demo):
        a = demo["actions"][()]
        a[:, 2] = a[0, 2]
        demo["actions"][...] = a

    out = tmp_path / "out"
    r = _cli("convert", str(_synth_hdf5(tmp_path, freeze)), "-o", str(out))
    assert r.returncode == 0, r.stderr
    slot = LAY.slice("left.joints").start + 2
    row = next(x for x in _rows(out) if "episode_001" in x["source"])
    assert [m["slot"] for m in json.loads(row["masked_slots"])] == [slot]
    k = row["episode_index"]
    t = pq.read_table(next((out / "data").rglob("*.parquet")))
    ep = np.asarray(t["episode_index"]) == k
    amask = np.asarray(t["action_mask"].to_pylist())
    action = np.asarray(t["action"].to_pylist())
    assert not amask[ep, slot].any() and (action[ep, slot] == 0).all() and amask[~ep, slot].all()
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]
    from dataengine.readers.loader import EpisodeDataset

    ds = EpisodeDataset(out, image_size=32)
    pi, ei = 0, next(i for i, e in enumerate(ds.profiles[0].episodes) if e.index == k)
    s = ds.builder.build(pi, ei, 0)
    assert not s["action_mask"][:, slot].any() and s["action_mask"][:, slot - 1].any()
    other = ds.builder.build(pi, 1 - ei, 0)
    assert other["action_mask"][:, slot].all()


# --- where the frames went, and every valid segment --------------------------------------------------------


def _with_tiers(contract: Path, **tiers) -> Path:
    import yaml

    doc = yaml.safe_load(contract.read_text())
    doc.setdefault("tiers", {}).update(tiers)
    out = contract.with_name("edited.yaml")
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _nan_burst(demo):
    q = demo["obs/right_joint_pos"][()]
    q[70:76] = np.nan  # a dropout mid-episode: frames 70..75 cannot be written
    demo["obs/right_joint_pos"][...] = q


@pytest.mark.slow
def test_the_plan_says_where_the_frames_went_and_segments_all_keeps_each_valid_segment(tmp_path):
    c = _with_tiers(_synth_hdf5(tmp_path, _nan_burst), min_length_steps=40)
    r = _cli("plan", str(c), "-o", str(tmp_path / "longest"))
    assert r.returncode == 0, r.stderr
    (lost,) = [x for x in r.stdout.splitlines() if x.startswith("frames not kept in retained episodes:")]
    assert "in shorter valid segments (tiers.segments: all keeps them)" in lost and "t1_non_finite" in lost, (
        lost
    )
    assert "of 300 source frames kept" in r.stdout, r.stdout
    one = next(x for x in _rows(tmp_path / "longest") if "episode_001" in x["source"])
    assert one["retained_start"] >= 76  # the longer part, after the dropout

    c = _with_tiers(c, segments="all")
    out = tmp_path / "all"
    r = _cli("convert", str(c), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "(+1 more segments kept as episodes)" in r.stdout, r.stdout
    rows = [x for x in _rows(out) if "episode_001" in x["source"]]
    first, second = rows
    assert first["segment_of"] is None and second["segment_of"] == first["episode_uid"]
    assert second["retained_stop"] <= 70 and first["retained_start"] >= 76, [
        (x["retained_start"], x["retained_stop"]) for x in rows
    ]
    assert second["episode_key"] == first["episode_key"] and second["episode_uid"] != first["episode_uid"]
    assert len({x["episode_index"] for x in _rows(out) if x["status"] == "retained"}) == 3
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


@pytest.mark.slow
def test_a_joint_past_its_urdf_limit_by_a_little_is_named_a_possible_overshoot_with_its_tolerance(
    shared_data, tmp_path
):
    """The WidowX waist swings to +-3.128 rad; under a URDF whose limit is +-3.10 it overshoots by 0.028 (0.5%
    of its range). The message says so and gives the tolerance that accepts it, which the validator honours."""
    urdf = (shared_data / "urdf" / "interbotix_xsarm" / "wx200_DERIVED.urdf").read_text()
    waist = 'lower="-3.141582653589793" upper="3.141582653589793"'
    assert waist in urdf
    (tmp_path / "wx200.urdf").write_text(urdf.replace(waist, 'lower="-3.1" upper="3.1"', 1))
    text = _shipped("interbotix_wx200_waist", tmp_path).read_text()
    text = text.replace(
        str(shared_data / "urdf" / "interbotix_xsarm" / "wx200_DERIVED.urdf"), str(tmp_path / "wx200.urdf")
    )
    c = tmp_path / "overshoot.yaml"
    c.write_text(text)
    plan(c, tmp_path / "out", workers=1)
    (row,) = _rows(tmp_path / "out")
    (f,) = [x for x in json.loads(row["findings"]) if x["code"] == "t1_joint_limits"]
    assert "q[waist] (state) reaches" in f["message"] and "a real overshoot" in f["message"], f["message"]
    tol = float(f["message"].split("tiers.joint_limit_tol_rad: ")[1].split()[0])
    assert 0.028 < tol < 0.05
    c.write_text(text + f"tiers: {{joint_limit_tol_rad: {tol}}}\n")
    out = tmp_path / "tolerant"
    r = _cli("convert", str(c), "-o", str(out))
    assert r.returncode == 0, r.stderr
    (row,) = _rows(out)
    assert row["retained_stop"] - row["retained_start"] >= 10_000 and "t1_joint_limits" not in _codes(row)
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


# --- unit mistakes no single channel shows ---------------------------------------------------------------------


def _synth_edited(tmp: Path, edit_h5=None, edit_doc=None) -> Path:
    """The synthetic HDF5 source (2 episodes, arms recorded in degrees) with `edit_h5(demo)` applied to every
    episode and `edit_doc(contract dict)` to its contract."""
    import h5py
    import yaml

    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp / "s", SynthConfig(fmt="hdf5", episodes=2, seed=8, duration_s=6, width=32, height=32))
    for f in sorted((tmp / "s/source").glob("*.hdf5")):
        with h5py.File(f, "a") as h:
            if edit_h5:
                edit_h5(h["data/demo_0"])
    doc = yaml.safe_load((tmp / "s/contract.yaml").read_text())
    if edit_doc:
        edit_doc(doc)
    out = tmp / "s/edited.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _field(doc: dict, name: str) -> dict:
    return next(f for f in doc["fields"] if f["name"] == name)


def _no_urdf(doc):
    doc["source"]["robot"].pop("urdf")
    for f in doc["fields"]:
        f.pop("urdf_joints", None)
        if isinstance(f.get("frame"), dict):  # a pose's recorded flange: a URDF link
            f["frame"].pop("link", None)


def test_degrees_declared_rad_without_a_urdf_are_rejected_and_the_correct_contract_is_kept(tmp_path):
    """Without a URDF nothing bounded them: -172 'rad' was retained."""

    def rad(doc):
        _no_urdf(doc)
        for name in ("left_q", "left_q_cmd"):
            _field(doc, name)["unit"] = "rad"

    rows = _plan_rows(_synth_edited(tmp_path / "wrong", edit_doc=rad), tmp_path / "wrong/out")
    assert all(r["status"] == "rejected" and r["reason"] == "t1_joint_unit" for r in rows), rows
    msgs = [f["message"] for f in json.loads(rows[0]["findings"]) if f["code"] == "t1_joint_unit"]
    assert any("left_q (state) is declared in rad" in m and "beyond a full turn" in m for m in msgs), msgs
    clean = _plan_rows(_synth_edited(tmp_path / "clean", edit_doc=_no_urdf), tmp_path / "clean/out")
    assert all(r["status"] == "retained" for r in clean), [r["reason"] for r in clean]


def _plan_rows(contract: Path, out: Path) -> list[dict]:
    plan(contract, out, workers=1)
    return _rows(out)


SPAN = {}  # the left arm's recorded degree range per joint, set by _normalise


def _normalise(demo):
    """The Piper set's pattern: joints in -100..100 'units' that clip at exactly +-100, commands likewise."""
    q = demo["obs/left_joint_pos"][()]
    s = 0.8 * np.abs(q).max(axis=0)  # 20% of each joint's reach lies beyond the clip
    SPAN["deg"] = s
    demo["obs/left_joint_pos"][...] = np.clip(q / s * 100, -100, 100)
    a = demo["actions"][()]
    a[:, 0:6] = np.clip(a[:, 0:6] / s * 100, -100, 100)
    demo["actions"][...] = a


@pytest.mark.slow
def test_normalised_units_declared_deg_are_rejected_until_a_calibration_states_them(tmp_path):
    c = _synth_edited(tmp_path / "wrong", _normalise, _no_urdf)
    rows = _plan_rows(c, tmp_path / "wrong/out")
    assert all(r["status"] == "rejected" and r["reason"] == "t1_normalized_units" for r in rows), rows
    f = next(x for x in json.loads(rows[0]["findings"]) if x["code"] == "t1_normalized_units")
    assert "saturate at exactly -100, 100" in f["message"] and "calibration" in f["message"], f["message"]

    def calibrated(doc):
        _no_urdf(doc)
        s = [float(x) for x in SPAN["deg"]]
        for name in ("left_q", "left_q_cmd"):
            _field(doc, name)["calibration"] = {"raw": [[-100, 100]] * 6, "physical": [[-x, x] for x in s]}

    c = _synth_edited(tmp_path / "right", _normalise, calibrated)
    out = tmp_path / "right/out"
    r = _cli("convert", str(c), "-o", str(out))
    assert r.returncode == 0, r.stdout + r.stderr
    assert all(x["status"] == "retained" for x in _rows(out))
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


@pytest.mark.parametrize("factor", [1 / 57.29577951308232, 57.29577951308232], ids=["rad_cmd", "deg_x57_cmd"])
def test_joint_targets_on_another_scale_than_their_joints_are_rejected_as_scale_not_swap(tmp_path, factor):
    """Commands recorded in rad under a contract that says deg (and the reverse): each target spans 57 times
    less (more) than its joint. Before, this converted (or the validator called it values.action_swap)."""

    def rescale(demo):
        a = demo["actions"][()]
        a[:, 0:6] *= factor
        demo["actions"][...] = a

    rows = _plan_rows(_synth_edited(tmp_path, rescale, _no_urdf), tmp_path / "out")
    # rad read as deg is also the degree check's (its values never leave 2 pi): either names left_q_cmd
    assert all(
        r["status"] == "rejected" and r["reason"] in ("t1_action_scale", "t1_joint_unit") for r in rows
    ), [(r["reason"], r["findings"]) for r in rows]
    assert "t1_joint_target_swap" not in _codes(rows[0])
    (f,) = [x for x in json.loads(rows[0]["findings"]) if x["code"] == "t1_action_scale"]
    assert "degrees and radians" in f["message"] and "left_q_cmd" in f["message"], f["message"]


REAL = [
    "robosuite_lift_panda",
    "husky_base_odometry",
    "unitree_g1_inspire_v21",
    "so101_follower_v30",
    "bridge_widowx_rlds",
    "interbotix_wx200_waist",
    "interbotix_wx250_puppet",
]


@pytest.mark.parametrize("name", REAL)
def test_no_detector_rejects_or_cuts_the_clean_real_fixtures(shared_data, tmp_path, name):
    """The README's table of detectors on real data: no detector rejects an episode of a shipped contract,
    masks a slot, or costs it a frame; what is not kept is stationary trims, the last frame's missing next
    sample, or (SO-101, whose states never change) a true stationary verdict."""
    from dataengine.contract.thresholds import DETECTORS

    s = plan(_shipped(name, tmp_path), tmp_path / "out", workers=1)
    rows = _rows(tmp_path / "out")
    assert not [r["reason"] for r in rows if r["reason"] in DETECTORS], name
    assert set(s["rejected_by_reason"]) <= {"t0_unreadable", "t3_stationary"}, s["rejected_by_reason"]
    # t3_keyframe_start is no detector's doubt: a start moved on to the next keyframe so the views are copied
    lost = s["lost_frames_by_reason"]
    assert set(lost) <= {"t3_trim_prefix", "t3_trim_suffix", "t2_unsynced", "t3_keyframe_start"}, lost
    assert lost.get("t3_keyframe_start", 0) <= s["retained"], lost  # one frame an episode at LeRobot's g = 2
    assert s.get("lost_frames_by_reason", {}).get("t2_unsynced", 0) <= 1 and not s["masked_by_detector"]
    assert s["retained"] >= (0 if name == "so101_follower_v30" else 1)


# --- spikes against the channel's own scale ---------------------------------------------------------------------


def _hand_in_counts(demo):
    """A 10-DoF hand in raw 0..250 counts: three fingers close and open, the others hold at 120 with one-frame
    flicks of 2 counts on a tenth of the frames (the dual-arm set's pattern)."""
    T = demo["actions"].shape[0]
    t = np.arange(T) / 25.0
    hand = np.full((T, 10), 120.0)
    hand[:, :3] = np.round(125 + 120 * np.sin(0.8 * t))[:, None]
    rng = np.random.default_rng(4)
    for k in range(3, 10):
        at = rng.choice(np.arange(1, T - 1), T // 10, replace=False)
        hand[at, k] += rng.choice([-2.0, 2.0], len(at))
    demo["obs"].create_dataset("left_hand", data=hand)


def _with_hand(doc):
    doc["fields"].append(
        {
            "name": "left_hand",
            "kind": "joints",
            "role": "state",
            "stream": "obs/left_hand",
            "path": "",
            "select": {"indices": list(range(10))},
            "unit": "1",  # counts, as the G1's hands: dimensionless
            "target": "left.hand",
        }
    )


@pytest.mark.slow
def test_a_hand_in_raw_counts_flicking_two_counts_has_no_spike_and_validates(tmp_path):
    """Before: 'typical step of 1e-09', and 85% of the frames cut."""
    out = tmp_path / "out"
    r = _cli("convert", str(_synth_edited(tmp_path, _hand_in_counts, _with_hand)), "-o", str(out))
    assert r.returncode == 0, r.stderr
    rows = _rows(out)
    assert all(x["status"] == "retained" for x in rows) and not any("t1_spike" in _codes(x) for x in rows)
    plain = tmp_path / "plain"
    assert _cli("plan", str(_synth_edited(tmp_path / "p", None, None)), "-o", str(plain)).returncode == 0
    kept = {x["episode_key"]: x["retained_stop"] - x["retained_start"] for x in _rows(plain)}
    assert {x["episode_key"]: x["retained_stop"] - x["retained_start"] for x in rows} == kept
    v = _validate(out)
    assert v.returncode == 0, v.stdout[-3000:]


def test_an_idle_channel_in_normalised_units_flicking_is_no_spike_for_the_generic_validator(tmp_path):
    """The Piper set's pattern on a LeRobot set someone else wrote: a joint holding at 30.0 (of -100..100)
    flicks by 0.6 now and then; 21 values.spike failures before, for sub-1 % noise."""
    import foreign_lerobot as foreign

    from validator.core import validate

    def normalised(e, st, ac):
        rng = np.random.default_rng(e)
        st *= 100 / max(np.abs(st).max(), 1e-9)
        st[:, 0] = 30.0
        at = rng.choice(np.arange(1, len(st) - 1), len(st) // 8, replace=False)
        st[at, 0] += rng.choice([-0.6, 0.6], len(at))
        ac[:] = st

    ds = foreign.write_v3(tmp_path / "ds", lengths=(120, 100), edit=normalised)
    rep = validate([ds], workers=1)
    assert "values.spike" not in rep.failed_checks() and rep.tallies["values.spike"].checked > 0, [
        f.line() for f in rep.failures
    ]

    def spiked(e, st, ac):
        normalised(e, st, ac)
        st[60, 2] += 300.0  # a corrupt sample: out of the range and straight back

    rep = validate([foreign.write_v3(tmp_path / "spiked", lengths=(120, 100), edit=spiked)], workers=1)
    assert "values.spike" in rep.failed_checks()


@pytest.mark.slow
def test_a_retuned_or_switched_off_spike_check_reaches_the_validator(tmp_path):
    """A contract's tiers reach the validator through meta/canonical.json: `spike_min: 1.0` keeps a 0.52 rad
    excursion, and its own validator passes it; before, `dataengine-validate` failed what the engine wrote."""

    def spike(demo):
        q = demo["obs/left_joint_pos"][()]
        q[80, 1] += 30.0  # degrees: 0.52 rad out and straight back
        demo["obs/left_joint_pos"][...] = q

    def tiers(**kw):
        def edit(doc):
            _no_urdf(doc)  # no FK or limit to see the excursion: the spike check alone
            doc.setdefault("tiers", {}).update(kw)

        return edit

    for name, kw, skipped in (("min", {"spike_min": 1.0}, False), ("off", {"disable": ["t1_spike"]}, True)):
        out = tmp_path / name / "out"
        r = _cli("convert", str(_synth_edited(tmp_path / name, spike, tiers(**kw))), "-o", str(out))
        assert r.returncode == 0, r.stderr
        row = next(x for x in _rows(out) if x["episode_key"] == "episode_000")
        assert row["retained_start"] <= 80 < row["retained_stop"] and "t1_spike" not in _codes(row)
        v = _validate(out)
        assert v.returncode == 0, v.stdout[-3000:]
        assert ("tiers.disable" in v.stdout) == skipped, v.stdout


def test_an_unknown_detector_in_tiers_disable_is_a_contract_error_naming_the_known_ones(tmp_path):
    from dataengine.contract import check_contract_file

    def off(doc):
        doc["tiers"] = {"disable": ["t1_frozn"]}

    (issue,) = check_contract_file(_synth_edited(tmp_path, None, off))
    assert "tiers.disable" in issue.field and "t1_frozn" in issue.message and "t1_frozen" in issue.message, (
        str(issue)
    )
    assert issue.line is not None


@pytest.mark.slow
def test_every_detector_message_says_how_to_retune_or_switch_it_off(tmp_path):
    """The synthetic source's planted defects, every detector finding they raise: each names tiers.disable."""
    from dataengine.contract.thresholds import DETECTORS
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp_path / "s", SynthConfig(fmt="ros1", episodes=6, seed=2, defects=True))
    plan(tmp_path / "s/contract.yaml", tmp_path / "out", workers=1)
    found = [f for r in _rows(tmp_path / "out") for f in json.loads(r["findings"]) if f["code"] in DETECTORS]
    assert {f["code"] for f in found} >= {"t1_frozen", "t2_gap", "t1_gripper_chatter"}, {
        f["code"] for f in found
    }
    assert all(f"tiers.disable: [{f['code']}]" in f["message"] for f in found), [
        f["message"] for f in found if "tiers.disable" not in f["message"]
    ]


@pytest.mark.slow
def test_a_camera_check_disabled_in_the_contract_is_disabled_in_pass_2_and_in_the_validator(tmp_path):
    def black(demo):
        im = demo["obs/primary_image"][()]
        im[90:95] = 0  # five black frames mid-episode
        demo["obs/primary_image"][...] = im

    out = tmp_path / "on"
    r = _cli("convert", str(_synth_edited(tmp_path / "a", black)), "-o", str(out))
    row = next(x for x in _rows(out) if x["episode_key"] == "episode_000")
    assert row["status"] == "rejected" and row["reason"] == "t0_camera_black", (row["reason"], r.stderr)
    assert "tiers.disable: [t0_camera_black]" in json.dumps(json.loads(row["findings"]))

    def disabled(doc):
        doc.setdefault("tiers", {})["disable"] = ["t0_camera_black"]
        # black frames carry no synthetic frame code: not a synthetic source, so video.content is off
        doc["source"]["revision"] = "edited"

    out = tmp_path / "off"
    r = _cli("convert", str(_synth_edited(tmp_path / "b", black, disabled)), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert all(x["status"] == "retained" for x in _rows(out))
    v = _validate(out)
    assert v.returncode == 0 and "switches off its engine detector t0_camera_black" in v.stdout, v.stdout[
        -3000:
    ]
