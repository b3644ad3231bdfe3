# RoboCOIN, early release (realman, "build blocks"): RoboCoin-BAAI/robocoin-dataset@6473c4c756020c6cea0dcab91b6f9c32699f4bae
# examples/example_datas/example_dataset_{1,2}; metadata verbatim in ../shared/corpus-schemas/robocoin/, and
# ../shared/CORPUS-SOURCES.md §2. Replica: `dataengine synth OUT --dataset robocoin_realman`.
# The current release (observation.state / action, `names`, Euler angles, 26-D for Split ALOHA) differs:
# it needs its own contract per platform, not this one.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] LeRobot v2.1, 25 fps; the keys are `states` / `actions` float32[30] and their names sit under
#   `name` (not `names`), right arm first; selected here by those names, never by position.
# - [D] joints and gripper in rad, positions in m (device/device_info.json); quaternion x, y, z, w (names).
# - [D] both arms are RM65-B (6-DoF), yet 7 joint fields are listed: right/left_arm_joint_7 is not read
#   [I: template padding]; mapping it draws t1_zero_slot where it stays 0.
# - [I] the end-effector pose is the vendor SDK's flange (rm_65.urdf Link6) in its arm's base; the FK check
#   (t1_fk_disagreement) decides it on the real data. The README warns that SDK frames differ by platform.
# - [I] the arm bases at y = +-0.25 m; the gripper joint 0 rad closed, 0.8 rad open; action = commanded state.
# Check on the real data first: `dataengine audit` (the gripper's range), `dataengine plan` (the FK check),
# and `dataengine view --source` on one episode (the gripper direction).
contract_version: 1
name: robocoin_realman
description: Early RoboCOIN release, RealMan dual RM65-B arms, joint-space teleoperation, three cameras.
source:
  format: lerobot
  files: ["robocoin_realman"]  # your download; or pass the path to `dataengine convert`
  revision: 6473c4c756020c6cea0dcab91b6f9c32699f4bae
  schema_version: v2.1
  control_hz: 25
  time_key: timestamp
  robot:
    name: realman_dual_rm65
    embodiment: robocoin_realman
    urdf: ../../../shared/data/urdf/realman/rm_65.urdf  # one arm; both arms share it
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: platform
frames:
  - {name: left_arm_base, parent: platform, transform: {xyz: [0.0, 0.25, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: platform, transform: {xyz: [0.0, -0.25, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: observation.images.cam_high, encoding: video}
  - {view: wrist_left, stream: observation.images.cam_left_wrist, encoding: video}
  - {view: wrist_right, stream: observation.images.cam_right_wrist, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: right_q, kind: joints, role: state, stream: states, path: "", unit: rad, target: right.joints,
     urdf_parent: right_arm_base, select: {names: [right_arm_joint_1, right_arm_joint_2, right_arm_joint_3, right_arm_joint_4, right_arm_joint_5, right_arm_joint_6]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: right_eef
    kind: pose
    role: state
    stream: states
    target: right.eef
    position:
      path: ""
      unit: m
      names: [right_end_effector_positions_x, right_end_effector_positions_y, right_end_effector_positions_z]
    orientation:
      path: ""
      names: [right_end_effector_quat_x, right_end_effector_quat_y, right_end_effector_quat_z, right_end_effector_quat_w]
      rotation: {convention: quat, order: xyzw}
    frame: {parent: right_arm_base, link: Link6}  # [I] the vendor SDK's flange, in the arm's base
  - {name: right_grip, kind: gripper, role: state, stream: states, path: "", select: {names: [right_gripper_joint]},
     unit: rad, closed: 0.0, open: 0.8, target: right.gripper}  # [I] range and direction
  - {name: right_q_cmd, kind: joints, role: action, stream: actions, path: "", unit: rad, target: right.joints,
     select: {names: [right_arm_joint_1, right_arm_joint_2, right_arm_joint_3, right_arm_joint_4, right_arm_joint_5, right_arm_joint_6]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: actions, path: "",
     select: {names: [right_gripper_joint]}, unit: rad, closed: 0.0, open: 0.8, target: right.gripper,
     action: {type: joint_target}}
  - {name: left_q, kind: joints, role: state, stream: states, path: "", unit: rad, target: left.joints,
     urdf_parent: left_arm_base, select: {names: [left_arm_joint_1, left_arm_joint_2, left_arm_joint_3, left_arm_joint_4, left_arm_joint_5, left_arm_joint_6]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - name: left_eef
    kind: pose
    role: state
    stream: states
    target: left.eef
    position:
      path: ""
      unit: m
      names: [left_end_effector_positions_x, left_end_effector_positions_y, left_end_effector_positions_z]
    orientation:
      path: ""
      names: [left_end_effector_quat_x, left_end_effector_quat_y, left_end_effector_quat_z, left_end_effector_quat_w]
      rotation: {convention: quat, order: xyzw}
    frame: {parent: left_arm_base, link: Link6}  # [I] the vendor SDK's flange, in the arm's base
  - {name: left_grip, kind: gripper, role: state, stream: states, path: "", select: {names: [left_gripper_joint]},
     unit: rad, closed: 0.0, open: 0.8, target: left.gripper}  # [I] range and direction
  - {name: left_q_cmd, kind: joints, role: action, stream: actions, path: "", unit: rad, target: left.joints,
     select: {names: [left_arm_joint_1, left_arm_joint_2, left_arm_joint_3, left_arm_joint_4, left_arm_joint_5, left_arm_joint_6]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: actions, path: "",
     select: {names: [left_gripper_joint]}, unit: rad, closed: 0.0, open: 0.8, target: left.gripper,
     action: {type: joint_target}}
