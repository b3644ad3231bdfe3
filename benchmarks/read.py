"""Reader throughput on a 60 s synthetic ROS 2 MCAP bag with 3 cameras.

Baseline: a bare rosbags AnyReader loop that deserializes every message of the same file. Ours: the
contract-driven reader (a) as pass 2 uses it, keeping the JPEG bytes, and (b) as pass 1 uses it, reading
camera stamps from the serialized header and never touching image payloads. Prints messages per second and
ratios measured in this run.
"""

import sys
import tempfile
import time
from pathlib import Path

from dataengine.contract import load_contract
from dataengine.episode import sources
from dataengine.synth import SynthConfig, write_synthetic

REPEATS = 3


def bare_loop(bag: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    n = 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        for conn, _t, raw in r.messages():
            r.deserialize(raw, conn.msgtype)
            n += 1
    return n


def best(fn) -> tuple[float, object]:
    times, out = [], None
    for _ in range(REPEATS):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench"
        write_synthetic(
            out, SynthConfig(fmt="ros2-mcap", episodes=1, seed=0, duration_s=60.0, width=320, height=240)
        )
        lc = load_contract(out / "contract.yaml")
        (ref,) = sources.list_episodes(lc).refs
        bag = ref.source
        t_bare, n = best(lambda: bare_loop(bag))

        def ours(keep):
            ep = sources.read_episode(lc, ref, keep_image_bytes=keep)
            assert ep.ok, ep.errors
            return ep

        t_p2, _ = best(lambda: ours(True))
        t_p1, _ = best(lambda: ours(False))
    rate = lambda t: n / t  # noqa: E731  every message of the bag is consumed by each reader
    print(f"60 s bag, {n} messages (3 cameras 320x240 JPEG at 15 Hz), best of {REPEATS}:")
    print(f"  bare rosbags AnyReader + deserialize : {rate(t_bare):9.0f} msg/s  (1.00x)")
    print(f"  ours, pass 2 (image bytes kept)      : {rate(t_p2):9.0f} msg/s  ({t_bare / t_p2:.2f}x)")
    print(f"  ours, pass 1 (no image payload)      : {rate(t_p1):9.0f} msg/s  ({t_bare / t_p1:.2f}x)")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
