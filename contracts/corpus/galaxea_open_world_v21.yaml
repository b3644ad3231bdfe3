# Galaxea Open-World Dataset (Galaxea AI), LeRobot release: HF OpenGalaxea/Open-Galaxea-Dataset, one v2.1
# dataset per task archive (lerobot/*.tar.gz). Follows OpenGalaxea/GalaxeaVLA@de4599e1 docs/dataset.md and
# @93e76bbe configs/data/r1lite.yaml, and ../shared/CORPUS-SOURCES.md §8. Replica: `--dataset galaxea`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 15 fps; float64 features; state arm [7] for a 6-DoF arm, read 0:6 as the maintainers' loader does;
#   action arm [6] = absolute joint targets; torso state [4] (no torso action); a stereo head pair, of which
#   head_rgb is the primary view.
# - [I] the gripper's scale in the LeRobot data is undocumented: 0 = closed .. 100 = open, the RLDS release's.
# - [I] R1 Lite has no public URDF (GalaxeaVLA #12; userguide-galaxea/URDF #2): the Galaxea R1's stands in,
#   and its 4 torso joints match the state's 4 (the R1 Lite's URDF is said to have 3, GalaxeaVLA #32).
#   The TCP by FK through the torso; the recorded ee_pose (xyzw, in the moving torso frame) is not read.
# - [D] the chassis state is the IMU, not odometry, and the chassis command has no measured twist beside it:
#   neither is read (body.base_vel stays unmapped).
# Check on the real data first: `dataengine audit` (the gripper's range), `dataengine plan` (the joint
# limits and velocity checks against the stand-in URDF), `dataengine view --source`.
contract_version: 1
name: galaxea_open_world
description: Galaxea Open-World, R1 Lite (dual 6-DoF arms, torso, omni base), absolute joint targets.
source:
  format: lerobot
  files: ["open_galaxea_task"]  # one unpacked task archive; or pass its path to `dataengine convert`
  revision: OpenGalaxea/Open-Galaxea-Dataset
  schema_version: v2.1
  control_hz: 15
  time_key: timestamp
  robot:
    name: galaxea_r1_lite
    embodiment: galaxea_r1_lite
    urdf: ../../../shared/data/urdf/galaxea_r1/r1_robot.urdf  # the R1 stands in for the R1 Lite [I]
    base: omni
    arms: 2
  episodes: {mode: per_group}
canonical_frame: base_link
cameras:
  - {view: primary, stream: observation.images.head_rgb, encoding: video}
  - {view: wrist_left, stream: observation.images.left_wrist_rgb, encoding: video}
  - {view: wrist_right, stream: observation.images.right_wrist_rgb, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: torso, kind: joints, role: state, stream: observation.state.torso, path: "", unit: rad,
     target: body.torso, select: {indices: [0, 1, 2, 3]}, urdf_joints: [torso_joint1, torso_joint2, torso_joint3, torso_joint4]}
  - {name: left_q, kind: joints, role: state, stream: observation.state.left_arm, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5]},  # 0:6, as Galaxea's own loader reads it
     urdf_joints: [left_arm_joint1, left_arm_joint2, left_arm_joint3, left_arm_joint4, left_arm_joint5, left_arm_joint6],
     velocity: {stream: observation.state.left_arm.velocities, path: "", indices: [0, 1, 2, 3, 4, 5], unit: rad/s}}
  - {name: left_eef, kind: fk_pose, role: state, target: left.eef, joints: left_q, link: left_arm_link6,
     parent: base_link}
  - {name: left_grip, kind: gripper, role: state, stream: observation.state.left_gripper, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 100.0, target: left.gripper}  # [I] scale and direction
  - {name: left_q_cmd, kind: joints, role: action, stream: action.left_arm, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action.left_gripper, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 100.0, target: left.gripper,
     action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: observation.state.right_arm, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5]},  # 0:6, as Galaxea's own loader reads it
     urdf_joints: [right_arm_joint1, right_arm_joint2, right_arm_joint3, right_arm_joint4, right_arm_joint5, right_arm_joint6],
     velocity: {stream: observation.state.right_arm.velocities, path: "", indices: [0, 1, 2, 3, 4, 5], unit: rad/s}}
  - {name: right_eef, kind: fk_pose, role: state, target: right.eef, joints: right_q, link: right_arm_link6,
     parent: base_link}
  - {name: right_grip, kind: gripper, role: state, stream: observation.state.right_gripper, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 100.0, target: right.gripper}  # [I] scale and direction
  - {name: right_q_cmd, kind: joints, role: action, stream: action.right_arm, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action.right_gripper, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 100.0, target: right.gripper,
     action: {type: joint_target}}
