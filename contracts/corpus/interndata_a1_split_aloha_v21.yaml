# InternData-A1 (Shanghai AI Lab / InternRobotics), simulated split ALOHA (2x AgileX Piper) subsets:
# HF InternRobotics/InternData-A1, sim/<suite>/split_aloha/<task>, LeRobot v2.1, one dataset per robot and task.
# Follows the HF card and ../shared/CORPUS-SOURCES.md §6. Replica: `dataengine synth OUT --dataset interndata_split_aloha`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; split keys per arm: states.{left,right}_joint.position[6], states.*_gripper.position[1],
#   states.*_tcp_to_robot_pose[7] (xyz + quaternion); actions.* mirrors every states.* key; cameras
#   images.rgb.head, hand_left, hand_right. No per-value names are published: joints are read by index, in
#   the URDF's order [I].
# - [I] the quaternion is w, x, y, z (the generator writes the identity as [1, 0, 0, 0]); the FK check
#   (t1_fk_disagreement) holds the recorded pose to it and to the TCP link below.
# - [C] the gripper: metres, 0 = closed .. 0.10 m = open (InternDataEngine; [I] until the stats confirm it).
# - [I] the recorded pose is the Piper's flange (link6), each arm in its own base; the bases at y = +-0.3 m.
# - [I] actions are absolute joint targets; the action TCP pose is not read.
# Check on the real data first: `dataengine audit` (the gripper range); `dataengine plan` on a few episodes
# (t1_fk_disagreement decides the quaternion order, the TCP link and the arm placement); `dataengine view --source`.
contract_version: 1
name: interndata_split_aloha
description: InternData-A1 simulated split ALOHA (two 6-DoF Piper arms), absolute joint targets, the TCP pose as wxyz.
source:
  format: lerobot
  files: ["interndata_a1_split_aloha"]  # your download of one sim/<suite>/split_aloha/<task>; or pass its path
  revision: InternRobotics/InternData-A1
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: piper_split_aloha
    embodiment: interndata_split_aloha
    urdf: ../../../shared/data/urdf/piper/piper_description.urdf  # one arm; both arms share it
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: platform
frames:
  - {name: left_arm_base, parent: platform, transform: {xyz: [0.0, 0.3, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: platform, transform: {xyz: [0.0, -0.3, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: images.rgb.head, encoding: video}
  - {view: wrist_left, stream: images.rgb.hand_left, encoding: video}
  - {view: wrist_right, stream: images.rgb.hand_right, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: states.left_joint.position, path: "", unit: rad,
     target: left.joints, urdf_parent: left_arm_base, select: {indices: [0, 1, 2, 3, 4, 5]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: left_tcp
    kind: pose
    role: state
    stream: states.left_tcp_to_robot_pose
    target: left.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation: {path: "", indices: [3, 4, 5, 6], rotation: {convention: quat, order: wxyz}}  # [I]
    frame: {parent: left_arm_base, link: link6}  # [I] the TCP link
  - {name: left_grip, kind: gripper, role: state, stream: states.left_gripper.position, path: "",
     select: {indices: [0]}, unit: m, closed: 0.0, open: 0.1, target: left.gripper}
  - {name: left_q_cmd, kind: joints, role: action, stream: actions.left_joint.position, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: actions.left_gripper.position, path: "",
     select: {indices: [0]}, unit: m, closed: 0.0, open: 0.1, target: left.gripper,
     action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: states.right_joint.position, path: "", unit: rad,
     target: right.joints, urdf_parent: right_arm_base, select: {indices: [0, 1, 2, 3, 4, 5]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: right_tcp
    kind: pose
    role: state
    stream: states.right_tcp_to_robot_pose
    target: right.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation: {path: "", indices: [3, 4, 5, 6], rotation: {convention: quat, order: wxyz}}  # [I]
    frame: {parent: right_arm_base, link: link6}  # [I] the TCP link
  - {name: right_grip, kind: gripper, role: state, stream: states.right_gripper.position, path: "",
     select: {indices: [0]}, unit: m, closed: 0.0, open: 0.1, target: right.gripper}
  - {name: right_q_cmd, kind: joints, role: action, stream: actions.right_joint.position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: actions.right_gripper.position, path: "",
     select: {indices: [0]}, unit: m, closed: 0.0, open: 0.1, target: right.gripper,
     action: {type: joint_target}}
