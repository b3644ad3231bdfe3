# DROID 1.0.1 (Khazatsky et al. 2024), LeRobot v3.0 port: lerobot/droid_1.0.1 (cadene/droid_1.0.1 is v2.1).
# Follows: the HF card and huggingface/lerobot@7427f318 examples/port_datasets/port_droid.py, and
# ../shared/CORPUS-SOURCES.md §9. Replica: `dataengine synth OUT --dataset droid`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 15 fps; Franka Panda + Robotiq 2F-85; observation.state.joint_position[7] (rad, names joint_0..6),
#   .gripper_position[1], .cartesian_position[6] (x y z in m, roll pitch yaw in rad) in the robot base.
# - [C] action.joint_position = absolute joint targets (the port's `action`[8] is joints + gripper);
#   the RLDS `action` / the port's action.original is ambiguous (docs: joint velocities; names:
#   Cartesian velocity), so it is not read.
# - [D] cartesian_position is the wrist (flange, URDF panda_link8), not the TCP (DROID issue #2): the
#   pose field names that link, so Tier 1 checks it against FK of the joints (t1_fk_disagreement).
#   The Robotiq TCP offset is not published with the data [I]: the EEF slots hold the flange pose.
# - [I] Euler sequence extrinsic xyz (scipy "xyz", as DROID's code uses); a wrong sequence fails the same
#   FK check.
# - [I] gripper_position 0 = open, 1 = closed (DROID/Robotiq convention): closed 1.0, open 0.0.
# - [D] many idle steps (Tier 3 trims a still prefix or suffix); failures are included
#   (is_episode_successful false), and the engine converts them: filter them when mixing.
# - [D] the port fills task_category from building: the language is the task (= language_instruction).
# Check on the real data first: `dataengine audit`, and `dataengine view --source` on one episode (the
# gripper closes on the object; the EEF follows the wrist camera).
contract_version: 1
name: droid
description: DROID 1.0.1 LeRobot v3.0 port, Franka Panda with a Robotiq 2F-85, absolute joint targets.
source:
  format: lerobot
  files: ["droid_1.0.1"]  # your download; or pass the path to `dataengine convert`
  revision: lerobot/droid_1.0.1
  schema_version: v3.0
  control_hz: 15
  time_key: timestamp
  robot:
    name: franka_panda_robotiq
    embodiment: droid_franka
    urdf: ../../../shared/data/urdf/panda/urdf/panda.urdf
    base: fixed
    arms: 1
  episodes: {mode: per_group}
canonical_frame: panda_link0
cameras:
  - {view: primary, stream: observation.images.exterior_1_left, encoding: video}
  - {view: wrist_right, stream: observation.images.wrist_left, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: q, kind: joints, role: state, stream: observation.state.joint_position, path: "", unit: rad,
     target: right.joints, select: {names: [joint_0, joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]},
     urdf_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]}
  - name: eef
    kind: pose
    role: state
    stream: observation.state.cartesian_position
    target: right.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation:
      path: ""
      indices: [3, 4, 5]
      rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}
    frame: {parent: panda_link0, link: panda_link8}
  - {name: grip, kind: gripper, role: state, stream: observation.state.gripper_position, path: "",
     select: {indices: [0]}, unit: "1", closed: 1.0, open: 0.0, target: right.gripper}
  - {name: q_cmd, kind: joints, role: action, stream: action.joint_position, path: "", unit: rad,
     target: right.joints, select: {names: [joint_0, joint_1, joint_2, joint_3, joint_4, joint_5, joint_6]},
     action: {type: joint_target}}
  - {name: grip_cmd, kind: gripper, role: action, stream: action.gripper_position, path: "",
     select: {indices: [0]}, unit: "1", closed: 1.0, open: 0.0, target: right.gripper,
     action: {type: joint_target}}
