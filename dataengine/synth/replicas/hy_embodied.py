"""Hy-Embodied-0.5's VLA data (HF `tencent/Hy-Embodied-0.5-VLA-Data`, a handheld fingertip UMI rig), as
../shared/CORPUS-SOURCES.md §4 describes it: Lance tables `table_000` .. `table_021` with a LeRobot v3.0
schema, each with its metadata beside it (`<table>/<table>_meta/`: info.json, stats.json,
episodes/chunk-000/file-000.parquet, tasks.parquet) [C: the loader's `LanceTableReader`].

Layout [D, Tencent-Hunyuan/Hy-Embodied-0.5-VLA@8ba4c8cb README; C, its loader]: 30 fps, 240 x 424 images of
`observation.images.{cam_high, cam_left_wrist, cam_right_wrist}` stored as JPEG bytes in columns; column
names with `.` spelt `_` (`observation_state`); `observation.state` float32[16] = per hand xyz, quaternion
x, y, z, w and the gripper; `action` float32[2] = the two gripper targets only. The replica's images are a
quarter of 240 x 424.

Quirks reproduced:
- `lance_tables`, `underscored_columns`, `jpeg_bytes_in_columns`: as above.
- `gripper_mm_closing_increases`: the gripper's travel in mm, 0 = fully open .. 90 = fully closed [D].
- `action_grippers_only`: the action holds only the grippers' targets; the loader builds its chunks from
  future states [C], and so does the shipped contract (`action_source: next_state`).
- `umi_world_frame`: poses in the UMI world frame (x forward, y left, z up), in metres [I].
Not reproduced: `stats.json`; the README's RoboTwin conversion matrices (another dataset's frames).

Motion: no robot and no URDF: the two fingertip poses are generated as poses (smooth reaches, slow tilts).
The Lance files' names are random (Lance's own UUIDs), so this replica is not byte-identical run to run;
its values and metadata are.
"""

from __future__ import annotations

import json

import numpy as np

from dataengine.synth.pattern import render_frame
from dataengine.synth.replicas import motion
from dataengine.synth.replicas.lerobot_tree import Camera, ReplicaEpisode, ReplicaLayout

FPS = 30
URDF = None  # a handheld rig
GRIP_CLOSED_MM = 90.0
CAMERAS = [
    Camera("observation.images.cam_high", 106, 60, "primary"),
    Camera("observation.images.cam_left_wrist", 106, 60, "wrist_left"),
    Camera("observation.images.cam_right_wrist", 106, 60, "wrist_right"),
]
TASKS = ["Pour water into the cup", "Fold the towel"]
TABLE = "table_000"


def layout() -> ReplicaLayout:
    image = {"dtype": "image", "shape": [60, 106, 3], "names": ["height", "width", "channels"]}
    scalar = lambda t: {"dtype": t, "shape": [1], "names": None}  # noqa: E731
    return ReplicaLayout(
        robot_type="umi",
        fps=FPS,
        features={
            "observation.state": {"dtype": "float32", "shape": [16], "names": None},
            "action": {"dtype": "float32", "shape": [2], "names": None},
            **{c.key: image for c in CAMERAS},
            "timestamp": scalar("float32"),
            "frame_index": scalar("int64"),
            "episode_index": scalar("int64"),
            "index": scalar("int64"),
            "task_index": scalar("int64"),
        },
        cameras=CAMERAS,
    )


