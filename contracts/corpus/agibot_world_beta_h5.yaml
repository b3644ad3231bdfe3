# AgiBot World Beta (AgiBot Genie-1, robot_type a2d): HF agibot-world/AgiBotWorld-Beta, webdataset tars
# unpacked side by side: proprio_stats/<task>/<episode>/proprio_stats.h5 (one episode per file, datasets at
# its root), observations/<task>/<episode>/videos/*.mp4, task_info/task_<task>.json. Follows the HF card and
# ../shared/CORPUS-SOURCES.md §5 (shapes from third-party converters; the official converter, removed on
# 2025-09-18, targets LeRobot v2.0 without EEF poses). Replica: `dataengine synth OUT --dataset agibot_beta`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; `timestamp` int64 ns; joints 14 (left arm 7, right 7) in rad; head (yaw, pitch); waist
#   (pitch rad, lift m) [C]: the URDF's idx02_body_joint2 then idx01_body_joint1.
# - [D] state/end/* is the flange in the base, waist included, quaternion xyzw [D]; [C] about 0.3 m lower
#   than FK of the URDF: read in a frame 0.3 m above base_link, and t1_fk_disagreement holds it to FK.
# - [D] action/effector/position 0 = open .. 1 = closed. The state's effector is contested: [C] 35 =
#   closed .. 120 = open here (InternData-A1's a2d notes); t1_gripper_direction says so on the real data if
#   the state moves against its command.
# - [D] action/robot/velocity: (x velocity, yaw rate) of a differential base.
# - [C] state/robot/* (odometry) is often all zeros: not read.
# - [C] "dirty" tasks (352, 354, 359, 361, 368, 376, 377, 410, 414, 421) have more action rows than state
#   rows: such an episode is rejected naming the key and both counts. Corrupted mp4s (tasks 380, 384, 428,
#   460, 505, 510, 711) reject their episode naming the file. Dexterous-hand subsets (effector [N, 12])
#   need their own contract.
# - Language: the episode's `task_name` in task_info/task_<task>.json.
# Check on the real data first: `dataengine audit` on a few proprio_stats.h5 (the effector's range),
# `dataengine plan` on a task (t1_fk_disagreement: the 0.3 m and the flange link; t1_gripper_direction),
# `dataengine view --source`.
contract_version: 1
name: agibot_world_beta
description: AgiBot World Beta, AgiBot Genie-1 (two 7-DoF arms, 2-DoF head, waist pitch and lift, wheeled base), absolute joint targets.
source:
  format: hdf5
  files: ["agibot_world_beta/proprio_stats/*/*/proprio_stats.h5"]  # the unpacked release
  revision: agibot-world/AgiBotWorld-Beta
  control_hz: 30
  time_key: timestamp
  time_unit: ns
  sidecars:
    videos: "../../../observations/{task}/{episode}/videos/{video_key}.mp4"
    metadata: "../../../task_info/task_{task}.json"
    match: episode_id
  robot:
    name: agibot_g1
    embodiment: agibot_g1
    urdf: ../../../shared/data/urdf/agibot_g1/G1_omnipicker.urdf
    base: differential
    arms: 2
  episodes: {mode: per_file}
canonical_frame: base_link
frames:
  - {name: end_reference, parent: base_link, transform: {xyz: [0.0, 0.0, 0.3], unit: m}}  # [C] the 0.3 m
cameras:
  - {view: primary, stream: head_color, encoding: video}
  - {view: wrist_left, stream: hand_left_color, encoding: video}
  - {view: wrist_right, stream: hand_right_color, encoding: video}
language: {source: metadata, key: task_name}
control: {supervision: joint, action_source: stream}
fields:
  - {name: lift, kind: joints, role: state, stream: state/waist/position, path: "", unit: m, target: body.lift,
     select: {indices: [1]}, urdf_joints: [idx01_body_joint1]}
  - {name: waist_pitch, kind: joints, role: state, stream: state/waist/position, path: "", unit: rad,
     target: body.torso, select: {indices: [0]}, urdf_joints: [idx02_body_joint2]}
  - {name: head, kind: joints, role: state, stream: state/head/position, path: "", unit: rad, target: body.head,
     select: {indices: [0, 1]}, urdf_joints: [idx11_head_joint1, idx12_head_joint2]}
  - {name: left_q, kind: joints, role: state, stream: state/joint/position, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]},
     urdf_joints: [idx21_arm_l_joint1, idx22_arm_l_joint2, idx23_arm_l_joint3, idx24_arm_l_joint4, idx25_arm_l_joint5, idx26_arm_l_joint6, idx27_arm_l_joint7]}
  - name: left_eef
    kind: pose
    role: state
    stream: state/end/position
    target: left.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation: {path: "", stream: state/end/orientation, indices: [0, 1, 2, 3], rotation: {convention: quat, order: xyzw}}
    frame: {parent: end_reference, link: arm_l_link7}  # the flange
  - {name: left_grip, kind: gripper, role: state, stream: state/effector/position, path: "", select: {indices: [0]},
     unit: "1", closed: 35.0, open: 120.0, target: left.gripper}  # [C] contested: see the header
  - {name: left_q_cmd, kind: joints, role: action, stream: action/joint/position, path: "", unit: rad,
     target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action/effector/position, path: "",
     select: {indices: [0]}, unit: "1", closed: 1.0, open: 0.0, target: left.gripper, action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: state/joint/position, path: "", unit: rad,
     target: right.joints, select: {indices: [7, 8, 9, 10, 11, 12, 13]},
     urdf_joints: [idx61_arm_r_joint1, idx62_arm_r_joint2, idx63_arm_r_joint3, idx64_arm_r_joint4, idx65_arm_r_joint5, idx66_arm_r_joint6, idx67_arm_r_joint7]}
  - name: right_eef
    kind: pose
    role: state
    stream: state/end/position
    target: right.eef
    position: {path: "", unit: m, indices: [3, 4, 5]}
    orientation: {path: "", stream: state/end/orientation, indices: [4, 5, 6, 7], rotation: {convention: quat, order: xyzw}}
    frame: {parent: end_reference, link: arm_r_link7}  # the flange
  - {name: right_grip, kind: gripper, role: state, stream: state/effector/position, path: "", select: {indices: [1]},
     unit: "1", closed: 35.0, open: 120.0, target: right.gripper}  # [C] contested: see the header
  - {name: right_q_cmd, kind: joints, role: action, stream: action/joint/position, path: "", unit: rad,
     target: right.joints, select: {indices: [7, 8, 9, 10, 11, 12, 13]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action/effector/position, path: "",
     select: {indices: [1]}, unit: "1", closed: 1.0, open: 0.0, target: right.gripper, action: {type: joint_target}}
  - {name: lift_cmd, kind: joints, role: action, stream: action/waist/position, path: "", unit: m,
     target: body.lift, select: {indices: [1]}, action: {type: joint_target}}
  - {name: waist_pitch_cmd, kind: joints, role: action, stream: action/waist/position, path: "", unit: rad,
     target: body.torso, select: {indices: [0]}, action: {type: joint_target}}
  - {name: head_cmd, kind: joints, role: action, stream: action/head/position, path: "", unit: rad,
     target: body.head, select: {indices: [0, 1]}, action: {type: joint_target}}
  - {name: base_cmd, kind: base_velocity, role: action, stream: action/robot/velocity, frame: base,
     action: {type: velocity}, linear: {path: "", unit: m/s, indices: [0]}, angular: {path: "", unit: rad/s, indices: [1]}}
