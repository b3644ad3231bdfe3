"""Planted defects for the validator's mutation suite: each takes a copy of a valid converted dataset and
breaks exactly one thing.

Most defects are planted the way an engine bug would produce them: the wrong values are written, and then
the manifest's sha256 records and meta/stats.json are brought up to date with them (`restamp`), so only the
check aimed at the defect can see it. The hash and stats defects break exactly those records instead.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import av
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from ondisk import data_file, episodes, row_range, video_file

from dataengine.core.layout import canonical_layout
from dataengine.dataset.stats import compute as engine_stats

LAY = canonical_layout()
EPISODES = "meta/episodes/chunk-000/file-000.parquet"  # one file holds every episode of these small datasets
LISTS = {
    "observation.state": np.float32,
    "action": np.float32,
    "observation.state_mask": bool,
    "action_mask": bool,
}


def _json(p: Path) -> dict:
    return json.loads(p.read_text())


def _columns(t) -> dict:
    cols = {}
    for name in t.column_names:
        c = t.column(name)
        cols[name] = (
            np.stack(c.to_numpy(zero_copy_only=False)).copy() if name in LISTS else c.to_numpy().copy()
        )
    return cols


def _write_columns(path: Path, schema, cols: dict) -> None:
    arrays = []
    for f in schema:
        v = cols[f.name]
        if f.name in LISTS:
            arrays.append(
                pa.FixedSizeListArray.from_arrays(pa.array(v.astype(LISTS[f.name]).ravel()), v.shape[1])
            )
        else:
            arrays.append(pa.array(v, type=f.type))
    pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)


def edit_rows(ds: Path, episode: int, fn: Callable[[dict], None]) -> None:
    """fn edits the episode's rows (numpy columns) in place or by assignment; the rest of its (packed) data
    file stays as it is."""
    path = data_file(ds, episode)
    a, b = row_range(ds, episode)
    t = pq.read_table(path)
    cols = _columns(t)
    part = {k: v[a:b].copy() for k, v in cols.items()}
    fn(part)
    for k, v in part.items():
        cols[k][a:b] = v
    _write_columns(path, t.schema, cols)


def edit_table(path: Path, fn: Callable[[list[dict]], list[dict] | None]) -> None:
    t = pq.read_table(path)
    rows = t.to_pylist()
    new = fn(rows)
    rows = rows if new is None else new
    pq.write_table(pa.Table.from_pylist(rows, schema=t.schema), path)


def edit_json(path: Path, fn: Callable[[dict], None]) -> None:
    d = _json(path)
    fn(d)
    path.write_text(json.dumps(d, indent=1))


def restamp(ds: Path, stats: bool = True) -> None:
    """Bring the manifest's sha256 records and stats.json up to date with the files as they now are."""

    def fix(rows):
        for r in rows:
            if r.get("outputs"):
                outs = json.loads(r["outputs"])
                outs = {f: hashlib.sha256((ds / f).read_bytes()).hexdigest() for f in outs}
                r["outputs"] = json.dumps(outs, sort_keys=True)
        return rows

    edit_table(ds / "meta/manifest.parquet", fix)
    if stats:
        engine_stats(ds)


def first_unmasked(ds: Path, feature: str = "observation.state") -> int:
    prof = next(iter(_json(ds / "meta/canonical.json")["profiles"].values()))
    return int(np.flatnonzero(prof["state_mask" if feature == "observation.state" else "action_mask"])[0])


def _reencode_without(path: Path, drop: int) -> None:
    """The file re-encoded without its frame `drop`; every other frame keeps its time (so the other
    episodes of a packed file are untouched) and is a keyframe. On one SVT-AV1 thread, as the engine's
    workers encode: on SVT-AV1's default threads this flush once hung for good in a CI run (12-25; SVT-AV1
    3.1+ has reported deadlocks), while the engine's one-thread encodes never have."""
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        rate, tb = s.average_rate, s.time_base
        frames = [(f.pts, f.to_ndarray(format="rgb24")) for f in c.decode(s)]
    del frames[drop]
    tmp = path.with_suffix(".tmp.mp4")
    with av.open(str(tmp), "w", format="mp4") as c:
        s = c.add_stream("libsvtav1", rate=rate)
        s.width, s.height, s.pix_fmt = frames[0][1].shape[1], frames[0][1].shape[0], "yuv420p"
        s.time_base = tb
        s.codec_context.time_base = tb
        s.options = {"crf": "30", "preset": "10", "svtav1-params": "lp=1"}
        s.codec_context.gop_size = 1
        for pts, img in frames:
            vf = av.VideoFrame.from_ndarray(img, format="rgb24")
            vf.pts, vf.time_base = pts, tb
            for p in s.encode(vf):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    tmp.replace(path)


