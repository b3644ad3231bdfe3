# InternData-A1 (Shanghai AI Lab / InternRobotics), simulated AgiBot Genie-1 subsets:
# HF InternRobotics/InternData-A1, sim/<suite>/genie1/<task>, LeRobot v2.1, one dataset per robot and task.
# Follows the HF card and ../shared/CORPUS-SOURCES.md §6. Replica: `dataengine synth OUT --dataset interndata_genie1`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; split keys per arm: states.{left,right}_joint.position[7], states.*_gripper.position[1],
#   states.*_tcp_to_robot_pose[7] (xyz + quaternion); actions.* mirrors every states.* key; cameras
#   images.rgb.head, hand_left, hand_right. No per-value names are published: joints are read by index, in
#   the URDF's order [I].
# - [I] the quaternion is w, x, y, z (the generator writes the identity as [1, 0, 0, 0]); the FK check
#   (t1_fk_disagreement) holds the recorded pose to it and to the TCP link below.
# - [C] the gripper: a normalised opening, about 0.4 = closed .. 1.0 = open (InternDataEngine; treat as [I] until the
#   stats confirm it).
# - [I] the TCP is gripper_{l,r}_center_link (0.143 m past the flange) in base_link, the two body
#   joints (not in the state) at 0.
# - [I] actions are absolute joint targets; the action TCP pose is not read.
# Check on the real data first: `dataengine audit` (the gripper range); `dataengine plan` on a few episodes
# (t1_fk_disagreement decides the quaternion order, the TCP link and the body joints' pose); `dataengine view --source`.
contract_version: 1
name: interndata_genie1
description: InternData-A1 simulated AgiBot Genie-1 (two 7-DoF arms), absolute joint targets, the TCP pose as wxyz.
source:
  format: lerobot
  files: ["interndata_a1_genie1"]  # your download of one sim/<suite>/genie1/<task>; or pass its path
  revision: InternRobotics/InternData-A1
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: agibot_genie1
    embodiment: interndata_genie1
    urdf: ../../../shared/data/urdf/agibot_g1/G1_omnipicker.urdf
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: base_link
cameras:
  - {view: primary, stream: images.rgb.head, encoding: video}
  - {view: wrist_left, stream: images.rgb.hand_left, encoding: video}
  - {view: wrist_right, stream: images.rgb.hand_right, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: states.left_joint.position, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]},
     urdf_joints: [idx21_arm_l_joint1, idx22_arm_l_joint2, idx23_arm_l_joint3, idx24_arm_l_joint4, idx25_arm_l_joint5, idx26_arm_l_joint6, idx27_arm_l_joint7]}
  - name: left_tcp
    kind: pose
    role: state
    stream: states.left_tcp_to_robot_pose
    target: left.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation: {path: "", indices: [3, 4, 5, 6], rotation: {convention: quat, order: wxyz}}  # [I]
    frame: {parent: base_link, link: gripper_l_center_link}  # [I] the TCP link
  - {name: left_grip, kind: gripper, role: state, stream: states.left_gripper.position, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.4, open: 1.0, target: left.gripper}
  - {name: left_q_cmd, kind: joints, role: action, stream: actions.left_joint.position, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: actions.left_gripper.position, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.4, open: 1.0, target: left.gripper,
     action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: states.right_joint.position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]},
     urdf_joints: [idx61_arm_r_joint1, idx62_arm_r_joint2, idx63_arm_r_joint3, idx64_arm_r_joint4, idx65_arm_r_joint5, idx66_arm_r_joint6, idx67_arm_r_joint7]}
  - name: right_tcp
    kind: pose
    role: state
    stream: states.right_tcp_to_robot_pose
    target: right.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation: {path: "", indices: [3, 4, 5, 6], rotation: {convention: quat, order: wxyz}}  # [I]
    frame: {parent: base_link, link: gripper_r_center_link}  # [I] the TCP link
  - {name: right_grip, kind: gripper, role: state, stream: states.right_gripper.position, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.4, open: 1.0, target: right.gripper}
  - {name: right_q_cmd, kind: joints, role: action, stream: actions.right_joint.position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: actions.right_gripper.position, path: "",
     select: {indices: [0]}, unit: "1", closed: 0.4, open: 1.0, target: right.gripper,
     action: {type: joint_target}}
