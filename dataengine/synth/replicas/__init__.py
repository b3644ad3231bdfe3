"""Faithful replicas of the paper corpus's public datasets (`dataengine synth --dataset NAME`).

A replica is a small dataset in its source's documented on-disk layout (version, folders, feature names,
dtypes, shapes, fps, codecs, `meta/` as published; ../shared/CORPUS-SOURCES.md), with motion generated from
the robot's public URDF and its source's documented quirks planted. It is written as

- `OUT/source/`: the dataset;
- `OUT/contract.yaml`: the shipped contract (`contracts/corpus/<contract>.yaml`) with only `source.files`
  and `source.robot.urdf` pointed at this folder;
- `OUT/robot.urdf`: a copy of the URDF the motion came from (none where ../shared/data has no URDF of the
  robot: AgiBot World 2026's G2, whose poses are generated as poses);
- `OUT/truth.json`: per episode, the canonical value of every slot the contract fills (SI units, the
  gripper as 0 = closed .. 1 = open, the TCP in the canonical frame) and the quirks it carries.

Output is byte-identical for a given seed, and appears atomically (a temporary sibling, renamed).
"""

from __future__ import annotations

import functools
import json
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

from dataengine.base.errors import EngineError
from dataengine.base.paths import contracts_dir
from dataengine.base.yamlio import dump_yaml
from dataengine.synth.replicas import (
    abc130k,
    abc130k_mcap,
    agibot2026,
    agibot_beta,
    behavior,
    behavior_2025,
    droid,
    droid_rlds,
    galaxea,
    hiw500,
    hy_embodied,
    interndata,
    interndata_dual,
    interndata_real,
    lerobot_tree,
    motion,
    realsource,
    robocoin,
    robocoin_current,
)


@dataclass(frozen=True)
class Replica:
    name: str
    title: str
    upstream: str  # the dataset and revision whose layout it follows
    contract: str  # contracts/corpus/<contract>.yaml
    urdf: str | None  # under ../shared/data/urdf; None: no public URDF here (poses generated as poses)
    layout: Callable[[], lerobot_tree.ReplicaLayout]
    episode: Callable[[int, int, float, int], tuple]
    quirks: tuple[str, ...]
    writer: Callable = lerobot_tree.write_v30  # the on-disk layout: LeRobot v3.0 or v2.1
    # what the replica's local contract changes beyond its paths (e.g. a crop for its smaller cameras)
    adapt: Callable[[dict], str] | None = None
    # a raw release of another replica's episodes (DROID's RLDS beside its LeRobot port): left out of
    # `--dataset all`'s corpus, which counts each source once
    release_of: str | None = None