def _reencode_with(path: Path, fn) -> None:
    """The file re-encoded with fn(k, rgb) -> rgb applied to every frame; times kept, every frame a keyframe."""
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        rate, tb = s.average_rate, s.time_base
        frames = [(f.pts, f.to_ndarray(format="rgb24")) for f in c.decode(s)]
    frames = [(pts, fn(k, img)) for k, (pts, img) in enumerate(frames)]
    tmp = path.with_suffix(".tmp.mp4")
    with av.open(str(tmp), "w", format="mp4") as c:
        s = c.add_stream("libsvtav1", rate=rate)
        s.width, s.height, s.pix_fmt = frames[0][1].shape[1], frames[0][1].shape[0], "yuv420p"
        s.time_base = tb
        s.codec_context.time_base = tb
        s.options = {"crf": "30", "preset": "10", "svtav1-params": "lp=1"}
        s.codec_context.gop_size = 1
        for pts, img in frames:
            vf = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
            vf.pts, vf.time_base = pts, tb
            for p in s.encode(vf):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    tmp.replace(path)


def _first_view_file(ds: Path) -> Path:
    key = next(k for k, f in _json(ds / "meta/info.json")["features"].items() if f.get("dtype") == "video")
    return video_file(ds, 0, key.rsplit(".", 1)[-1])


def black_frames(ds):
    """Ten black frames in the middle of episode 0's first view (a camera that dropped out)."""
    _reencode_with(_first_view_file(ds), lambda k, img: img * 0 if 20 <= k < 30 else img)
    restamp(ds)


def frozen_camera(ds):
    """Episode 0's first view repeats one picture for 40 frames while the robot moves."""
    held = {}

    def fn(k, img):
        if k == 10:
            held["img"] = img
        return held["img"] if 10 <= k < 50 else img

    _reencode_with(_first_view_file(ds), fn)
    restamp(ds)


# --- the defects -------------------------------------------------------------------------------------------


def nan_unmasked(ds):
    d = first_unmasked(ds)
    edit_rows(ds, 0, lambda c: c["observation.state"].__setitem__((10, d), np.nan))
    restamp(ds)


def nonzero_masked(ds):
    prof = next(iter(_json(ds / "meta/canonical.json")["profiles"].values()))
    d = int(np.flatnonzero(~np.asarray(prof["state_mask"]))[0])
    edit_rows(ds, 0, lambda c: c["observation.state"].__setitem__((5, d), 0.5))
    restamp(ds)


def wrong_total_frames(ds):
    edit_json(ds / "meta/info.json", lambda d: d.__setitem__("total_frames", d["total_frames"] + 1))


def row_range_off_by_one(ds):
    def fn(rows):
        rows[1]["dataset_to_index"] += 1

    edit_table(ds / EPISODES, fn)


def duplicated_index(ds):
    edit_rows(ds, 1, lambda c: c["index"].__setitem__(3, c["index"][2]))
    restamp(ds)


def timestamp_drift(ds):
    def fn(c):
        c["timestamp"] = (c["timestamp"] * 1.001).astype(np.float32)

    edit_rows(ds, 0, fn)
    restamp(ds)


def truncated_video(ds):
    p = video_file(ds, 0, "primary")
    data = p.read_bytes()
    p.write_bytes(data[: int(len(data) * 0.6)])
    restamp(ds)


def dropped_video_frame(ds):
    _reencode_without(video_file(ds, 0, "primary"), 7)  # episode 0 comes first in its file
    restamp(ds)


def swapped_video_files(ds):
    a, b = video_file(ds, 0, "primary"), video_file(ds, 1, "primary")
    tmp = a.with_suffix(".swap")
    a.rename(tmp)
    b.rename(a)
    tmp.rename(b)