def _poses(t: np.ndarray, rng: np.random.Generator, y: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    p = np.c_[
        0.45 + 0.08 * np.sin(t * 0.8 + rng.uniform(0, 6)), y + 0.05 * np.sin(t * 1.1), 0.25 + 0.05 * np.cos(t)
    ]
    tilt = np.c_[0.3 * np.sin(t * 0.5), 0.2 * np.cos(t * 0.7 + rng.uniform(0, 6)), 0.2 * np.sin(t * 0.3)]
    out = np.tile(np.eye(4), (len(t), 1, 1))
    out[:, :3, :3] = (Rotation.from_euler("y", 90, degrees=True) * Rotation.from_rotvec(tilt)).as_matrix()
    out[:, :3, 3] = p
    return out


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    from scipy.spatial.transform import Rotation

    n = int(round(duration_s * FPS))
    t = np.arange(n + 1) / FPS
    rng = np.random.default_rng([seed, e, 16])
    frac = motion.gripper_open_fraction(t)
    grip_mm = GRIP_CLOSED_MM * (1 - frac)  # 0 = open .. 90 = closed
    state, truth = [], {}
    for side, y in (("left", 0.2), ("right", -0.2)):
        poses = _poses(t, rng, y)
        state += [poses[:n, :3, 3], Rotation.from_matrix(poses[:n, :3, :3]).as_quat(), grip_mm[:n, None]]
        truth[f"{side}.eef_pos"] = poses[:n, :3, 3].tolist()
        truth[f"{side}.eef_rot6d"] = motion.rot6d(poses[:n]).tolist()
        truth[f"{side}.gripper"] = frac[:n].tolist()
    cols = {"observation.state": np.concatenate(state, axis=1), "action": np.c_[grip_mm[1:], grip_mm[1:]]}
    quirks = ["lance_tables", "underscored_columns", "jpeg_bytes_in_columns", "gripper_mm_closing_increases"]
    quirks += ["action_grippers_only", "umi_world_frame"]
    task = TASKS[e % len(TASKS)]
    return ReplicaEpisode(cols, task), {"state": truth, "quirks": quirks, "task": task}


def _jpeg(k: int, cam: Camera) -> bytes:
    import cv2

    ok, buf = cv2.imencode(
        ".jpg", render_frame(k, cam.width, cam.height, cam.view), [cv2.IMWRITE_JPEG_QUALITY, 95]
    )
    assert ok
    return buf.tobytes()


def write_tables(root, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list:
    """One Lance table of every episode's rows, its LeRobot v3 metadata in `<table>/<table>_meta/`."""
    import lance
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = root / TABLE
    tasks = {ep.task: None for ep in episodes}
    task_index = {t: k for k, t in enumerate(tasks)}
    lengths = [ep.frames for ep in episodes]
    starts = np.r_[0, np.cumsum(lengths)].astype(int)
    vec = lambda key, w: pa.FixedSizeListArray.from_arrays(  # noqa: E731
        pa.array(np.concatenate([ep.columns[key] for ep in episodes]).astype(np.float32).ravel()), w
    )
    cols = {"observation_state": vec("observation.state", 16), "action": vec("action", 2)}
    for cam in lay.cameras:
        cols[cam.key.replace(".", "_")] = pa.array(
            [_jpeg(k, cam) for n in lengths for k in range(n)], pa.binary()
        )
    cols["timestamp"] = pa.array(np.concatenate([np.arange(n) / FPS for n in lengths]).astype(np.float32))
    cols["frame_index"] = pa.array(np.concatenate([np.arange(n) for n in lengths]).astype(np.int64))
    cols["episode_index"] = pa.array(
        np.concatenate([np.full(n, e) for e, n in enumerate(lengths)]).astype(np.int64)
    )
    cols["index"] = pa.array(np.arange(starts[-1], dtype=np.int64))
    cols["task_index"] = pa.array(
        np.concatenate(
            [np.full(n, task_index[ep.task]) for ep, n in zip(episodes, lengths, strict=True)]
        ).astype(np.int64)
    )
    lance.write_dataset(pa.table(cols), str(table), mode="create")
    meta = table / f"{TABLE}_meta"
    (meta / "episodes/chunk-000").mkdir(parents=True, exist_ok=True)
    rows = [
        {
            "episode_index": e,
            "tasks": [ep.task],
            "length": lengths[e],
            "dataset_from_index": int(starts[e]),
            "dataset_to_index": int(starts[e + 1]),
        }
        for e, ep in enumerate(episodes)
    ]
    pq.write_table(pa.Table.from_pylist(rows), meta / "episodes/chunk-000/file-000.parquet")
    pq.write_table(
        pa.table({"task_index": list(task_index.values()), "task": list(task_index)}), meta / "tasks.parquet"
    )
    info = {
        "codebase_version": "v3.0",
        "robot_type": lay.robot_type,
        "total_episodes": len(episodes),
        "total_frames": int(starts[-1]),
        "total_tasks": len(tasks),
        "fps": FPS,
        "features": lay.features,
    }
    (meta / "info.json").write_text(json.dumps(info, indent=4) + "\n")
    return [table]


def adapt_contract(doc: dict) -> str:
    doc["source"]["files"] = [f"source/{TABLE}"]
    return "its one table as the source"
