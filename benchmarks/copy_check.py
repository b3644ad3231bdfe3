"""What checking a stream copy costs (issue 35, item 2): a copied view is decoded frame by frame for the
black/flat and frozen-camera checks (`episode_writer.copied_camera_problem`) that an encoded view gets from
the frames it encodes. Timed on real frames, against the two things it sits between, in the same run:

- the stream copy itself (`dataset.video.stream_copy`: packets, no decode);
- the encode the copy avoids (`dataset.video.encode_video`, the dataset's AV1 settings, one thread), fed
  the frames already decoded (as pass 2 feeds it).

Clip: the 640x480 head camera of the Unitree G1 LeRobot fixture in ../shared/data (episode 29, which pass 2
copies: AV1 at the control rate). CPU seconds of this process (every thread), per frame; --reps
repetitions in alternating order, median and range of each ratio.

Usage: python benchmarks/copy_check.py [--reps 3]
"""

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("SVT_LOG", "1")

CLIP = (
    Path(__file__).resolve().parent.parent.parent
    / "shared/data/lerobot/unitree_g1_inspire_v21_subset/videos/chunk-000/observation.images.cam_high/episode_000029.mp4"
)


def _stream(path: Path):
    """The clip as an image stream whose frames are the file's, in order (what the LeRobot reader gives)."""
    import av

    from adapters.types import ImageRef, ImageStream

    with av.open(str(path)) as c:
        s = c.streams.video[0]
        times = [float(f.pts * f.time_base) for f in c.decode(s)]
        fps = float(s.average_rate)
    refs = [ImageRef("video", file=str(path), index=k, timestamp_s=t) for k, t in enumerate(times)]
    ns = np.round(np.asarray(times) * 1e9).astype(np.int64)
    return ImageStream("cam_high", ns, ns, refs), fps


def _cpu(fn, *args) -> float:
    t = time.process_time()
    fn(*args)
    return time.process_time() - t


def measure(reps: int) -> tuple[dict[str, list[float]], int, float]:
    """CPU seconds per frame of the copy, its check and the encode it avoids, `reps` times each in
    alternating order; the clip's frame count and fps. project.py uses these rates too."""
    if not CLIP.is_file():
        raise SystemExit(f"{CLIP}: the G1 fixture is not here (../shared/data)")
    import av

    from dataengine.dataset.video import encode_video, stream_copy
    from dataengine.passes.episode_writer import copied_camera_problem

    stream, fps = _stream(CLIP)
    n = len(stream.frames)
    with av.open(str(CLIP)) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    moving = np.ones(n - 1, dtype=bool)
    tmp = Path(tempfile.mkdtemp())
    runs = {"copy": [], "check": [], "encode": []}
    jobs = {
        "copy": lambda: stream_copy(stream, np.arange(n), fps, tmp / "copy.mp4"),
        "check": lambda: copied_camera_problem(tmp / "copy.mp4", moving, threads=1),
        "encode": lambda: encode_video(tmp / "enc.mp4", frames, "rgb24", fps, threads=1),
    }
    for r in range(reps):
        order = ["copy", "check", "encode"] if r % 2 == 0 else ["encode", "copy", "check"]
        for k in order:
            runs[k].append(_cpu(jobs[k]) / n)
    return runs, n, fps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    runs, n, fps = measure(args.reps)
    print(f"clip: {CLIP.name}, {n} frames 640x480 at {fps:g} fps; CPU ms per frame, median of {args.reps}")
    for k, v in runs.items():
        print(
            f"  {k:6s} {statistics.median(v) * 1e3:7.3f} ms  (range {min(v) * 1e3:.3f}..{max(v) * 1e3:.3f})"
        )
    for num, den in (("check", "copy"), ("check", "encode"), ("copy", "encode")):
        ratios = [a / b for a, b in zip(runs[num], runs[den], strict=True)]
        print(
            f"  {num} / {den}: {statistics.median(ratios):.3f}  (range {min(ratios):.3f}..{max(ratios):.3f})"
        )


if __name__ == "__main__":
    main()
