# LeRobot v2.1 Unitree G1 with Inspire hands (../shared/data/lerobot/unitree_g1_inspire_v21_subset):
# 7 arm joints and 6 normalised hand joints per side; only episodes 29 and 30 are present locally.
contract_version: 1
name: unitree_g1_inspire
description: G1 humanoid upper body, dual arm + dexterous hands, head camera.
source:
  format: lerobot
  files: ["../../shared/data/lerobot/unitree_g1_inspire_v21_subset"]
  revision: d1d3bb45f16a
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot: {name: unitree_g1_inspire, embodiment: g1_inspire_upper_body, base: legged, arms: 2}
  episodes: {mode: per_group}
cameras:
  - {view: primary, stream: observation.images.cam_high, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: left.joints,
     select: {names: [kLeftShoulderPitch, kLeftShoulderRoll, kLeftShoulderYaw, kLeftElbow, kLeftWristRoll,
                      kLeftWristPitch, kLeftWristYaw]}}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: right.joints,
     select: {names: [kRightShoulderPitch, kRightShoulderRoll, kRightShoulderYaw, kRightElbow, kRightWristRoll,
                      kRightWristPitch, kRightWristYaw]}}
  - {name: left_hand, kind: joints, role: state, stream: observation.state, path: "", unit: "1", target: left.hand,
     select: {indices: [14, 15, 16, 17, 18, 19]}}
  - {name: right_hand, kind: joints, role: state, stream: observation.state, path: "", unit: "1", target: right.hand,
     select: {indices: [20, 21, 22, 23, 24, 25]}}
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: left.joints,
     select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: right.joints,
     select: {indices: [7, 8, 9, 10, 11, 12, 13]}, action: {type: joint_target}}
  - {name: left_hand_cmd, kind: joints, role: action, stream: action, path: "", unit: "1", target: left.hand,
     select: {indices: [14, 15, 16, 17, 18, 19]}, action: {type: joint_target}}
  - {name: right_hand_cmd, kind: joints, role: action, stream: action, path: "", unit: "1", target: right.hand,
     select: {indices: [20, 21, 22, 23, 24, 25]}, action: {type: joint_target}}
