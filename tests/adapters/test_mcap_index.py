"""The indexed MCAP reader gives exactly what rosbags gives, and steps aside for files it cannot index."""

import dataclasses
import shutil

import numpy as np
import pytest

from adapters import mcap_index, ros
from adapters.types import EpisodeRef, FieldRequest, ReadOptions, StreamRequest
from dataengine.contract import load_contract
from dataengine.episode import sources
from dataengine.synth import SynthConfig, write_synthetic


def assert_same_episode(a, b):
    assert a.errors == b.errors
    assert a.streams.keys() == b.streams.keys() and a.images.keys() == b.images.keys()
    for k, s in a.streams.items():
        t = b.streams[k]
        assert s.msgtype == t.msgtype
        np.testing.assert_array_equal(s.recv_ns, t.recv_ns)
        assert (s.header_ns is None) == (t.header_ns is None)
        if s.header_ns is not None:
            np.testing.assert_array_equal(s.header_ns, t.header_ns)
        assert s.values.keys() == t.values.keys()
        for v in s.values:
            if s.values[v].dtype == object:
                assert list(s.values[v]) == list(t.values[v])
            else:
                np.testing.assert_array_equal(s.values[v], t.values[v])
    for k, im in a.images.items():
        other = b.images[k]
        np.testing.assert_array_equal(im.recv_ns, other.recv_ns)
        np.testing.assert_array_equal(im.header_ns, other.header_ns)
        assert im.frames == other.frames


@pytest.fixture(scope="module")
def synth(tmp_path_factory):
    root = tmp_path_factory.mktemp("mcap_index")
    write_synthetic(root / "src", SynthConfig(fmt="ros2-mcap", episodes=4, seed=5, defects=True))
    lc = load_contract(root / "src" / "contract.yaml", semantic=False)
    return root, lc, sources.list_episodes(lc).refs, sources.stream_requests(lc.contract)


def _both(ref, requests, keep_bytes):
    opts = ReadOptions(keep_image_bytes=keep_bytes)
    fast = ros.read(ref, requests, opts)
    slow = ros.read(ref, requests, dataclasses.replace(opts, indexed_mcap=False))
    return fast, slow


@pytest.mark.parametrize("keep_bytes", [False, True])
def test_synthetic_episodes_read_identically(synth, keep_bytes):
    _, _, refs, requests = synth
    for ref in refs:
        fast, slow = _both(ref, requests, keep_bytes)
        assert_same_episode(fast, slow)  # errors included
        if ref.episode_id in ("episode_002", "episode_003"):  # language topic missing; truncated file
            assert not fast.ok and "reader" not in fast.metadata  # rosbags read them and named the problem
            continue
        assert fast.ok, fast.errors
        assert fast.metadata["reader"] == "mcap-index" and "reader" not in slow.metadata
        if keep_bytes:  # pass 2 gets the JPEG bytes themselves
            assert all(f.data[:2] == b"\xff\xd8" for im in fast.images.values() for f in im.frames)
        else:
            assert all(f.data is None for im in fast.images.values() for f in im.frames)


