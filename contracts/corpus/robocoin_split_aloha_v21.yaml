# RoboCOIN (BAAI / FlagOpen), current release, platform Split ALOHA (AgileX Cobot Magic, two Piper arms): one
# HF dataset per platform and task (e.g. RoboCOIN/Split_aloha_fold_the_pants), LeRobot v2.1. Follows
# FlagOpen/RoboCOIN-DataManager@775ad10417fb03962dcdd2430a2203ecc812ff97 assets/dataset_info/
# Split_aloha_fold_the_pants.yaml, FlagOpen/RoboCOIN@b3261fe7 README.md and ../shared/CORPUS-SOURCES.md §2.
# Replica: `dataengine synth OUT --dataset robocoin_split_aloha`. Other platforms need their own contracts
# (their vectors, grippers and fps differ: r1_lite 0..1 against r1_lite_v2 0..100, #33; 50 fps AgileX subsets).
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps (this task; check info.json's fps per subset); state and action [26], named with their units
#   (`_rad`, `_m`), left arm first; AV1 cameras cam_high_rgb 720 x 1280 and two wrists 480 x 640.
# - [D] `{side}_gripper_open` is 0 = closed .. 1 = open.
# - [D] the action repeats the state's layout: absolute joint targets (the EEF values are not read).
# - [I] `{side}_eef_pos_*`, `{side}_eef_rot_euler_*` are the Piper SDK's flange (link6) in its arm's base,
#   as extrinsic x-y-z Euler angles; the README warns that SDK frames differ per platform, so
#   t1_fk_disagreement decides on the real data.
# - [I] the arm bases stand at y = +-0.3 m.
# - `eef_sim_pose_*` (a unified frame whose per-platform origin is not published) and the auto-generated
#   annotation features are not read.
# Check on the real data first: `dataengine audit` (the names, fps), `dataengine plan` on a few episodes
# (t1_fk_disagreement: the Euler sequence and the flange), `dataengine view --source`.
contract_version: 1
name: robocoin_split_aloha
description: RoboCOIN current release, Split ALOHA (two AgileX Piper arms), absolute joint targets, three cameras.
source:
  format: lerobot
  files: ["robocoin/Split_aloha_*"]  # every Split ALOHA task; or pass them to `dataengine convert`
  revision: FlagOpen/RoboCOIN-DataManager@775ad10417fb03962dcdd2430a2203ecc812ff97
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: split_aloha_piper
    embodiment: robocoin_split_aloha
    urdf: ../../../shared/data/urdf/piper/piper_description.urdf  # one arm; both arms share it
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: platform
frames:
  - {name: left_arm_base, parent: platform, transform: {xyz: [0.0, 0.3, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: platform, transform: {xyz: [0.0, -0.3, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: observation.images.cam_high_rgb, encoding: video}
  - {view: wrist_left, stream: observation.images.cam_left_wrist_rgb, encoding: video}
  - {view: wrist_right, stream: observation.images.cam_right_wrist_rgb, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: left.joints,
     urdf_parent: left_arm_base, select: {names: [left_arm_joint_1_rad, left_arm_joint_2_rad, left_arm_joint_3_rad, left_arm_joint_4_rad, left_arm_joint_5_rad, left_arm_joint_6_rad]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: left_eef
    kind: pose
    role: state
    stream: observation.state
    target: left.eef
    position: {path: "", unit: m, names: [left_eef_pos_x_m, left_eef_pos_y_m, left_eef_pos_z_m]}
    orientation:
      path: ""
      names: [left_eef_rot_euler_x_rad, left_eef_rot_euler_y_rad, left_eef_rot_euler_z_rad]
      rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}  # [I] the SDK's sequence
    frame: {parent: left_arm_base, link: link6}  # [I] the SDK's flange, in the arm's base
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {names: [left_gripper_open]},
     unit: "1", closed: 0.0, open: 1.0, target: left.gripper}
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: left.joints,
     select: {names: [left_arm_joint_1_rad, left_arm_joint_2_rad, left_arm_joint_3_rad, left_arm_joint_4_rad, left_arm_joint_5_rad, left_arm_joint_6_rad]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [left_gripper_open]},
     unit: "1", closed: 0.0, open: 1.0, target: left.gripper, action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: right.joints,
     urdf_parent: right_arm_base, select: {names: [right_arm_joint_1_rad, right_arm_joint_2_rad, right_arm_joint_3_rad, right_arm_joint_4_rad, right_arm_joint_5_rad, right_arm_joint_6_rad]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: right_eef
    kind: pose
    role: state
    stream: observation.state
    target: right.eef
    position: {path: "", unit: m, names: [right_eef_pos_x_m, right_eef_pos_y_m, right_eef_pos_z_m]}
    orientation:
      path: ""
      names: [right_eef_rot_euler_x_rad, right_eef_rot_euler_y_rad, right_eef_rot_euler_z_rad]
      rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}  # [I] the SDK's sequence
    frame: {parent: right_arm_base, link: link6}  # [I] the SDK's flange, in the arm's base
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {names: [right_gripper_open]},
     unit: "1", closed: 0.0, open: 1.0, target: right.gripper}
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: right.joints,
     select: {names: [right_arm_joint_1_rad, right_arm_joint_2_rad, right_arm_joint_3_rad, right_arm_joint_4_rad, right_arm_joint_5_rad, right_arm_joint_6_rad]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [right_gripper_open]},
     unit: "1", closed: 0.0, open: 1.0, target: right.gripper, action: {type: joint_target}}
