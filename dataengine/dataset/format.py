"""Where everything lives in a written dataset, and the constants of its format (LeRobot v3.0 plus our
sidecars in meta/). Nothing else in the engine spells a path inside a dataset.

    data/chunk-XXX/file-YYY.parquet                             rows of many episodes, in episode order
    videos/observation.images.<view>/chunk-XXX/file-YYY.mp4     frames of many episodes, in episode order
    meta/info.json, stats.json, tasks.parquet, episodes/chunk-XXX/file-YYY.parquet
    meta/canonical.json, contract.yaml, contract.sha256, manifest.parquet, normalization.json, robot.urdf
    meta/plan.json, plan_summary.json                           pass 1
    meta/final.json                                             pass 2 finished: the plan it is final for
    staging/                                                    pass 2 at work; removed when final
"""

from __future__ import annotations

from dataclasses import dataclass

CODEBASE_VERSION = "v3.0"
CHUNKS_SIZE = 1000  # files per chunk directory, as LeRobot
DATA_FILE_MB = 100.0  # LeRobot v3's defaults: a new file starts when the next episode would pass these
VIDEO_FILE_MB = 500.0
EPISODES_PER_META_FILE = 50_000  # rows per meta/episodes file (a 1M-episode corpus gets 20)

DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"

INFO = "meta/info.json"
CARD = "README.md"  # the dataset card
STATS = "meta/stats.json"
TASKS = "meta/tasks.parquet"
CANONICAL = "meta/canonical.json"
CONTRACT = "meta/contract.yaml"
CONTRACT_SHA = "meta/contract.sha256"
MANIFEST = "meta/manifest.parquet"
NORMALIZATION = "meta/normalization.json"
ROBOT_URDF = "meta/robot.urdf"
PLAN = "meta/plan.json"
PLAN_SUMMARY = "meta/plan_summary.json"
FINAL = "meta/final.json"
REUSE = "meta/reuse.parquet"  # each episode's content keys and place, for incremental rebuilds
STAGING = "staging"
LOCK = ".dataengine.lock"

VIDEO = {"codec": "libsvtav1", "pix_fmt": "yuv420p", "gop": 2, "crf": "30", "preset": "10"}
ENCODED_CODEC = "av1"  # the format VIDEO's encoder writes, as FFmpeg (and info.json's video.codec) names it

VECTOR_FEATURES = {  # name -> dtype; each [dims] with the layout's slot names
    "observation.state": "float32",
    "action": "float32",
    "observation.state_mask": "bool",
    "action_mask": "bool",
}
SCALAR_FEATURES = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
    "source_timestamp_ns": "int64",
}


def view_key(view: str) -> str:
    return f"observation.images.{view}"


def view_of_key(key: str) -> str:
    return key.rsplit(".", 1)[-1]


@dataclass(frozen=True, order=True, slots=True)
class FileLocation:
    """A packed file's place: file number n is chunk n // CHUNKS_SIZE, file n % CHUNKS_SIZE."""

    chunk_index: int
    file_index: int

    @classmethod
    def of(cls, number: int) -> FileLocation:
        return cls(number // CHUNKS_SIZE, number % CHUNKS_SIZE)

    def data_path(self) -> str:
        return DATA_PATH.format(chunk_index=self.chunk_index, file_index=self.file_index)

    def video_path(self, video_key: str) -> str:
        return VIDEO_PATH.format(
            video_key=video_key, chunk_index=self.chunk_index, file_index=self.file_index
        )

    def episodes_path(self) -> str:
        return EPISODES_PATH.format(chunk_index=self.chunk_index, file_index=self.file_index)


def file_facts(codec: str, pix_fmt: str, copied: bool, encoder: dict | None = None) -> dict:
    """What one video file holds, in info.json's `video.*` terms: our encode's settings and what the encoder
    says it ran (`encoder`: dataset.encoder_facts.svt_facts: the effective preset, the SVT-AV1 and PyAV
    versions), or for a stream copy the source's codec and pixel format and no encoder settings (we did not
    choose them)."""
    if copied:
        return {"video.codec": codec, "video.pix_fmt": pix_fmt, "video.copied": True}
    return {
        "video.codec": codec,
        "video.pix_fmt": pix_fmt,
        "video.g": VIDEO["gop"],
        "video.crf": int(VIDEO["crf"]),
        **(encoder or {}),
    }


def video_info(files: dict[str, dict], fps: float, shape: list[int]) -> dict:
    """A view's info.json `info`: each fact true of every one of its files (LeRobot's keys, in its order);
    where the files differ (copies beside our encodes), `video.files` gives each file what is its own."""
    facts = list(files.values())
    common = {k: v for k, v in facts[0].items() if all(k in f and f[k] == v for f in facts)}
    info = {"video.fps": fps, "video.height": shape[0], "video.width": shape[1]}
    for k in ("video.codec", "video.pix_fmt"):
        if k in common:
            info[k] = common[k]
    info.update({"video.is_depth_map": False, "has_audio": False})
    info.update({k: v for k, v in common.items() if k not in info})
    own = {rel: {k: v for k, v in f.items() if k not in common} for rel, f in sorted(files.items())}
    if any(own.values()):
        info["video.files"] = own
    return info


def features(dims: int, slot_names: list[str], videos: dict[str, dict], fps: float) -> dict:
    """info.json's features: the canonical vectors, each view (key -> {shape, files: rel -> file_facts})
    and the scalars."""
    out: dict = {
        k: {"dtype": dtype, "shape": [dims], "names": slot_names} for k, dtype in VECTOR_FEATURES.items()
    }
    for key, v in sorted(videos.items()):
        shape = v["shape"]
        out[key] = {
            "dtype": "video",
            "shape": shape,
            "names": ["height", "width", "channels"],
            "info": video_info(v["files"], fps, shape),
        }
    out.update({k: {"dtype": dtype, "shape": [1], "names": None} for k, dtype in SCALAR_FEATURES.items()})
    return out
