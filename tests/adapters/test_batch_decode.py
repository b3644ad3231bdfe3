"""The fixed-layout batch decoder gives exactly what rosbags' per-message deserialisation gives, and it
steps aside whenever the layout is not provably fixed."""

import numpy as np
import pytest

import adapters.ros as ros
from adapters import batch_decode
from adapters.types import EpisodeRef, FieldRequest, StreamRequest
from dataengine.contract import load_contract
from dataengine.episode import sources
from dataengine.synth import SynthConfig, write_synthetic

pytestmark = pytest.mark.slow  # minutes of conversion or training: make test-fast leaves it out


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bd")
    for fmt in ("ros1", "ros2-mcap"):
        write_synthetic(root / fmt, SynthConfig(fmt=fmt, episodes=4, seed=2, defects=True))
    return root


@pytest.mark.parametrize("fmt", ["ros1", "ros2-mcap"])
def test_batch_and_per_message_paths_agree(bags, fmt, monkeypatch):
    lc = load_contract(bags / fmt / "contract.yaml")
    ref = sources.list_episodes(lc).refs[0]  # carries the NaN burst, the jump back and the gap
    calls = []
    real = batch_decode.decode
    monkeypatch.setattr(batch_decode, "decode", lambda *a, **k: calls.append(r := real(*a, **k)) or r)
    fast = sources.read_episode(lc, ref)
    # every numeric stream took the fast path; the one text stream (the instruction) did not
    assert len(calls) == 9 and sum(c is not None for c in calls) == 8
    monkeypatch.setattr(batch_decode, "decode", lambda *a, **k: None)
    slow = sources.read_episode(lc, ref)
    assert fast.streams.keys() == slow.streams.keys()
    for k, s in fast.streams.items():
        t = slow.streams[k]
        assert (s.header_ns is None) == (t.header_ns is None)
        if s.header_ns is not None:
            np.testing.assert_array_equal(s.header_ns, t.header_ns)
        for v in s.values:
            if s.values[v].dtype == object:
                assert list(s.values[v]) == list(t.values[v])
            else:
                np.testing.assert_array_equal(s.values[v], t.values[v])


def _jointstate_bag(path, name_lists, positions):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/js", "sensor_msgs/msg/JointState", typestore=ts)
        for k, (names, pos) in enumerate(zip(name_lists, positions, strict=True)):
            hdr = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=k * 1000), frame_id="base"
            )
            msg = T["sensor_msgs/msg/JointState"](
                header=hdr,
                name=names,
                position=np.array(pos, float),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            w.write(c, 10**9 + k * 1000, ts.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_reordered_names_of_equal_length_are_not_batch_decoded(tmp_path):
    names = [["ja", "jb"]] * 10
    names[6] = ["jb", "ja"]  # same byte length, other order: offsets by index would be wrong
    pos = [[float(k), 100.0 + k] for k in range(10)]
    pos[6] = [106.0, 6.0]
    bag = tmp_path / "bag"
    _jointstate_bag(bag, names, pos)
    ep = ros.read(
        EpisodeRef("ros2-mcap", bag, "bag"),
        [StreamRequest("/js", (FieldRequest("a", "position", names=("ja",)),))],
    )
    assert ep.ok, ep.errors
    np.testing.assert_array_equal(ep.streams["/js"].values["a"][:, 0], np.arange(10.0))


def test_variable_length_messages_fall_back(tmp_path):
    names = [["ja", "jb"]] * 5 + [["ja", "jb", "jc"]] * 5
    pos = [[float(k), 0.0] for k in range(5)] + [[float(k), 0.0, 1.0] for k in range(5, 10)]
    bag = tmp_path / "bag"
    _jointstate_bag(bag, names, pos)
    req = [StreamRequest("/js", (FieldRequest("a", "position", names=("ja",)),))]
    ep = ros.read(EpisodeRef("ros2-mcap", bag, "bag"), req)
    np.testing.assert_array_equal(ep.streams["/js"].values["a"][:, 0], np.arange(10.0))


def test_a_layout_found_in_one_bag_is_reused_only_for_the_same_name_list(tmp_path, monkeypatch):
    """Layouts are cached across episodes; a second bag of the same type and byte length whose name list
    is another order must get its own offsets (read by name, not by the first bag's index)."""
    monkeypatch.setattr(batch_decode, "_LAYOUTS", {})
    req = [StreamRequest("/js", (FieldRequest("a", "position", names=("ja",)),))]
    pos = [[float(k), 100.0 + k] for k in range(10)]
    for name, names in (("first", ["ja", "jb"]), ("same", ["ja", "jb"]), ("swapped", ["jb", "ja"])):
        _jointstate_bag(tmp_path / name, [names] * 10, pos)
    found = []
    real = batch_decode._find_layout
    monkeypatch.setattr(batch_decode, "_find_layout", lambda *a: found.append(a[2]) or real(*a))
    got = {}
    for name in ("first", "same", "swapped"):
        ep = ros.read(EpisodeRef("ros2-mcap", tmp_path / name, "bag"), req)
        assert ep.ok, ep.errors
        got[name] = ep.streams["/js"].values["a"][:, 0]
    assert len(found) == 2  # "same" reused the first bag's layout; "swapped" found its own
    np.testing.assert_array_equal(got["first"], np.arange(10.0))
    np.testing.assert_array_equal(got["same"], np.arange(10.0))
    np.testing.assert_array_equal(got["swapped"], 100.0 + np.arange(10.0))
