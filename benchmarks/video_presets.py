"""What the AV1 preset costs and buys, on real camera frames: SVT-AV1 presets 8, 10 (the dataset's,
`dataengine/dataset/format.py`) and 11 (SVT-AV1 4.x's fastest; LeRobot 0.4.4 asks for 12, which SVT-AV1
4.x maps to 11 and 3.0 to 10), each at the dataset's other settings (crf 30, g=2, yuv420p), one encoder
thread.

Per preset: encoded frames per CPU-second (every thread of the process), KiB per frame and PSNR of the
decoded frames against the source frames (RGB, all channels), each against preset 10 measured in the
same run; --reps repetitions alternating the order, median and range of the speed ratio.

Frames: the 640x480 head camera of the Unitree G1 LeRobot fixture in ../shared/data (decoded once; the
fixture's own compression is the source here), and the 640x360 wrist camera of the SO-101 one.

Usage: python benchmarks/video_presets.py [--reps 3] [--frames 150]
"""

import argparse
import io
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("SVT_LOG", "1")

DATA = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "lerobot"
CLIPS = {
    "G1 head 640x480": DATA
    / "unitree_g1_inspire_v21_subset/videos/chunk-000/observation.images.cam_high/episode_000030.mp4",
    "SO-101 wrist 640x360": DATA / "so101_v30/videos/observation.images.wrist/chunk-000/file-000.mp4",
}
PRESETS = (8, 10, 11)


def frames_of(path: Path, n: int) -> list[np.ndarray]:
    import av

    with av.open(str(path)) as c:
        return [f.to_ndarray(format="rgb24") for _, f in zip(range(n), c.decode(video=0), strict=False)]


def encode(frames: list[np.ndarray], preset: int) -> tuple[float, bytes]:
    """CPU seconds and the mp4 bytes, at the dataset's settings but for the preset, one thread."""
    import av

    buf = io.BytesIO()
    h, w = frames[0].shape[:2]
    t = time.process_time()
    with av.open(buf, "w", format="mp4") as c:
        s = c.add_stream("libsvtav1", rate=30)
        s.width, s.height, s.pix_fmt = w, h, "yuv420p"
        s.codec_context.gop_size = 2
        s.options = {"crf": "30", "preset": str(preset), "svtav1-params": "lp=1"}
        for img in frames:
            for p in s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
                c.mux(p)
        for p in s.encode():
            c.mux(p)
    return time.process_time() - t, buf.getvalue()


def psnr(frames: list[np.ndarray], data: bytes) -> float:
    import av

    with av.open(io.BytesIO(data)) as c:
        dec = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    if len(dec) != len(frames):
        raise SystemExit(f"decoded {len(dec)} frames of {len(frames)}")
    mse = np.mean(
        [
            np.mean((a.astype(np.float32) - b.astype(np.float32)) ** 2)
            for a, b in zip(frames, dec, strict=True)
        ]
    )
    return float(10 * np.log10(255.0**2 / mse))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--frames", type=int, default=150)
    a = ap.parse_args()
    clips = {k: p for k, p in CLIPS.items() if p.is_file()}
    if not clips:
        print(f"skipped: no fixture videos under {DATA} (the shared test data)")
        return
    for name, path in clips.items():
        frames = frames_of(path, a.frames)
        cpu: dict[int, list[float]] = {p: [] for p in PRESETS}
        out: dict[int, bytes] = {}
        for rep in range(a.reps):
            for preset in PRESETS if rep % 2 == 0 else PRESETS[::-1]:
                t, out[preset] = encode(frames, preset)
                cpu[preset].append(t)
        base_rate = len(frames) / np.median(cpu[10])
        base_size, base_psnr = len(out[10]), psnr(frames, out[10])
        print(f"{name}: {len(frames)} frames, {a.reps} repetitions, one encoder thread, crf 30, g=2")
        for preset in PRESETS:
            rate = len(frames) / np.median(cpu[preset])
            speed = [b / t for b, t in zip(cpu[10], cpu[preset], strict=True)]  # same repetition
            size, q = len(out[preset]), psnr(frames, out[preset])
            print(
                f"   preset {preset:2d}: {rate:6.1f} frames/CPU-s ({rate / base_rate:.2f}x preset 10; range "
                f"{min(speed):.2f}-{max(speed):.2f}x), {size / len(frames) / 1024:6.2f} KiB/frame "
                f"({size / base_size - 1:+.1%}), PSNR {q:.2f} dB ({q - base_psnr:+.2f} dB)"
            )


if __name__ == "__main__":
    main()