def swapped_views(ds):
    a, b = video_file(ds, 0, "primary"), video_file(ds, 0, "wrist_left")
    tmp = a.with_suffix(".swap")
    a.rename(tmp)
    b.rename(a)
    tmp.rename(b)
    restamp(ds)


def _rot_arm(ds) -> str:
    prof = next(iter(_json(ds / "meta/canonical.json")["profiles"].values()))
    for arm in ("left", "right"):
        if prof["state_mask"][LAY.slice(f"{arm}.eef_rot6d").start]:
            return arm
    raise ValueError("no rotation slots in this dataset")


def non_orthonormal_6d(ds):
    sl = LAY.slice(f"{_rot_arm(ds)}.eef_rot6d")

    def fn(c):
        c["observation.state"][10:20, sl.start : sl.start + 3] *= 1.05

    edit_rows(ds, 0, fn)
    restamp(ds)


def reflection(ds):
    """R -> [-a1, a2, a1 x a2]: a det = -1 matrix; its 6-D columns stay orthonormal, so it shows as a 180 deg
    jump where it starts and ends."""
    sl = LAY.slice(f"{_rot_arm(ds)}.eef_rot6d")

    def fn(c):
        c["observation.state"][30:60, sl.start : sl.start + 3] *= -1

    edit_rows(ds, 0, fn)
    restamp(ds)


def mask_differs(ds):
    d = first_unmasked(ds)

    def fn(c):
        c["observation.state_mask"][:, d] = False
        c["observation.state"][:, d] = 0.0

    edit_rows(ds, 1 if len(episodes(ds)) > 1 else 0, fn)
    restamp(ds)


def stale_stats(ds):
    """stats.json of the dataset as it was before its last episode was written."""
    tmp = ds.parent / (ds.name + "_stale")
    shutil.copytree(ds, tmp)
    last = len(episodes(tmp)) - 1
    path, (a, b) = data_file(tmp, last), row_range(tmp, last)
    t = pq.read_table(path)
    pq.write_table(pa.concat_tables([t.slice(0, a), t.slice(b)]), path)

    def drop_last(rows):
        return rows[:-1]

    edit_table(tmp / EPISODES, drop_last)
    engine_stats(tmp)
    shutil.copy(tmp / "meta/stats.json", ds / "meta/stats.json")
    shutil.rmtree(tmp)


def stale_episode_stats(ds):
    """One episode's own mean in meta/episodes left from before a value changed."""
    d = first_unmasked(ds)

    def fn(rows):
        rows[0]["stats/observation.state/mean"][d] += 0.01

    edit_table(ds / EPISODES, fn)


def episode_not_in_manifest(ds):
    def fn(rows):
        i = next(k for k, r in enumerate(rows) if r["status"] == "retained")
        return rows[:i] + rows[i + 1 :]

    edit_table(ds / "meta/manifest.parquet", fn)


def sha256_mismatch(ds):
    """The manifest records another hash than the file has (one hex digit differs)."""

    def fn(rows):
        r = next(r for r in rows if r.get("outputs"))
        outs = json.loads(r["outputs"])
        f = sorted(outs)[0]
        outs[f] = ("0" if outs[f][0] != "0" else "1") + outs[f][1:]
        r["outputs"] = json.dumps(outs, sort_keys=True)

    edit_table(ds / "meta/manifest.parquet", fn)


def gripper_out_of_range(ds):
    prof = next(iter(_json(ds / "meta/canonical.json")["profiles"].values()))
    g = next(
        LAY.slice(f"{a}.gripper").start
        for a in ("left", "right")
        if prof["state_mask"][LAY.slice(f"{a}.gripper").start]
    )
    edit_rows(ds, 0, lambda c: c["observation.state"].__setitem__((12, g), 1.3))
    restamp(ds)


def joint_beyond_limit(ds):
    slot, upper = _first_limited_joint(ds)
    edit_rows(ds, 0, lambda c: c["observation.state"].__setitem__((15, slot), upper + 0.5))
    restamp(ds)