REPLICAS = {
    r.name: r
    for r in (
        Replica(
            "abc130k",
            "ABC-130k, LeRobot v3.0 port (2x I2RT YAM)",
            "lerobot/abc_130k_v3_smoke@b342a0ff262195d49bae3eece6e3f40c6e1dbe15",
            "abc130k_lerobot_v30",
            abc130k.URDF,
            abc130k.layout,
            abc130k.episode,
            ("gripper_overshoot", "zero_filled_topic"),
        ),
        Replica(
            "abc130k_mcap",
            "ABC-130k, raw MCAP with protobuf messages (2x I2RT YAM): the abc130k replica's episodes, unresampled",
            "XDOF/ABC-130k raw release (exporter amazon-far/abc@e5e1fbc692e43a52009bef38cf3f6cf02902c9d8)",
            "abc130k_raw_mcap",
            abc130k_mcap.URDF,
            abc130k_mcap.layout,
            abc130k_mcap.episode,
            (
                "streams_at_their_own_rates",
                "topic_missing",
                "language_in_annotation_mcap",
                "h264_chunks",
                "gripper_overshoot",
            ),
            abc130k_mcap.write_release,
            adapt=abc130k_mcap.adapt_contract,
            release_of="abc130k",
        ),
        Replica(
            "droid",
            "DROID 1.0.1, LeRobot v3.0 port (Franka Panda)",
            "lerobot/droid_1.0.1 (port_droid.py @7427f318)",
            "droid_lerobot_v30",
            droid.URDF,
            droid.layout,
            droid.episode,
            (
                "flange_not_tcp",
                "euler_xyz",
                "gripper_closes_up",
                "idle_prefix",
                "task_category_is_building",
                "failure_included",
            ),
        ),
        Replica(
            "droid_rlds",
            "DROID 1.0.1, RLDS release (Franka Panda): the droid replica's episodes as TFDS",
            "gs://gresearch/robotics/droid/1.0.1 (features as posted in droid-dataset/droid#12)",
            "droid_rlds",
            droid_rlds.URDF,
            droid_rlds.layout,
            droid_rlds.episode,
            (
                "flange_not_tcp",
                "euler_xyz",
                "gripper_closes_up",
                "idle_prefix",
                "failure_included",
                "action_is_cartesian_velocity",
                "success_in_file_path",
                "float64_as_float32",
                "no_timestamps",
            ),
            droid_rlds.write_tfds,
            adapt=droid_rlds.adapt_contract,
            release_of="droid",
        ),
        Replica(
            "robocoin_realman",
            "RoboCOIN early release, LeRobot v2.1 (2x RealMan RM65-B)",
            "RoboCoin-BAAI/robocoin-dataset@6473c4c756020c6cea0dcab91b6f9c32699f4bae example_dataset_1",
            "robocoin_realman_v21_early",
            robocoin.URDF,
            robocoin.layout,
            robocoin.episode,
            ("states_actions_keys", "name_key", "right_arm_first", "quat_xyzw", "seventh_joint_padding"),
            lerobot_tree.write_v21,
        ),
        Replica(
            "robocoin_split_aloha",
            "RoboCOIN current release, Split ALOHA, LeRobot v2.1 (2x AgileX Piper)",
            "FlagOpen/RoboCOIN-DataManager@775ad10417fb03962dcdd2430a2203ecc812ff97 Split_aloha_fold_the_pants",
            "robocoin_split_aloha_v21",
            robocoin_current.URDF,
            robocoin_current.layout,
            robocoin_current.episode,
            (
                "suffixed_names",
                "gripper_open_0_1",
                "vendor_sdk_euler_pose",
                "annotation_features",
                "views_of_two_sizes",
            ),
            lerobot_tree.write_v21,
        ),
        Replica(
            "robocoin_split_aloha_50fps",
            "RoboCOIN current release, a Split ALOHA subset at 50 fps, LeRobot v2.1 (2x AgileX Piper)",
            "FlagOpen/RoboCOIN-DataManager@775ad10417fb03962dcdd2430a2203ecc812ff97 (the 50 fps AgileX subsets)",
            "robocoin_split_aloha_50fps_v21",
            robocoin_current.URDF,
            functools.partial(robocoin_current.layout, fps=50),
            functools.partial(robocoin_current.episode, fps=50),
            ("fps_per_subset", "suffixed_names", "gripper_open_0_1", "vendor_sdk_euler_pose"),
            lerobot_tree.write_v21,
        ),
        Replica(
            "interndata_franka",
            "InternData-A1 simulated Franka, LeRobot v2.1 (Panda)",
            "InternRobotics/InternData-A1 sim/*/franka (HF card)",
            "interndata_a1_franka_v21",
            interndata.URDF,
            interndata.layout,
            interndata.episode,
            ("gripper_units_per_episode",),
            lerobot_tree.write_v21,
        ),
        *(
            Replica(
                f"interndata_{robot}",
                f"InternData-A1 simulated {title}, LeRobot v2.1",
                f"InternRobotics/InternData-A1 sim/*/{robot} (HF card)",
                f"interndata_a1_{robot}_v21",
                interndata_dual.ROBOTS[robot].urdf,
                interndata_dual.layout_of(robot),
                interndata_dual.episode_of(robot),
                ("quat_wxyz", "gripper_per_robot", "actions_mirror_states"),
                lerobot_tree.write_v21,
            )
            for robot, title in (
                ("genie1", "AgiBot Genie-1 (2x 7-DoF)"),
                ("lift2", "ARX Lift2 (2x R5A; ARX5 X5's URDF stands in)"),
                ("split_aloha", "split ALOHA (2x AgileX Piper)"),
            )
        ),
        Replica(
            "interndata_real_genie1",
            "InternData-A1 real Genie-1, LeRobot v2.1 with AgiBot's a2d keys (G1_omnipicker.urdf)",
            "InternRobotics/InternData-A1 real/genie1 (HF card; a2d keys as Tavish9/any4lerobot@69373154 ports them)",
            "interndata_a1_real_genie1_v21",
            interndata_real.URDF,
            interndata_real.layout,
            interndata_real.episode,
            (
                "two_d_features",
                "gripper_a2d",
                "waist_pitch_then_lift",
                "end_pose_z_offset",
                "odometry_all_zeros",
            ),
            lerobot_tree.write_v21,
        ),
        Replica(
            "behavior_2026",
            "BEHAVIOR-1K 2026 challenge demos, LeRobot v3.0 (Galaxea R1 Pro in OmniGibson)",
            "behavior-1k/2026-challenge-demos@4f50b44796641a4d526a19d9aeadc8aa51e2f2c2 (tag v3.0)",
            "behavior_1k_2026_v30",
            behavior.URDF,
            behavior.layout,
            behavior.episode,
            (
                "state_by_index",
                "base_action_normalised",
                "gripper_action_minus1_plus1",
                "eef_in_root_xyzw",
                "velocities_valid_at_the_tag",
            ),
        ),
        Replica(
            "behavior_2025",
            "BEHAVIOR-1K 2025 challenge demos, LeRobot v2.1 customised (Galaxea R1 Pro in OmniGibson)",
            "behavior-1k/2025-challenge-demos (info.json after HF commit 48908ec)",
            "behavior_1k_2025_v21",
            behavior_2025.URDF,
            behavior_2025.layout,
            behavior_2025.episode,
            (
                "chunk_is_task",
                "no_frame_index_task_index",
                "libx265",
                "state_by_index_256",
                "effort_invalid",
                "eef_in_root_xyzw",
            ),
            lerobot_tree.write_v21,
        ),
        Replica(
            "hiw500",
            "HIW-500, LeRobot v3.0 (Unitree G1 29-DoF)",
            "BitRobot/HIW-500-LeRobot (meta/info.json, HF card)",
            "hiw500_lerobot_v30",
            hiw500.URDF,
            hiw500.layout,
            hiw500.episode,
            ("packed_stereo_head", "joint_name_typo", "wbc_action", "language_dtype"),
            adapt=hiw500.adapt_contract,
        ),
        Replica(
            "agibot_beta",
            "AgiBot World Beta, HDF5 + sidecar videos and task JSON (AgiBot Genie-1, G1_omnipicker.urdf)",
            "agibot-world/AgiBotWorld-Beta (HF card; HDF5 shapes from third-party converters)",
            "agibot_world_beta_h5",
            agibot_beta.URDF,
            agibot_beta.layout,
            agibot_beta.episode,
            (
                "per_file_root_layout",
                "sidecar_videos_and_language",
                "waist_pitch_then_lift",
                "end_pose_z_offset",
                "gripper_state_direction_contested",
                "odometry_all_zeros",
                "action_len_gt_state_len",
            ),
            agibot_beta.write_release,
            adapt=agibot_beta.adapt_contract,
        ),
        Replica(
            "agibot_2026",
            "AgiBot World 2026, LeRobot v2.1 shards (AgiBot G2; no URDF here: poses generated as poses)",
            "agibot-world/AgiBotWorld2026 ImitationLearning shards (HF card; per-archive info.json as read by "
            "third-party converters)",
            "agibot_world_2026_v21",
            agibot2026.URDF,
            agibot2026.layout,
            agibot2026.episode,
            (
                "index_map_per_archive",
                "camera_size_per_archive",
                "gripper_negative_closing",
                "arm_pose_in_moving_waist_frame",
                "differential_base_command",
            ),
            agibot2026.write_archives,
            adapt=agibot2026.adapt_contract,
        ),
        Replica(
            "realsource",
            "RealSource World, LeRobot v2.1 task folders (RS-02; the RealMan RM75's URDF stands in for its arms)",
            "RealSourceData/RealSource-World (HF card; vectors from a third-party converter)",
            "realsource_world_v21",
            realsource.URDF,
            realsource.layout,
            realsource.episode,
            (
                "state_width_per_copy",
                "quat_wxyz",
                "joints_in_degrees",
                "leader_arm_action",
                "lift_command_discrete",
            ),
            realsource.write_tasks,
            adapt=realsource.adapt_contract,
        ),
        Replica(
            "hy_embodied",
            "Hy-Embodied-0.5 VLA data, Lance tables with a LeRobot v3.0 schema (a handheld UMI rig)",
            "Tencent-Hunyuan/Hy-Embodied-0.5-VLA@8ba4c8cbdf42a4bcf0a19be4bd2841405dfe15e9 (README, loader)",
            "hy_embodied_lance",
            hy_embodied.URDF,
            hy_embodied.layout,
            hy_embodied.episode,
            (
                "lance_tables",
                "underscored_columns",
                "jpeg_bytes_in_columns",
                "gripper_mm_closing_increases",
                "action_grippers_only",
                "umi_world_frame",
            ),
            hy_embodied.write_tables,
            adapt=hy_embodied.adapt_contract,
        ),
        Replica(
            "galaxea",
            "Galaxea Open-World, LeRobot v2.1 (R1 Lite; the R1's URDF stands in)",
            "OpenGalaxea/GalaxeaVLA@de4599e1 docs/dataset.md",
            "galaxea_open_world_v21",
            galaxea.URDF,
            galaxea.layout,
            galaxea.episode,
            ("arm_state_7_of_6", "float64", "gripper_0_100"),
            lerobot_tree.write_v21,
        ),
    )
}


