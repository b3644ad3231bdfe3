"""Episodes in rerun: .rrd files read back with rerun.chunk.RrdReader; entity paths and rows per timeline."""

import json
import socket

import numpy as np
import pyarrow as pa
import pytest

from dataengine.core.layout import canonical_layout
from dataengine.readers.view import from_dataset, from_source, record, start_server

LAY = canonical_layout()


def _read(path):
    from rerun.chunk import RrdReader

    rd = RrdReader(str(path))
    rows, batches = {}, {}
    for ch in rd.stream():
        rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
        batches.setdefault(ch.entity_path, []).append(ch.to_record_batch())
    return rd.store().schema(), rows, batches


def _save(v, path):
    rec = record(v, path)
    rec.flush()
    rec.disconnect()
    return _read(path)


def test_converted_episode(synth_dataset, tmp_path):
    v = from_dataset(synth_dataset, 1)
    n = len(v.state)
    schema, rows, batches = _save(v, tmp_path / "ep.rrd")
    assert {"frame", "time", "source_frame"} <= {c.name for c in schema.index_columns()}
    for view in ("primary", "wrist_left", "wrist_right"):  # asset (static) + one frame reference per row
        assert rows[f"/cameras/{view}"] == n + 1
    # the packed file holds every episode: the asset is episode 1's frames alone, stream-copied, from 0
    import io

    import av
    import ondisk

    from dataengine.synth.pattern import decode_frame

    with av.open(io.BytesIO(v.videos["primary"])) as c:
        got = list(c.decode(c.streams.video[0]))
    want, _ = ondisk.episode_frames(synth_dataset, 1, "primary")
    assert len(got) == len(want) == n and float(got[0].time) == 0.0
    codes = [decode_frame(f.to_ndarray(format="rgb24")) for f in got]
    assert codes == [decode_frame(f.to_ndarray(format="rgb24")) for f in want]
    state_slots = {f"/slots/{p}/state" for p in _slot_paths(v.state_mask)}
    action_slots = {f"/slots/{p}/action" for p in _slot_paths(v.action_mask)}
    assert state_slots and action_slots
    assert {p for p in rows if p.endswith("/state")} == state_slots
    assert {p for p in rows if p.endswith("/action")} == action_slots
    assert all(rows[p] == n for p in state_slots | action_slots)
    assert "/slots/left/eef_pos/x/state" in state_slots and "/slots/body/base_vel/wz/action" in action_slots
    for e in ("/world/base", "/world/base/left_eef", "/world/base/right_eef"):
        assert rows[e] == n
    assert rows["/world/base/left_eef_path"] == 1
    joints = [p for p in rows if p.startswith("/robot/joints/left_joint")]  # the URDF, driven by the state
    assert joints and all(rows[p] == n for p in joints)
    # its root link hangs below the base entity's frame, so the model moves with the base pose
    mount = batches["/robot/mount"][0]
    frames = {c: mount.column(c).to_pylist() for c in mount.schema.names if "frame" in c.lower()}
    flat = {str(x) for col in frames.values() for x in col}
    assert any("tf#/world/base" in x for x in flat), frames
    texts = [t for b in batches["/decisions"] for t in b.column("TextLog:text").to_pylist()]
    flat = " ".join(x for t in texts for x in t)
    assert f"retained {v.retained[0]}..{v.retained[1]}" in flat
    # the time timeline is a duration since the first row, not a wall-clock timestamp
    b = batches["/slots/left/eef_pos/x/state"][0]
    assert pa.types.is_duration(b.schema.field("time").type)
    src = b.column("source_frame").to_numpy()
    assert src[0] == v.retained[0] and len(src) == n
    values = np.concatenate([np.asarray(x, dtype=float) for x in b.column(b.schema.names[-1]).to_pylist()])
    np.testing.assert_allclose(values, v.state[:, LAY.slice("left.eef_pos").start], rtol=1e-6)


def _slot_paths(mask):
    out = []
    for s in LAY.segments:
        for k in range(s.size):
            if mask[s.start + k]:
                out.append(s.name.replace(".", "/") + "/" + (s.components[k] if s.components else str(k)))
    return out


