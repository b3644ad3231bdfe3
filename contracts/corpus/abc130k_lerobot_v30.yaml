# ABC-130k (XDOF / Amazon FAR), LeRobot v3.0 port: lerobot/abc_130k_v3_{train,val,smoke}.
# Follows: HF lerobot/abc_130k_v3_smoke rev b342a0ff262195d49bae3eece6e3f40c6e1dbe15 (train rev 68651e49)
# and ../shared/CORPUS-SOURCES.md §1. Replica: `dataengine synth OUT --dataset abc130k`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; observation.state / action float32[14] named left_joint_1..6, left_gripper,
#   right_joint_1..6, right_gripper (selected here by those names, never by position); joints in rad;
#   action = the leader arm's commanded joints; cameras top, left_wrist, right_wrist (224 x 224, AV1).
# - [C] gripper 0 = closed, 1 = open (finger opening / 0.0475 m); the measured state overshoots 1, so the
#   gripper fields accept 5 % beyond open (`tolerance: 0.05`) before t1_gripper_range flags a frame.
# - [C] TCP = the flange (`tcp_site`, URDF link `gripper`) + 0.1347 m along its z axis, each arm in its
#   own base frame. That the URDF's `gripper` frame has the MJCF site's z axis is [I].
# - [I] where the two arm bases stand: +-0.3 m on y here. Not published in the port; read it from
#   amazon-far/abc assets/put_bottles/scene.xml before mixing the EEF slots with other sources.
# - [D] the exporter fills a missing topic with zeros: the engine's t1_zero_filled finding masks such a
#   block for the episode (it does not decide anything from the contract).
# Check on the real data first: `dataengine audit` (the 14 names), `dataengine view --source` on one
# episode (the gripper direction: closed in the middle of a pick), and the arm placement above.
contract_version: 1
name: abc130k
description: ABC-130k LeRobot v3.0 port, two static I2RT YAM arms, joint-space leader-follower teleoperation.
source:
  format: lerobot
  files: ["abc_130k_v3_train"]  # your download; or pass the path to `dataengine convert`
  revision: b342a0ff262195d49bae3eece6e3f40c6e1dbe15
  schema_version: v3.0
  control_hz: 30
  time_key: timestamp
  robot:
    name: yam_bimanual
    embodiment: abc_yam_bimanual
    urdf: ../../../shared/data/urdf/i2rt_yam/yam.urdf  # one arm; both arms share it
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: workcell
frames:
  - {name: left_arm_base, parent: workcell, transform: {xyz: [0.0, 0.3, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: workcell, transform: {xyz: [0.0, -0.3, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: observation.images.top, encoding: video}
  - {view: wrist_left, stream: observation.images.left_wrist, encoding: video}
  - {view: wrist_right, stream: observation.images.right_wrist, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad,
     target: left.joints, urdf_parent: left_arm_base,
     select: {names: [left_joint_1, left_joint_2, left_joint_3, left_joint_4, left_joint_5, left_joint_6]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad,
     target: right.joints, urdf_parent: right_arm_base,
     select: {names: [right_joint_1, right_joint_2, right_joint_3, right_joint_4, right_joint_5, right_joint_6]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - {name: left_eef, kind: fk_pose, role: state, target: left.eef, joints: left_q, link: gripper,
     parent: left_arm_base, tcp: {xyz: [0.0, 0.0, 0.1347], unit: m}}
  - {name: right_eef, kind: fk_pose, role: state, target: right.eef, joints: right_q, link: gripper,
     parent: right_arm_base, tcp: {xyz: [0.0, 0.0, 0.1347], unit: m}}
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "",
     select: {names: [left_gripper]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: left.gripper}
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "",
     select: {names: [right_gripper]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: right.gripper}
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: left.joints,
     select: {names: [left_joint_1, left_joint_2, left_joint_3, left_joint_4, left_joint_5, left_joint_6]},
     action: {type: joint_target}}
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: right.joints,
     select: {names: [right_joint_1, right_joint_2, right_joint_3, right_joint_4, right_joint_5, right_joint_6]},
     action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [left_gripper]},
     unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: left.gripper, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [right_gripper]},
     unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: right.gripper, action: {type: joint_target}}
