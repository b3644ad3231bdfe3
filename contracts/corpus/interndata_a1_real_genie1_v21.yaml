# InternData-A1 real Genie-1 (Shanghai AI Lab; HF InternRobotics/InternData-A1 `real/genie1/<task>`, gated):
# LeRobot v2.1 per task, with AgiBot's a2d keys (AgiBot World Beta's HDF5 arrays as LeRobot features, as the
# community port Tavish9/any4lerobot@69373154 spells them). Follows the HF card and
# ../shared/CORPUS-SOURCES.md §6 and §5. Replica: `dataengine synth OUT --dataset interndata_real_genie1`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; `observation.states.*` / `actions.*` a2d keys [C]; `end.position` [2, 3] and
#   `end.orientation` [2, 4] (left, right; xyzw) are 2-D features, read in their flattened order.
# - [C] the state's gripper 34.85 = closed .. 120 = open (InternData's a2d notes; 35 is used here), the
#   action 0 = open .. 1 = closed (AgiBot World Beta's); t1_gripper_direction says so if either is reversed.
# - As AgiBot World Beta (contracts/corpus/agibot_world_beta_h5.yaml, whose fields this one repeats): the
#   waist is pitch then lift; the end pose is the flange about 0.3 m below FK [C]; odometry is not read.
# Check on the real data first: `dataengine audit` (the keys, the gripper's range), `dataengine plan`
# (t1_fk_disagreement: the 0.3 m and the flange link), `dataengine view --source`.
contract_version: 1
name: interndata_a1_real_genie1
description: InternData-A1 real Genie-1 (AgiBot a2d keys, LeRobot v2.1), two 7-DoF arms, waist, head, absolute joint
  targets.
source:
  format: lerobot
  files:
  - interndata_a1_real_genie1
  revision: InternRobotics/InternData-A1
  control_hz: 30
  time_key: timestamp
  time_unit: s
  robot:
    name: agibot_g1
    embodiment: interndata_real_genie1
    urdf: ../../../shared/data/urdf/agibot_g1/G1_omnipicker.urdf
    base: differential
    arms: 2
  episodes:
    mode: per_group
  schema_version: v2.1
canonical_frame: base_link
frames:
- name: end_reference
  parent: base_link
  transform:
    xyz:
    - 0.0
    - 0.0
    - 0.3
    unit: m
cameras:
- view: primary
  stream: observation.images.head
  encoding: video
- view: wrist_left
  stream: observation.images.hand_left
  encoding: video
- view: wrist_right
  stream: observation.images.hand_right
  encoding: video
language:
  source: metadata
  key: task
control:
  supervision: joint
  action_source: stream
fields:
- name: lift
  kind: joints
  role: state
  stream: observation.states.waist.position
  path: ''
  unit: m
  target: body.lift
  select:
    indices:
    - 1
  urdf_joints:
  - idx01_body_joint1
- name: waist_pitch
  kind: joints
  role: state
  stream: observation.states.waist.position
  path: ''
  unit: rad
  target: body.torso
  select:
    indices:
    - 0
  urdf_joints:
  - idx02_body_joint2
- name: head
  kind: joints
  role: state
  stream: observation.states.head.position
  path: ''
  unit: rad
  target: body.head
  select:
    indices:
    - 0
    - 1
  urdf_joints:
  - idx11_head_joint1
  - idx12_head_joint2
- name: left_q
  kind: joints
  role: state
  stream: observation.states.joint.position
  path: ''
  unit: rad
  target: left.joints
  select:
    indices:
    - 0
    - 1
    - 2
    - 3
    - 4
    - 5
    - 6
  urdf_joints:
  - idx21_arm_l_joint1
  - idx22_arm_l_joint2
  - idx23_arm_l_joint3
  - idx24_arm_l_joint4
  - idx25_arm_l_joint5
  - idx26_arm_l_joint6
  - idx27_arm_l_joint7
