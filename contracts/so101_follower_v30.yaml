# LeRobot v3.0 SO-101 follower arm (../shared/data/lerobot/so101_v30): 5 joints + gripper, radians,
# joint-space teleoperation, one wrist camera. A single arm fills the right block.
contract_version: 1
name: so101_follower
description: SO-101 follower, converted from ROS 2 bags upstream; state j0..j4 arm, j5 gripper.
source:
  format: lerobot
  files: ["../../shared/data/lerobot/so101_v30"]
  revision: 4af86b6480a2
  schema_version: v3.0
  control_hz: 30
  time_key: timestamp
  robot: {name: so101_follower, embodiment: so101_follower, base: fixed, arms: 1}
  episodes: {mode: per_group}
cameras:
  - {view: wrist_right, stream: observation.images.wrist, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: q, kind: joints, role: state, stream: observation.state, path: "",
     select: {names: [j0, j1, j2, j3, j4]}, unit: rad, target: right.joints}
  - {name: grip, kind: gripper, role: state, stream: observation.state, path: "", select: {names: [j5]},
     unit: rad, closed: 0.0, open: 1.6, target: right.gripper}
  - {name: q_cmd, kind: joints, role: action, stream: action, path: "", select: {names: [j0, j1, j2, j3, j4]},
     unit: rad, target: right.joints, action: {type: joint_target}}
  - {name: grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [j5]}, unit: rad,
     closed: 0.0, open: 1.6, target: right.gripper, action: {type: joint_target}}