def _first_limited_joint(ds) -> tuple[int, float]:
    from xml.etree import ElementTree as ET

    import yaml

    contract = yaml.safe_load((ds / "meta/contract.yaml").read_text())
    limits = {}
    for j in ET.parse(ds / "meta/robot.urdf").getroot().iter("joint"):
        lim = j.find("limit")
        if j.get("type") == "revolute" and lim is not None and lim.get("upper"):
            limits[j.get("name")] = float(lim.get("upper"))
    for f in contract["fields"]:
        if f["kind"] == "joints" and f["role"] == "state":
            names = f.get("urdf_joints") or f["select"].get("names") or []
            seg = LAY.segment(f["target"])
            for k, n in enumerate(names):
                if n in limits:
                    return seg.start + f.get("offset", 0) + k, limits[n]
    raise ValueError("no limited joint mapped")


def corrupt_parquet_footer(ds):
    p = data_file(ds, 0)
    data = bytearray(p.read_bytes())
    data[-8:-4] = b"\xff\xff\xff\x7f"  # footer length
    p.write_bytes(bytes(data))
    restamp_hash_only(ds)


def restamp_hash_only(ds):
    def fix(rows):
        for r in rows:
            if r.get("outputs"):
                outs = json.loads(r["outputs"])
                r["outputs"] = json.dumps(
                    {f: hashlib.sha256((ds / f).read_bytes()).hexdigest() for f in outs}, sort_keys=True
                )
        return rows

    edit_table(ds / "meta/manifest.parquet", fix)


def missing_meta_file(ds):
    (ds / "meta/tasks.parquet").unlink()


def unmapped_slot_unmasked(ds):
    d = LAY.slice("body.torso").start

    def fn(c):
        c["observation.state_mask"][:, d] = True
        c["observation.state"][:, d] = 0.1

    for e in range(len(episodes(ds))):
        edit_rows(ds, e, fn)
    edit_json(
        ds / "meta/canonical.json",
        lambda j: next(iter(j["profiles"].values()))["state_mask"].__setitem__(d, True),
    )
    restamp(ds)


def control_mode_violation(ds):
    """Joint-supervised source whose action also claims to supervise the EEF slots."""
    prof = next(iter(_json(ds / "meta/canonical.json")["profiles"].values()))
    sup = prof["control"]["supervision"]
    seg = "left.eef_pos" if sup == "joint" else "left.joints"
    d = LAY.slice(seg).start

    def fn(c):
        c["action_mask"][:, d] = True
        c["action"][:, d] = 0.1

    for e in range(len(episodes(ds))):
        edit_rows(ds, e, fn)
    edit_json(
        ds / "meta/canonical.json",
        lambda j: next(iter(j["profiles"].values()))["action_mask"].__setitem__(d, True),
    )
    restamp(ds)


def source_time_backwards(ds):
    edit_rows(ds, 0, lambda c: c["source_timestamp_ns"].__setitem__(20, c["source_timestamp_ns"][19] - 1))
    restamp(ds)


def source_time_gap(ds):
    def fn(c):
        c["source_timestamp_ns"][50:] += 1_000_000_000

    edit_rows(ds, 0, fn)
    restamp(ds)