- name: left_eef
  kind: pose
  role: state
  stream: observation.states.end.position
  target: left.eef
  position:
    path: ''
    unit: m
    indices:
    - 0
    - 1
    - 2
  orientation:
    path: ''
    stream: observation.states.end.orientation
    indices:
    - 0
    - 1
    - 2
    - 3
    rotation:
      convention: quat
      order: xyzw
  frame:
    parent: end_reference
    link: arm_l_link7
- name: left_grip
  kind: gripper
  role: state
  stream: observation.states.effector.position
  path: ''
  select:
    indices:
    - 0
  unit: '1'
  closed: 35.0
  open: 120.0
  target: left.gripper
- name: left_q_cmd
  kind: joints
  role: action
  stream: actions.joint.position
  path: ''
  unit: rad
  target: left.joints
  select:
    indices:
    - 0
    - 1
    - 2
    - 3
    - 4
    - 5
    - 6
  action:
    type: joint_target
- name: left_grip_cmd
  kind: gripper
  role: action
  stream: actions.effector.position
  path: ''
  select:
    indices:
    - 0
  unit: '1'
  closed: 1.0
  open: 0.0
  target: left.gripper
  action:
    type: joint_target
- name: right_q
  kind: joints
  role: state
  stream: observation.states.joint.position
  path: ''
  unit: rad
  target: right.joints
  select:
    indices:
    - 7
    - 8
    - 9
    - 10
    - 11
    - 12
    - 13
  urdf_joints:
  - idx61_arm_r_joint1
  - idx62_arm_r_joint2
  - idx63_arm_r_joint3
  - idx64_arm_r_joint4
  - idx65_arm_r_joint5
  - idx66_arm_r_joint6
  - idx67_arm_r_joint7
- name: right_eef
  kind: pose
  role: state
  stream: observation.states.end.position
  target: right.eef
  position:
    path: ''
    unit: m
    indices:
    - 3
    - 4
    - 5
  orientation:
    path: ''
    stream: observation.states.end.orientation
    indices:
    - 4
    - 5
    - 6
    - 7
    rotation:
      convention: quat
      order: xyzw
  frame:
    parent: end_reference
    link: arm_r_link7
- name: right_grip
  kind: gripper
  role: state
  stream: observation.states.effector.position
  path: ''
  select:
    indices:
    - 1
  unit: '1'
  closed: 35.0
  open: 120.0
  target: right.gripper
- name: right_q_cmd
  kind: joints
  role: action
  stream: actions.joint.position
  path: ''
  unit: rad
  target: right.joints
  select:
    indices:
    - 7
    - 8
    - 9
    - 10
    - 11
    - 12
    - 13
  action:
    type: joint_target
- name: right_grip_cmd
  kind: gripper
  role: action
  stream: actions.effector.position
  path: ''
  select:
    indices:
    - 1
  unit: '1'
  closed: 1.0
  open: 0.0
  target: right.gripper
  action:
    type: joint_target
- name: lift_cmd
  kind: joints
  role: action
  stream: actions.waist.position
  path: ''
  unit: m
  target: body.lift
  select:
    indices:
    - 1
  action:
    type: joint_target
- name: waist_pitch_cmd
  kind: joints
  role: action
  stream: actions.waist.position
  path: ''
  unit: rad
  target: body.torso
  select:
    indices:
    - 0
  action:
    type: joint_target
- name: head_cmd
  kind: joints
  role: action
  stream: actions.head.position
  path: ''
  unit: rad
  target: body.head
  select:
    indices:
    - 0
    - 1
  action:
    type: joint_target
- name: base_cmd
  kind: base_velocity
  role: action
  stream: actions.robot.velocity
  frame: base
  action:
    type: velocity
  linear:
    path: ''
    unit: m/s
    indices:
    - 0
  angular:
    path: ''
    unit: rad/s
    indices:
    - 1