@pytest.mark.slow
def test_source_episode_shows_why_frames_are_cut(tmp_path):
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp_path / "s", SynthConfig(fmt="ros2-mcap", episodes=4, seed=3, defects=True))
    truth = json.loads((tmp_path / "s" / "truth.json").read_text())
    k = next(i for i, e in enumerate(truth["episodes"]) if "gap" in e["defects"])
    v = from_source(tmp_path / "s" / "contract.yaml", None, k)
    assert len(v.state) == v.source_total == 250  # every source step, cut or not
    schema, rows, batches = _save(v, tmp_path / "src.rrd")
    gap = next(f for f in v.findings if f["code"] == "t2_gap")
    texts = " ".join(
        x for b in batches["/decisions"] for t in b.column("TextLog:text").to_pylist() for x in t
    )
    assert "t2_gap" in texts and f"frames {gap['intervals'][0][0]}..{gap['intervals'][0][1]}" in texts
    b = batches["/decisions/frames/t2_gap"][0]
    y = np.concatenate([np.asarray(x) for x in b.column(b.schema.names[-1]).to_pylist()])
    a, e = gap["intervals"][0]
    assert y[a:e].min() == 1 and y[:a].max() == 0
    assert rows["/cameras/primary"] > 200  # decoded source frames, one per row with a camera frame


def test_serve_binds_localhost_only(synth_dataset, tmp_path):
    v = from_dataset(synth_dataset, 0)
    _save(v, tmp_path / "ep.rrd")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = start_server(tmp_path / "ep.rrd", port)
    try:
        listening = [
            line.split()[1]
            for line in open("/proc/net/tcp").read().splitlines()[1:]
            if line.split()[3] == "0A"
        ]
        ours = [addr for addr in listening if int(addr.split(":")[1], 16) == port]
        assert ours and all(addr.split(":")[0] == "0100007F" for addr in ours), ours
    finally:
        del server


def test_view_errors_name_the_problem(synth_dataset):
    from dataengine.base.errors import EngineError

    with pytest.raises(EngineError, match="no episode 99"):
        from_dataset(synth_dataset, 99)


def test_package_meshes_of_the_example_robot_data_wheel_are_found(synth_dataset, tmp_path, monkeypatch):
    """A URDF whose meshes are package://example-robot-data/... (the Panda) is drawn with them."""
    import shutil

    from dataengine.core.kinematics import example_robot_data_root

    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    d = tmp_path / "d"
    shutil.copytree(synth_dataset, d)
    shutil.copy(
        example_robot_data_root() / "panda_description" / "urdf" / "panda.urdf", d / "meta" / "robot.urdf"
    )
    _, _, batches = _save(from_dataset(d, 0), tmp_path / "ep.rrd")
    kinds = {
        c.split(":")[0]
        for p, bs in batches.items()
        if p.startswith("/robot")
        for b in bs
        for c in b.schema.names
    }
    assert "Asset3D" in kinds, kinds


def test_a_urdf_whose_meshes_do_not_resolve_is_drawn_as_lines_and_said_once(
    synth_dataset, tmp_path, monkeypatch, shared_data
):
    """The PiPER URDF's meshes are package://piper_description/..., which nothing here provides."""
    import shutil

    from dataengine.readers.view import unresolved_meshes

    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    d = tmp_path / "d"
    shutil.copytree(synth_dataset, d)
    shutil.copy(shared_data / "urdf/piper/piper_description.urdf", d / "meta" / "robot.urdf")
    missing, total = unresolved_meshes(d / "meta" / "robot.urdf")
    assert total > 0 and len(missing) == total and missing[0].startswith("package://piper_description/")
    v = from_dataset(d, 0)
    _, rows, batches = _save(v, tmp_path / "ep.rrd")
    (note,) = v.notes
    assert f"{total} of {total} meshes do not resolve" in note and "lines between joint frames" in note
    skeleton = [p for p in rows if p.startswith("/robot/skeleton/")]
    assert len(skeleton) >= 6, sorted(rows)
    texts = [x for b in batches["/decisions"] for t in b.column("TextLog:text").to_pylist() for x in t]
    assert sum("meshes do not resolve" in t for t in texts) == 1
    # once resolvable (a package directory named after it encloses the URDF), no lines and no note
    pkg = tmp_path / "piper_description"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    for m in missing:
        (pkg / m[len("package://piper_description/") :]).write_bytes(b"solid empty\nendsolid empty\n")
    shutil.copy(shared_data / "urdf/piper/piper_description.urdf", pkg / "urdf" / "piper.urdf")
    assert unresolved_meshes(pkg / "urdf" / "piper.urdf") == ([], total)


def test_the_cli_says_once_that_meshes_do_not_resolve(synth_dataset, tmp_path, monkeypatch, shared_data):
    import shutil
    import subprocess
    import sys

    d = tmp_path / "d"
    shutil.copytree(synth_dataset, d)
    shutil.copy(shared_data / "urdf/piper/piper_description.urdf", d / "meta" / "robot.urdf")
    env = {k: v for k, v in __import__("os").environ.items() if k != "AMENT_PREFIX_PATH"}
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "view", str(d), "--save", str(tmp_path / "v.rrd")],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("meshes do not resolve") == 1, r.stderr
