"""DROID 1.0.1 as released in RLDS (`gs://gresearch/robotics/droid/1.0.1`), as ../shared/CORPUS-SOURCES.md
§9 describes it: the same episodes as the LeRobot port's replica (`droid.episode`, same seed, same numbers),
written as a TFDS dataset directory, so that both paths can be held against each other.

Layout [D, the feature list posted in droid-dataset/droid issue #12; TFDS's on-disk format]:
`droid/1.0.1/{features.json, dataset_info.json, droid-train.tfrecord-NNNNN-of-MMMMM}`, one
`tf.train.Example` per episode; per step `action`[7], `action_dict/{cartesian_position[6],
cartesian_velocity[6], gripper_position[1], gripper_velocity[1], joint_position[7], joint_velocity[7]}`
(float64), `discount`, `reward` (float32), `is_first`, `is_last`, `is_terminal`, three language
instructions, `observation/{cartesian_position[6], gripper_position[1], joint_position[7]}` (float64) and
three 180 x 320 JPEG images; per episode `episode_metadata/{file_path, recording_folderpath, building,
collector_id, date}` and three camera extrinsics [6]. No features.json of DROID is published outside the
bucket: the one here is written the way TFDS writes a FeaturesDict (Bridge's in ../shared/data).

Quirks reproduced, beyond the port's (`droid.py`: flange not TCP, extrinsic xyz Euler, 1 = closed, the
idle first second):
- `action_is_cartesian_velocity`: `steps/action` holds the Cartesian velocity and the gripper, where the
  docs say joint velocities [D vs C]: a contract reads `action_dict`, never `action`.
- `success_in_file_path`: a failure is known only from `/failure/` in `episode_metadata/file_path`.
- `float64_as_float32`: TFDS stores float64 tensors in a float_list, float32 precision [I: TFDS's
  example serializer].
- `no_timestamps`: RLDS stores no time; step k is at k / 15 s.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dataengine.synth.replicas import droid
from dataengine.synth.replicas.lerobot_tree import ReplicaEpisode, ReplicaLayout, frame

NAME, VERSION = "droid", "1.0.1"
ROOT = f"{NAME}/{VERSION}"  # the version directory under the replica's source/
URDF = droid.URDF
# the port's camera key -> the RLDS image feature
IMAGES = {
    "observation.images.exterior_1_left": "exterior_image_1_left",
    "observation.images.exterior_2_left": "exterior_image_2_left",
    "observation.images.wrist_left": "wrist_image_left",
}
OBSERVATION = ("cartesian_position", "gripper_position", "joint_position")
ACTION_DICT = (
    "cartesian_position",
    "cartesian_velocity",
    "gripper_position",
    "gripper_velocity",
    "joint_position",
    "joint_velocity",
)
WIDTH = {"cartesian_position": 6, "cartesian_velocity": 6, "joint_position": 7, "joint_velocity": 7}


def layout() -> ReplicaLayout:
    return droid.layout()


def episode(e: int, seed: int, duration_s: float, episodes: int) -> tuple[ReplicaEpisode, dict]:
    ep, truth = droid.episode(e, seed, duration_s, episodes)
    quirks = [q for q in truth["quirks"] if q != "task_category_is_building"]  # the port's bug, not here
    quirks += ["action_is_cartesian_velocity", "success_in_file_path", "float64_as_float32", "no_timestamps"]
    return ep, {**truth, "quirks": quirks}


def _tensor(shape: list[int], dtype: str) -> dict:
    scalar = not shape
    return {
        "pythonClassName": "tensorflow_datasets.core.features."
        + ("scalar.Scalar" if scalar else "tensor_feature.Tensor"),
        "tensor": {
            "shape": {"dimensions": [str(d) for d in shape]} if shape else {},
            "dtype": dtype,
            "encoding": "none",
        },  # fmt: skip
    }


def _dict(features: dict) -> dict:
    return {
        "pythonClassName": "tensorflow_datasets.core.features.features_dict.FeaturesDict",
        "featuresDict": {"features": features},
    }


def _text() -> dict:
    return {"pythonClassName": "tensorflow_datasets.core.features.text_feature.Text", "text": {}}


def _image(h: int, w: int) -> dict:
    return {
        "pythonClassName": "tensorflow_datasets.core.features.image_feature.Image",
        "image": {"shape": {"dimensions": [str(h), str(w), "3"]}, "dtype": "uint8", "encodingFormat": "jpeg"},
    }


def features_json(lay: ReplicaLayout) -> dict:
    cams = {IMAGES[c.key]: _image(c.height, c.width) for c in lay.cameras}
    observation = {k: _tensor([WIDTH.get(k, 1)], "float64") for k in OBSERVATION}
    step = {
        "action": _tensor([7], "float64"),
        "action_dict": _dict({k: _tensor([WIDTH.get(k, 1)], "float64") for k in ACTION_DICT}),
        "discount": _tensor([], "float32"),
        "reward": _tensor([], "float32"),
        "is_first": _tensor([], "bool"),
        "is_last": _tensor([], "bool"),
        "is_terminal": _tensor([], "bool"),
        "language_instruction": _text(),
        "language_instruction_2": _text(),
        "language_instruction_3": _text(),
        "observation": _dict({**observation, **cams}),
    }
    meta = {k: _text() for k in ("file_path", "recording_folderpath", "building", "collector_id", "date")}
    meta |= {
        f"extrinsics_{k}": _tensor([6], "float64") for k in ("wrist_cam", "exterior_cam_1", "exterior_cam_2")
    }
    steps = {
        "pythonClassName": "tensorflow_datasets.core.features.dataset_feature.Dataset",
        "sequence": {"feature": _dict(step), "length": "-1"},
    }
    return _dict({"steps": steps, "episode_metadata": _dict(meta)})


def _jpeg(img: np.ndarray) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 95])  # render_frame is BGR, as cv2
    assert ok
    return buf.tobytes()


def _record(e: int, ep: ReplicaEpisode, lay: ReplicaLayout) -> bytes:
    """One episode as the `tf.train.Example` TFDS writes: step features flattened under `steps/`."""
    from adapters.tf_example import build_example

    c, n = ep.columns, ep.frames
    building, success = str(c["building"]), bool(np.asarray(c["is_episode_successful"])[0])
    folder = f"{building}/{'success' if success else 'failure'}/{c['date']}/episode_{e:04d}"
    values: dict = {
        "steps/action": c["action.original"],
        **{f"steps/action_dict/{k}": c[f"action.{k}"] for k in ACTION_DICT},
        **{f"steps/observation/{k}": c[f"observation.state.{k}"] for k in OBSERVATION},
        "steps/discount": c["discount"],
        "steps/reward": c["reward"],
        **{f"steps/{k}": np.asarray(c[k], dtype=np.int64) for k in ("is_first", "is_last", "is_terminal")},
        **{
            f"steps/{k}": [str(c[k]).encode()] * n
            for k in ("language_instruction", "language_instruction_2", "language_instruction_3")
        },  # fmt: skip
        "episode_metadata/file_path": [f"gs://droid_raw/1.0.1/{folder}/trajectory.h5".encode()],
        "episode_metadata/recording_folderpath": [f"gs://droid_raw/1.0.1/{folder}/recordings/MP4".encode()],
        "episode_metadata/building": [building.encode()],
        "episode_metadata/collector_id": [str(c["collector_id"]).encode()],
        "episode_metadata/date": [str(c["date"]).encode()],
    }
    for cam, rlds_key in zip(lay.cameras, ("extrinsics_wrist_cam", "extrinsics_exterior_cam_1",
                                            "extrinsics_exterior_cam_2"), strict=True):  # fmt: skip
        values[f"episode_metadata/{rlds_key}"] = np.asarray(c[f"camera_extrinsics.{cam.key.split('.')[-1]}"])[
            0
        ]
    for cam in lay.cameras:
        values[f"steps/observation/{IMAGES[cam.key]}"] = [_jpeg(frame(k, cam)) for k in range(n)]
    return build_example(values)


def write_tfds(root: Path, lay: ReplicaLayout, episodes: list[ReplicaEpisode]) -> list[Path]:
    """`root/droid/1.0.1/`: features.json, dataset_info.json and one train shard of every episode."""
    from adapters.tfrecord import write_records

    d = Path(root) / ROOT
    d.mkdir(parents=True)
    shard = d / f"{NAME}-train.tfrecord-00000-of-00001"
    write_records(shard, [_record(e, ep, lay) for e, ep in enumerate(episodes)])
    (d / "features.json").write_text(json.dumps(features_json(lay), indent=2) + "\n")
    info = {
        "fileFormat": "tfrecord",
        "moduleName": "droid.droid",
        "name": NAME,
        "version": VERSION,
        "splits": [
            {
                "filepathTemplate": "{DATASET}-{SPLIT}.{FILEFORMAT}-{SHARD_X_OF_Y}",
                "name": "train",
                "numBytes": str(shard.stat().st_size),
                "shardLengths": [str(len(episodes))],
            }
        ],
    }
    (d / "dataset_info.json").write_text(json.dumps(info, indent=2) + "\n")
    return [shard, d / "features.json", d / "dataset_info.json"]


def adapt_contract(doc: dict) -> str:
    doc["source"]["files"] = [f"source/{ROOT}"]
    return f"source.files pointed at the TFDS version directory source/{ROOT}"