def contract_path(name: str) -> Path:
    return contracts_dir() / "corpus" / f"{REPLICAS[name].contract}.yaml"


def _replica(name: str) -> Replica:
    if name not in REPLICAS:
        raise EngineError(
            f"synth: unknown dataset {name!r}; choose one of {', '.join(REPLICAS)} "
            "(`dataengine synth --list-datasets`)"
        )
    return REPLICAS[name]


def _local_contract(r: Replica) -> str:
    """The shipped contract (merged onto its base where it `extends` one), its source and URDF pointed at the
    replica's folder."""
    from dataengine.contract.loader import load_contract

    doc = yaml.safe_load(load_contract(contract_path(r.name), semantic=False).text)
    doc["source"]["files"] = ["source"]
    if r.urdf is not None:
        doc["source"]["robot"]["urdf"] = "robot.urdf"
    head = f"# Replica of {r.title}: contracts/corpus/{r.contract}.yaml, source and URDF pointed here\n"
    if r.adapt is not None:
        head += f"# and {r.adapt(doc)}\n"
    return head + dump_yaml(doc)


def write_replica(
    out_dir: str | Path, name: str, episodes: int = 4, seed: int = 0, duration_s: float = 6.0, force=False
) -> dict:
    r = _replica(name)
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise EngineError(f"synth: {out} exists and is not empty (pass --force to replace it)")
    urdf = motion.urdf(r.urdf) if r.urdf is not None else None
    if urdf is not None and not urdf.is_file():
        raise EngineError(f"synth --dataset {name}: its URDF {urdf} is not here (../shared/data/urdf)")
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "source").mkdir(parents=True)
    try:
        made = [r.episode(e, seed, duration_s, episodes) for e in range(episodes)]
        r.writer(tmp / "source", r.layout(), [m[0] for m in made])
        if urdf is not None:
            shutil.copy(urdf, tmp / "robot.urdf")
        (tmp / "contract.yaml").write_text(_local_contract(r))
        truth = {
            "generator": f"dataengine synth --dataset {name}",
            "dataset": name,
            "upstream": r.upstream,
            "seed": seed,
            "quirks": list(r.quirks),
            "episodes": [
                {"index": e, "frames": len(m[1]["state"][next(iter(m[1]["state"]))]), **m[1]}
                for e, m in enumerate(made)
            ],
        }
        (tmp / "truth.json").write_text(json.dumps(truth, separators=(",", ":")) + "\n")
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return {"dataset": name, "episodes": episodes, "out": str(out), "contract": str(contract_path(name))}