def wrong_resolution(ds):
    def fn(d):
        for f in d["features"].values():
            if f.get("dtype") == "video":
                f["shape"] = [f["shape"][0] // 2, f["shape"][1] // 2, 3]
                f["info"]["video.height"], f["info"]["video.width"] = f["shape"][0], f["shape"][1]

    edit_json(ds / "meta/info.json", fn)


def _edit_video_info(ds, edit):
    def fn(d):
        for f in d["features"].values():
            if f.get("dtype") == "video":
                edit(f["info"])

    edit_json(ds / "meta/info.json", fn)


def keyframes_rarer_than_stated(ds):
    """info.json says a keyframe every frame (video.g 1); the encode has one every 2."""
    _edit_video_info(ds, lambda i: i.__setitem__("video.g", 1))


def copy_with_invented_settings(ds):
    """Every view called a stream copy while info.json keeps the encoder's settings for it."""
    _edit_video_info(ds, lambda i: i.__setitem__("video.copied", True))


def wrong_pix_fmt(ds):
    _edit_video_info(ds, lambda i: i.__setitem__("video.pix_fmt", "yuv444p"))


def video_time_offset(ds):
    def fn(rows):
        for k in rows[0]:
            if k.endswith("/from_timestamp") and rows[0][k] is not None:
                rows[0][k] = 0.5

    edit_table(ds / EPISODES, fn)


def wrong_task_index(ds):
    edit_rows(ds, 0, lambda c: c["task_index"].__setitem__(slice(None), 7))
    restamp(ds)


def wrong_codebase_version(ds):
    edit_json(ds / "meta/info.json", lambda d: d.__setitem__("codebase_version", "v2.1"))


def from_timestamp_off_by_one_frame(ds):
    """An episode inside a packed video file placed one frame late (from and to alike)."""
    fps = _json(ds / "meta/info.json")["fps"]
    key = "observation.images.primary"

    def fn(rows):
        rows[1][f"videos/{key}/from_timestamp"] += 1 / fps
        rows[1][f"videos/{key}/to_timestamp"] += 1 / fps

    edit_table(ds / EPISODES, fn)


def rows_swapped_in_packed_file(ds):
    """Episodes 0 and 1 share a data file; their rows are written in the wrong order."""
    path = data_file(ds, 0)
    assert path == data_file(ds, 1), "needs a packed data file"
    (a0, b0), (a1, b1) = row_range(ds, 0), row_range(ds, 1)
    t = pq.read_table(path)
    pq.write_table(
        pa.concat_tables([t.slice(0, a0), t.slice(a1, b1 - a1), t.slice(a0, b0 - a0), t.slice(b1)]), path
    )
    restamp(
        ds, stats=False
    )  # the same rows: stats.json stands (and the engine refuses episodes out of order)


def stray_data_file(ds):
    src = data_file(ds, 0)
    shutil.copy(src, src.parent / "file-999.parquet")


def _moving_slots(ds: Path) -> list[int]:
    """Unmasked state slots that move (joints first): where a motion defect is planted."""
    t = pq.read_table(data_file(ds, 0))
    c = _columns(t)
    a, b = row_range(ds, 0)
    st, mask = c["observation.state"][a:b], c["observation.state_mask"][a]
    kinds = ("joints", "hand", "torso", "head", "lift", "eef_pos")
    slots = [d for k in kinds for s in LAY.segments if s.kind == k for d in range(s.start, s.stop)]
    return [d for d in slots if mask[d] and np.ptp(st[:, d]) > 1e-2]


def state_frozen_mid_episode(ds):
    """Every state slot stuck at one frame's values for 2.5 s in the middle while the action goes on (a
    stale driver; the engine's tiers.frozen_max_s is 2 s)."""
    frames = int(2.5 * _json(ds / "meta/info.json")["fps"])

    def fn(c):
        n = len(c["frame_index"])
        a = n // 2 - frames // 2
        st = c["observation.state"]
        st[a : a + frames] = st[a]
        c["observation.state"] = st

    edit_rows(ds, 0, fn)
    restamp(ds)


def one_frame_spike(ds):
    """A single frame of one moving joint 0.5 rad (or m) away from both its neighbours, inside the limits."""
    d = _moving_slots(ds)[0]

    def fn(c):
        k = len(c["frame_index"]) // 2
        st = c["observation.state"]
        st[k, d] = (st[k - 1, d] + st[k + 1, d]) / 2 + 0.5
        c["observation.state"] = st

    edit_rows(ds, 0, fn)
    restamp(ds)


def action_frozen(ds):
    """One action slot whose state moves is held at its first value for the whole episode."""
    t = pq.read_table(data_file(ds, 0))
    am = _columns(t)["action_mask"][row_range(ds, 0)[0]]
    d = next(d for d in _moving_slots(ds) if am[d])

    def fn(c):
        ac = c["action"]
        ac[:, d] = ac[0, d]
        c["action"] = ac

    edit_rows(ds, 0, fn)
    restamp(ds)


def action_lags_the_state(ds):
    """Joint targets written 5 frames late: action[t] = state[t - 5] where the contract says they lead."""

    def fn(c):
        st, ac = c["observation.state"], c["action"]
        joints = [d for s in LAY.segments if s.kind == "joints" for d in range(s.start, s.stop)]
        am = c["action_mask"][0]
        for d in joints:
            if am[d]:
                ac[5:, d] = st[:-5, d]
                ac[:5, d] = st[0, d]
        c["action"] = ac

    edit_rows(ds, 0, fn)
    restamp(ds)


def joint_targets_in_degrees(ds):
    """Every joint target written 57.3 times too large (degrees under a state in radians): each still
    follows its own joint, on another scale."""

    def fn(c):
        ac = c["action"]
        am = c["action_mask"][0]
        for d in (d for s in LAY.segments if s.kind == "joints" for d in range(s.start, s.stop) if am[d]):
            ac[:, d] = np.degrees(ac[:, d])
        c["action"] = ac

    edit_rows(ds, 0, fn)
    restamp(ds)


def joint_targets_swapped(ds):
    """The two most-moving joints' targets in each other's columns (a select in another order): in range,
    moving like joints, only not like their own."""

    def fn(c):
        st, ac = c["observation.state"], c["action"]
        am = c["action_mask"][0]
        joints = [d for s in LAY.segments if s.kind == "joints" for d in range(s.start, s.stop) if am[d]]
        d1, d2 = sorted(joints, key=lambda d: np.ptp(st[:, d]))[-2:]
        ac[:, [d1, d2]] = ac[:, [d2, d1]]
        c["action"] = ac

    edit_rows(ds, 0, fn)
    restamp(ds)


def duplicate_episode(ds):
    """One episode's state and action replaced by another's of the same length (a source episode listed
    twice); a base without two episodes of one length cannot hold this defect."""
    import pytest

    lengths = [e["length"] for e in episodes(ds)]
    pair = next(
        ((a, b) for a in range(len(lengths)) for b in range(a + 1, len(lengths)) if lengths[a] == lengths[b]),
        None,
    )
    if pair is None:
        pytest.skip(f"no two episodes of one length ({lengths})")
    a, b = pair
    t = pq.read_table(data_file(ds, a))
    ra = row_range(ds, a)
    copy = {k: _columns(t)[k][ra[0] : ra[1]].copy() for k in ("observation.state", "action")}

    def fn(c):
        for k, v in copy.items():
            c[k] = v

    edit_rows(ds, b, fn)
    restamp(ds)


@dataclass(frozen=True)
class Mutant:
    name: str
    plant: Callable[[Path], None]
    expect: str  # the check that must catch it
    also: tuple[str, ...] = ()  # other checks the same defect legitimately trips
    needs: tuple[
        str, ...
    ] = ()  # what the base must have: video, encoded (our AV1), rotation, urdf, gripper, episodes2


MUTANTS = [
    Mutant("nan in an unmasked slot", nan_unmasked, "values.finite"),
    Mutant("non-zero value in a masked slot", nonzero_masked, "values.masked_zero"),
    Mutant("wrong total_frames", wrong_total_frames, "schema.counts"),
    Mutant("episode row range off by one", row_range_off_by_one, "schema.counts", needs=("episodes2",)),
    Mutant("duplicated index", duplicated_index, "schema.index", needs=("episodes2",)),
    Mutant("timestamp drift", timestamp_drift, "time.timestamp"),
    Mutant("truncated video", truncated_video, "video.open", ("video.frames",), needs=("video",)),
    Mutant(
        "video with one frame dropped",
        dropped_video_frame,
        "video.frames",
        ("video.content", "video.pts", "video.seek"),
        needs=("video",),
    ),
    Mutant(
        "video files of two episodes swapped",
        swapped_video_files,
        "manifest.sha256",
        ("video.frames", "video.content", "video.seek", "video.span"),
        needs=("video", "episodes2", "unpacked"),
    ),
    Mutant(
        "packed: from_timestamp off by one frame",
        from_timestamp_off_by_one_frame,
        "video.span",
        ("video.content", "video.seek", "video.frames"),
        needs=("video", "episodes2", "packed"),
    ),
    Mutant(
        "packed: two episodes' rows swapped in one parquet",
        rows_swapped_in_packed_file,
        "schema.index",
        # episode 0's place holds episode 1's rows: its own statistics in meta/episodes no longer match
        ("time.source_monotonic", "time.gap", "rot.continuity", "schema.counts", "stats.match"),
        needs=("episodes2", "packed"),
    ),
    Mutant("views of one episode swapped", swapped_views, "video.content", needs=("video", "synthetic")),
    Mutant(
        "info.json: keyframes rarer than video.g",
        keyframes_rarer_than_stated,
        "video.encoder",
        needs=("video", "encoded"),
    ),
    Mutant(
        "info.json: a stream copy with encoder settings",
        copy_with_invented_settings,
        "video.encoder",
        needs=("video", "encoded"),
    ),
    Mutant("info.json: another pix_fmt", wrong_pix_fmt, "video.encoder", needs=("video",)),
    Mutant(
        "non-orthonormal 6-D", non_orthonormal_6d, "rot.orthonormal", ("rot.continuity",), needs=("rotation",)
    ),
    Mutant("reflection (det = -1)", reflection, "rot.continuity", needs=("rotation",)),
    Mutant("mask differs from the profile", mask_differs, "contract.mask_profile"),
    Mutant("stale stats.json", stale_stats, "stats.match", needs=("episodes2",)),
    Mutant("stale per-episode stats in meta/episodes", stale_episode_stats, "stats.match"),
    Mutant("episode on disk missing from the manifest", episode_not_in_manifest, "manifest.episodes"),
    Mutant("sha256 mismatch", sha256_mismatch, "manifest.sha256"),
    Mutant("gripper outside [0, 1]", gripper_out_of_range, "contract.gripper_range", needs=("gripper",)),
    Mutant(  # one frame past the limit is also a one-frame spike
        "joint beyond its URDF limit",
        joint_beyond_limit,
        "contract.joint_limits",
        ("values.spike",),
        needs=("urdf",),
    ),
    Mutant("corrupt parquet footer", corrupt_parquet_footer, "schema.parquet"),
    Mutant("missing meta file", missing_meta_file, "meta.files", ("schema.counts", "schema.index")),
    Mutant("unmapped slot unmasked", unmapped_slot_unmasked, "contract.slots"),
    Mutant(
        "action supervises what the control mode does not",
        control_mode_violation,
        "contract.control_mode",
        ("contract.slots", "values.action_frozen"),  # the EEF targets it claims are constant
    ),
    Mutant("source time goes backwards", source_time_backwards, "time.source_monotonic"),
    Mutant("gap in source time", source_time_gap, "time.gap"),
    Mutant("declared resolution wrong", wrong_resolution, "video.resolution", needs=("video",)),
    Mutant(
        "video time offset",
        video_time_offset,
        "video.span",
        ("video.pts", "video.seek", "video.frames", "video.content"),
        needs=("video",),
    ),
    Mutant("task_index not in tasks", wrong_task_index, "schema.index"),
    Mutant("wrong codebase_version", wrong_codebase_version, "schema.info"),
    Mutant("file on disk no episode owns", stray_data_file, "manifest.episodes"),
    # motion defects the community's validators catch (and one nobody did)
    Mutant(
        "whole state frozen for 2.5 s mid-episode",
        state_frozen_mid_episode,
        "values.state_frozen",
        ("values.spike", "values.action_lag", "rot.continuity"),
    ),
    Mutant(
        "black frames in a camera",
        black_frames,
        "video.black",
        ("video.content", "video.frozen"),
        needs=("video",),
    ),
    Mutant(
        "a camera frozen while the robot moves",
        frozen_camera,
        "video.frozen",
        ("video.content",),
        needs=("video",),
    ),
    Mutant(
        "one episode an exact copy of another",
        duplicate_episode,
        "values.duplicate_episode",
        needs=("episodes2",),
    ),
    Mutant(
        "a one-frame spike inside the limits", one_frame_spike, "values.spike", ("contract.joint_limits",)
    ),
    Mutant(
        "an action slot frozen for the whole episode",
        action_frozen,
        "values.action_frozen",
        ("values.action_lag",),
    ),
    Mutant(
        "joint targets trailing the state by 5 frames",
        action_lags_the_state,
        "values.action_lag",
        needs=("joints",),
    ),
    Mutant(
        "two joints' targets in each other's columns",
        joint_targets_swapped,
        "values.action_swap",
        needs=("joints",),
    ),
    Mutant(  # beyond the URDF limits too, where the dataset carries one; the validator once said action_swap
        "joint targets in degrees over a state in radians",
        joint_targets_in_degrees,
        "values.action_scale",
        ("contract.joint_limits", "values.action_lag", "values.spike"),
        needs=("joints",),
    ),
]