def _rewrite(src, dst, **writer_options):
    """Copy an MCAP file record by record with another writer configuration."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f, open(dst, "wb") as out:
        r = make_reader(f)
        w = Writer(out, **writer_options)
        w.start(profile="ros2", library="tests")
        schemas, channels = {}, {}
        for schema, channel, msg in r.iter_messages(log_time_order=False):
            if schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(
                    channel.topic, channel.message_encoding, schemas[schema.id], channel.metadata
                )
            w.add_message(channels[channel.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        w.finish()


@pytest.mark.parametrize(
    "variant,indexed",
    [("zstd", True), ("lz4", True), ("small_chunks", True), ("no_index", False), ("no_chunks", False)],
)
def test_writer_variants(synth, tmp_path, variant, indexed):
    from mcap.writer import CompressionType, IndexType

    root, _, refs, requests = synth
    src = next(refs[0].source.glob("*.mcap"))
    options = {
        "zstd": dict(compression=CompressionType.ZSTD),
        "lz4": dict(compression=CompressionType.LZ4),
        "small_chunks": dict(compression=CompressionType.NONE, chunk_size=4096),
        "no_index": dict(index_types=IndexType.NONE),
        "no_chunks": dict(use_chunking=False),
    }[variant]
    dst = tmp_path / f"{variant}.mcap"
    _rewrite(src, dst, **options)
    ref = EpisodeRef("mcap", dst, variant)
    fast, slow = _both(ref, requests, keep_bytes=False)
    assert fast.ok, fast.errors
    assert (fast.metadata.get("reader") == "mcap-index") is indexed
    assert_same_episode(fast, slow)
    # the fixture's own episode (a ROS 2 bag directory) reads the same values as the rewritten file
    original = ros.read(refs[0], requests)
    for k, s in original.streams.items():
        for v in s.values:
            if s.values[v].dtype != object:
                np.testing.assert_array_equal(s.values[v], fast.streams[k].values[v])


def test_damaged_message_index_falls_back_to_rosbags(synth, tmp_path):
    from mcap.reader import make_reader

    root, _, refs, requests = synth
    d = tmp_path / "bag"
    shutil.copytree(refs[0].source, d)
    f = next(d.glob("*.mcap"))
    with open(f, "rb") as fh:
        ci = make_reader(fh).get_summary().chunk_indexes[0]
    data = bytearray(f.read_bytes())
    off = next(iter(ci.message_index_offsets.values()))
    data[off] = 0x00  # no longer a MessageIndex record
    f.write_bytes(bytes(data))
    assert mcap_index.read([f]) is None
    ep = ros.read(EpisodeRef("ros2-mcap", d, "damaged"), requests)
    assert ep.ok and "reader" not in ep.metadata  # rosbags read it: the index is not needed for that
    assert_same_episode(ep, ros.read(refs[0], requests))


def test_time_span_selects_the_same_messages(synth):
    _, _, refs, requests = synth
    bag = mcap_index.read(sorted(refs[0].source.glob("*.mcap")))
    t = bag.topics["/left_arm/joint_states"].log_ns
    span = (int(t[100]), int(t[400]))
    ref = EpisodeRef("ros2-mcap", refs[0].source, "part", span)
    fast, slow = _both(ref, requests, keep_bytes=False)
    assert fast.metadata["reader"] == "mcap-index"
    assert_same_episode(fast, slow)
    assert len(fast.streams["/left_arm/joint_states"]) == 300


def test_real_mcap_fixtures_read_identically(shared_data):
    cases = [
        ("rosbag2/derived_ubr1_calibration_poses_mcap", None),
        (
            "rosbag2/rosbag2_cdr_test_mcap",
            [StreamRequest("/test_topic", (FieldRequest("f", "float64_value"),))],
        ),
    ]
    for rel, requests in cases:
        path = shared_data / rel
        if requests is None:
            bag = mcap_index.read(ros.storage_files(path))
            assert bag is not None, rel
            topic = next(t for t, m in bag.topics.items() if m.msgtype.endswith("JointState"))
            requests = [StreamRequest(topic, (FieldRequest("q", "position"),))]
        ref = EpisodeRef("ros2-mcap", path, path.name)
        fast, slow = _both(ref, requests, keep_bytes=False)
        assert fast.ok and fast.metadata["reader"] == "mcap-index", (rel, fast.errors)
        assert_same_episode(fast, slow)


def test_a_files_own_schemas_suffice_and_a_missing_dependency_falls_back_to_humble():
    # the file's ros2msg schemas carry their dependencies: no ROS 2 Humble store is built per worker
    header = "builtin_interfaces/Time stamp\nstring frame_id\n"
    time_ = "int32 sec\nuint32 nanosec\n"
    joint = (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    )
    sep = "=" * 80
    whole = f"{joint}{sep}\nMSG: std_msgs/Header\n{header}{sep}\nMSG: builtin_interfaces/Time\n{time_}"
    own = mcap_index._typestore_for({"sensor_msgs/msg/JointState": whole})
    assert "sensor_msgs/msg/Imu" not in own.fielddefs  # a Humble type the file does not use
    msg = own.types["sensor_msgs/msg/JointState"](
        own.types["std_msgs/msg/Header"](own.types["builtin_interfaces/msg/Time"](1, 2), "f"),
        ["a"],
        np.array([1.5]),
        np.array([], dtype=np.float64),
        np.array([], dtype=np.float64),
    )
    raw = own.serialize_cdr(msg, "sensor_msgs/msg/JointState")
    assert list(own.deserialize_cdr(raw, "sensor_msgs/msg/JointState").position) == [1.5]
    # a writer that left the dependencies out: Humble's definitions fill them in
    bare = mcap_index._typestore_for({"sensor_msgs/msg/JointState": joint})
    assert "sensor_msgs/msg/Imu" in bare.fielddefs
    assert list(bare.deserialize_cdr(raw, "sensor_msgs/msg/JointState").position) == [1.5]
