# BEHAVIOR-1K 2026 challenge demos (Stanford; OmniGibson; Galaxea R1 Pro): HF behavior-1k/2026-challenge-demos,
# LeRobot v3.0, one chunk per task. Follows the HF tag v3.0 (commit 4f50b44796641a4d526a19d9aeadc8aa51e2f2c2),
# StanfordVL/BEHAVIOR-1K's eval_utils.py and r1pro.yaml, and ../shared/CORPUS-SOURCES.md §3b.
# Replica: `dataengine synth OUT --dataset behavior_2026`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; observation.state float32[61] and action float32[23], names null (#2321): read by index, as
#   the maintainers' code lays them out (base_qvel 0:3; left arm qpos 3:10, qvel 10:17, eef pos 17:20,
#   quat 20:24, gripper qpos 24:26; right arm 28:53 the same; trunk qpos 53:57, qvel 57:61).
# - [D] pin the revision: before the v3.0 tag the arm, gripper and trunk qvel were not velocities (#2325);
#   the measured velocities are read here, so t1_joint_velocity flags an older download.
# - [D] action: base (vx, vy, wz) in [-1, 1]; torso, arms = absolute joint positions; grippers in [-1, 1].
# - [C] the base command's range is 0.75 m/s, 0.75 m/s, 1 rad/s (`scale` below).
# - [I] grippers: -1 = close, +1 = open; the state's first finger, 0 .. 0.05 m [D, PR #1841].
# - [I] the EEF pose is relative to the robot root (base_link), quaternion xyzw (OmniGibson's convention),
#   at r1pro.urdf's {left,right}_gripper_link (the OmniGibson asset's own eef link is not in this URDF);
#   t1_fk_disagreement decides both on the real data.
# - [D] base_qvel is robot-local at the tag (PR #2320, v3.9.1); world-frame in older releases.
# - [D] 2026 `episode_index` restarts per task (#2310): convert one task chunk per profile, or check that
#   the episode keys stay unique.
# Check on the real data first: `dataengine audit` (61 and 23 values), `dataengine plan` on a few episodes
# (t1_fk_disagreement: the quaternion order and EEF link; t1_joint_velocity: the revision),
# `dataengine view --source`.
contract_version: 1
name: behavior_1k_2026
description: BEHAVIOR-1K 2026 challenge demos, Galaxea R1 Pro in OmniGibson (torso, two 7-DoF arms, holonomic base).
source:
  format: lerobot
  files: ["behavior_2026_challenge_demos"]  # your download (tag v3.0); or pass its path to `dataengine convert`
  revision: 4f50b44796641a4d526a19d9aeadc8aa51e2f2c2
  schema_version: v3.0
  control_hz: 30
  time_key: timestamp
  robot:
    name: galaxea_r1_pro
    embodiment: behavior_r1_pro
    urdf: ../../../shared/data/urdf/galaxea_r1/r1pro.urdf
    base: omni
    arms: 2
  episodes: {mode: per_group}
canonical_frame: base_link
cameras:
  - {view: primary, stream: observation.images.rgb.head, encoding: video}
  - {view: wrist_left, stream: observation.images.rgb.left_wrist, encoding: video}
  - {view: wrist_right, stream: observation.images.rgb.right_wrist, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: base_twist, kind: base_velocity, role: state, stream: observation.state, frame: base,
     linear: {path: "", unit: m/s, indices: [0, 1]}, angular: {path: "", unit: rad/s, indices: [2]}}
  - {name: trunk, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: body.torso,
     select: {indices: [53, 54, 55, 56]}, urdf_joints: [torso_joint1, torso_joint2, torso_joint3, torso_joint4],
     velocity: {stream: observation.state, path: "", indices: [57, 58, 59, 60], unit: rad/s}}
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: left.joints,
     select: {indices: [3, 4, 5, 6, 7, 8, 9]},
     urdf_joints: [left_arm_joint1, left_arm_joint2, left_arm_joint3, left_arm_joint4, left_arm_joint5, left_arm_joint6, left_arm_joint7],
     velocity: {stream: observation.state, path: "", indices: [10, 11, 12, 13, 14, 15, 16], unit: rad/s}}
  - name: left_eef
    kind: pose
    role: state
    stream: observation.state
    target: left.eef
    position: {path: "", unit: m, indices: [17, 18, 19]}
    orientation: {path: "", indices: [20, 21, 22, 23], rotation: {convention: quat, order: xyzw}}  # [I]
    frame: {parent: base_link, link: left_gripper_link}  # [I] the EEF link
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {indices: [24]},
     unit: m, closed: 0.0, open: 0.05, target: left.gripper}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: right.joints,
     select: {indices: [28, 29, 30, 31, 32, 33, 34]},
     urdf_joints: [right_arm_joint1, right_arm_joint2, right_arm_joint3, right_arm_joint4, right_arm_joint5, right_arm_joint6, right_arm_joint7],
     velocity: {stream: observation.state, path: "", indices: [35, 36, 37, 38, 39, 40, 41], unit: rad/s}}
  - name: right_eef
    kind: pose
    role: state
    stream: observation.state
    target: right.eef
    position: {path: "", unit: m, indices: [42, 43, 44]}
    orientation: {path: "", indices: [45, 46, 47, 48], rotation: {convention: quat, order: xyzw}}  # [I]
    frame: {parent: base_link, link: right_gripper_link}  # [I] the EEF link
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {indices: [49]},
     unit: m, closed: 0.0, open: 0.05, target: right.gripper}
  - {name: base_cmd, kind: base_velocity, role: action, stream: action, frame: base, action: {type: velocity},
     linear: {path: "", unit: m/s, indices: [0, 1], scale: 0.75}, angular: {path: "", unit: rad/s, indices: [2]}}
  - {name: trunk_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: body.torso,
     select: {indices: [3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: left.joints,
     select: {indices: [7, 8, 9, 10, 11, 12, 13]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {indices: [14]},
     unit: "1", closed: -1.0, open: 1.0, target: left.gripper, action: {type: joint_target}}  # [I] -1 = close
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: right.joints,
     select: {indices: [15, 16, 17, 18, 19, 20, 21]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {indices: [22]},
     unit: "1", closed: -1.0, open: 1.0, target: right.gripper, action: {type: joint_target}}  # [I] -1 = close
