"""JSON and protobuf MCAP reading (adapters/mcap_msgs.py) against the loop a user writes with the `mcap`
library alone (iter_decoded_messages with a decoder per channel, then the fields per message), and against the
ROS 2 CDR path (message indexes + NumPy batch decoding) on the same content: 100k messages of a 6-joint arm
state (stamp, names, positions, velocities) on one topic; two fields, one by joint name. 3 repetitions,
median and range. Usage: python benchmarks/mcap_foxglove.py [--messages N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tests")]

import foxglove_mcap as fm  # noqa: E402  (the tests' writer of Foxglove-style recordings)

from adapters import mcap_msgs, ros  # noqa: E402
from adapters.mcap_decode import MessageDecoders  # noqa: E402
from adapters.types import EpisodeRef, FieldRequest, ReadOptions, StreamRequest  # noqa: E402

TOPIC = "/right-arm-state"
REQ = [
    StreamRequest(
        TOPIC,
        (
            FieldRequest("q", "position", names=tuple(fm.JOINTS)),
            FieldRequest("qd", "velocity", indices=(0, 1, 2)),
        ),
    )
]


def _plain(k: int) -> dict:
    t = fm.T0 + k * 10_000_000
    return {"timestamp": {"sec": t // 10**9, "nsec": t % 10**9}, "name": fm.JOINTS,
            "position": [0.1 * k % 3.0 + j for j in range(6)], "velocity": [0.01 * j for j in range(6)]}  # fmt: skip


def write_foxglove(path: Path, enc: str, n: int) -> None:
    from mcap.writer import Writer

    cls = fm.proto_classes()["abc.ArmState"]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="benchmarks/mcap_foxglove.py")
        if enc == "protobuf":
            sid = w.register_schema("abc.ArmState", "protobuf", fm.descriptor_set("abc.ArmState"))
        else:
            sid = w.register_schema(
                "abc.ArmState", "jsonschema", json.dumps(fm._json_schema(_plain(0))).encode()
            )
        ch = w.register_channel(TOPIC, enc, sid)
        for k in range(n):
            p = _plain(k)
            data = fm._fill(cls(), p).SerializeToString() if enc == "protobuf" else json.dumps(p).encode()
            t = fm.T0 + k * 10_000_000
            w.add_message(ch, log_time=t + 1000, publish_time=t, data=data)
        w.finish()


def write_ros2(path: Path, n: int) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    c = w.add_connection(TOPIC, "sensor_msgs/msg/JointState", typestore=store)
    for k in range(n):
        p = _plain(k)
        st = T["builtin_interfaces/msg/Time"](sec=p["timestamp"]["sec"], nanosec=p["timestamp"]["nsec"])
        m = T["sensor_msgs/msg/JointState"](
            header=T["std_msgs/msg/Header"](stamp=st, frame_id=""), name=fm.JOINTS,
            position=np.array(p["position"]), velocity=np.array(p["velocity"]), effort=np.zeros(0),
        )  # fmt: skip
        w.write(c, fm.T0 + k * 10_000_000 + 1000, store.serialize_cdr(m, "sensor_msgs/msg/JointState"))
    w.close()


def bare_loop(path: Path) -> np.ndarray:
    """What one writes with the `mcap` library alone: decode each message, pick the fields."""
    from mcap.reader import make_reader

    q, qd, stamps = [], [], []
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[MessageDecoders()])
        for _, _, _, m in r.iter_decoded_messages(topics=[TOPIC]):
            get = (lambda k, m=m: m[k]) if isinstance(m, dict) else (lambda k, m=m: getattr(m, k))
            names = list(get("name"))
            pos = list(get("position"))
            q.append([pos[names.index(j)] for j in fm.JOINTS])
            qd.append(list(get("velocity"))[:3])
            ts = get("timestamp")
            stamps.append(
                ts["sec"] * 10**9 + ts["nsec"] if isinstance(ts, dict) else ts.seconds * 10**9 + ts.nanos
            )
    return np.asarray(q)


def timed(fn, reps: int = 3) -> list[float]:
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--messages", type=int, default=100_000)
    n = ap.parse_args().messages
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        write_ros2(d / "ros2", n)
        cdr = timed(lambda: ros.read(EpisodeRef("ros2-mcap", d / "ros2", "ros2"), REQ, ReadOptions()))
        print(f"ros2 cdr (message indexes, batch decoding): {n / statistics.median(cdr) / 1e3:.0f}k msg/s")
        for enc in ("protobuf", "json"):
            path = d / f"{enc}.mcap"
            write_foxglove(path, enc, n)
            ref = EpisodeRef("mcap", path, enc)
            ep = mcap_msgs.read(ref, REQ, ReadOptions())
            assert ep.ok and ep.streams[TOPIC].values["q"].shape == (n, 6)
            np.testing.assert_array_equal(ep.streams[TOPIC].values["q"], bare_loop(path))
            ours = timed(lambda ref=ref: mcap_msgs.read(ref, REQ, ReadOptions()))
            bare = timed(lambda path=path: bare_loop(path))
            mo, mb = statistics.median(ours), statistics.median(bare)
            print(
                f"{enc}: reader {n / mo / 1e3:.0f}k msg/s ({min(ours):.2f}-{max(ours):.2f} s), bare mcap loop "
                f"{n / mb / 1e3:.0f}k msg/s: {mb / mo:.2f}x the bare loop; the ROS 2 CDR path is "
                f"{mo / statistics.median(cdr):.1f}x faster"
            )


if __name__ == "__main__":
    main()