def _profile(name: str) -> dict:
    """The shipped contract reading the replica; the replica's own where it adapts more than paths (HIW-500's
    crop, for its quarter-size head camera)."""
    if REPLICAS[name].adapt is not None:
        return {"contract": f"{name}/contract.yaml"}
    return {"contract": str(contract_path(name)), "sources": [f"{name}/source"]}


def corpus_replicas() -> list[str]:
    """The replicas of `--dataset all`: one per source release in the corpus (no second copy of DROID)."""
    return [k for k, r in REPLICAS.items() if r.release_of is None]


def write_all(out_dir: str | Path, episodes: int = 3, seed: int = 0, duration_s: float = 10.0) -> Path:
    """Every replica of the corpus (`corpus_replicas`) under OUT/<name>/ and OUT/corpus.yaml: a corpus of the shipped contracts themselves
    (contracts/corpus/), each reading its replica (or the replica's adapted copy, see `_profile`), for
    `dataengine corpus build` (output: OUT/corpus)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = corpus_replicas()
    for name in names:
        write_replica(out / name, name, episodes, seed, duration_s, force=True)
    n = len(names)
    doc = {
        "name": "paper_corpus_replicas",
        "output": "corpus",
        "profiles": [_profile(k) for k in names],
        # the paper's alpha; its cap of 0.2 needs five profiles or more, so fewer share 1.5 / n each
        "mixture": {"alpha": 0.4, "cap": 0.2 if n >= 5 else round(1.5 / n, 2)},
        "packing": {"data_file_mb": 100, "video_file_mb": 500},
        "executor": {"kind": "local", "workers": 2},
    }
    spec = out / "corpus.yaml"
    spec.write_text(
        "# The replicas of the paper corpus's public sources (`dataengine synth OUT --dataset all`), each read\n"
        "# by its shipped contract in contracts/corpus/\n" + dump_yaml(doc)
    )
    return spec


__all__ = ["REPLICAS", "Replica", "contract_path", "corpus_replicas", "write_all", "write_replica"]
