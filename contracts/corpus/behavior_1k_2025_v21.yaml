# BEHAVIOR-1K 2025 challenge demos (Stanford; OmniGibson; Galaxea R1 Pro): HF behavior-1k/2025-challenge-demos,
# LeRobot v2.1 customised (the chunk is the task: data/task-XXXX/episode_XXXXXXXX.parquet, libx265 videos).
# Follows the HF card's info.json after commit 48908ec (256 state values; copy in
# ../shared/corpus-schemas/behavior-1k/), StanfordVL/BEHAVIOR-1K@031729c4 eval_utils.py
# (PROPRIOCEPTION_INDICES["R1Pro"]) and ../shared/CORPUS-SOURCES.md §3a. Replica:
# `dataengine synth OUT --dataset behavior_2025`. The 2026 release needs behavior_1k_2026_v30.yaml.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; observation.state float32[256] and action float32[23], names null: read by the maintainers'
#   index layout (base_qvel 253:256; arm_left_qpos 158:165, qvel 179:186, eef pos 186:189, quat 189:193,
#   gripper qpos 193:195; the right arm 197:236 the same; trunk qpos 236:240, qvel 240:244).
# - [D] the joint_qeffort block (112:140) is invalid (a replay artifact): not read.
# - [C] an older 258-value copy (grasp_left/grasp_right after each quaternion) shifts everything after 193:
#   select the layout by the state's length; read with this contract it fails the joint checks.
# - [D] no frame_index nor task_index feature: rows pair with video frames in order, and the task comes from
#   meta/episodes.jsonl.
# - [D] libx265 videos (info.json says `libx265`).
# - [D] the action is 2026's; [C] the base command's range 0.75 m/s, 0.75 m/s, 1 rad/s; [I] grippers
#   -1 = close, +1 = open; [I] the EEF pose in the robot root, xyzw, at {left,right}_gripper_link.
# - [I] base_qvel is in the robot's frame (2026 changed it from the world frame in PR #2320): check the
#   plan's base checks on the real data.
# Check on the real data first: `dataengine audit` (256 or 258 values), `dataengine plan` on a few episodes
# (t1_fk_disagreement: the quaternion order and EEF link; t1_joint_velocity: the layout), `dataengine view --source`.
contract_version: 1
name: behavior_1k_2025
description: BEHAVIOR-1K 2025 challenge demos, Galaxea R1 Pro in OmniGibson (torso, two 7-DoF arms, holonomic base).
source:
  format: lerobot
  files:
  - behavior_2025_challenge_demos
  revision: behavior-1k/2025-challenge-demos@48908ec
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: galaxea_r1_pro
    embodiment: behavior_r1_pro
    urdf: ../../../shared/data/urdf/galaxea_r1/r1pro.urdf
    base: omni
    arms: 2
  episodes:
    mode: per_group
canonical_frame: base_link
cameras:
- view: primary
  stream: observation.images.rgb.head
  encoding: video
- view: wrist_left
  stream: observation.images.rgb.left_wrist
  encoding: video
- view: wrist_right
  stream: observation.images.rgb.right_wrist
  encoding: video
language:
  source: metadata
  key: task
control:
  supervision: joint
  action_source: stream
fields:
- name: base_twist
  kind: base_velocity
  role: state
  stream: observation.state
  frame: base
  linear:
    path: ''
    unit: m/s
    indices:
    - 253
    - 254
  angular:
    path: ''
    unit: rad/s
    indices:
    - 255
- name: trunk
  kind: joints
  role: state
  stream: observation.state
  path: ''
  unit: rad
  target: body.torso
  select:
    indices:
    - 236
    - 237
    - 238
    - 239
  urdf_joints:
  - torso_joint1
  - torso_joint2
  - torso_joint3
  - torso_joint4
  velocity:
    stream: observation.state
    path: ''
    indices:
    - 240
    - 241
    - 242
    - 243
    unit: rad/s
- name: left_q
  kind: joints
  role: state
  stream: observation.state
  path: ''
  unit: rad
  target: left.joints
  select:
    indices:
    - 158
    - 159
    - 160
    - 161
    - 162
    - 163
    - 164
  urdf_joints:
  - left_arm_joint1
  - left_arm_joint2
  - left_arm_joint3
  - left_arm_joint4
  - left_arm_joint5
  - left_arm_joint6
  - left_arm_joint7
  velocity:
    stream: observation.state
    path: ''
    indices:
    - 179
    - 180
    - 181
    - 182
    - 183
    - 184
    - 185
    unit: rad/s
- name: left_eef
  kind: pose
  role: state
  stream: observation.state
  target: left.eef
  position:
    path: ''
    unit: m
    indices:
    - 186
    - 187
    - 188
  orientation:
    path: ''
    indices:
    - 189
    - 190
    - 191
    - 192
    rotation:
      convention: quat
      order: xyzw
  frame:
    parent: base_link
    link: left_gripper_link
- name: left_grip
  kind: gripper
  role: state
  stream: observation.state
  path: ''
  select:
    indices:
    - 193
  unit: m
  closed: 0.0
  open: 0.05
  target: left.gripper
- name: right_q
  kind: joints
  role: state
  stream: observation.state
  path: ''
  unit: rad
  target: right.joints
  select:
    indices:
    - 197
    - 198
    - 199
    - 200
    - 201
    - 202
    - 203
  urdf_joints:
  - right_arm_joint1
  - right_arm_joint2
  - right_arm_joint3
  - right_arm_joint4
  - right_arm_joint5
  - right_arm_joint6
  - right_arm_joint7
  velocity:
    stream: observation.state
    path: ''
    indices:
    - 218
    - 219
    - 220
    - 221
    - 222
    - 223
    - 224
    unit: rad/s
- name: right_eef
  kind: pose
  role: state
  stream: observation.state
  target: right.eef
  position:
    path: ''
    unit: m
    indices:
    - 225
    - 226
    - 227
  orientation:
    path: ''
    indices:
    - 228
    - 229
    - 230
    - 231
    rotation:
      convention: quat
      order: xyzw
  frame:
    parent: base_link
    link: right_gripper_link
- name: right_grip
  kind: gripper
  role: state
  stream: observation.state
  path: ''
  select:
    indices:
    - 232
  unit: m
  closed: 0.0
  open: 0.05
  target: right.gripper
- name: base_cmd
  kind: base_velocity
  role: action
  stream: action
  frame: base
  action:
    type: velocity
  linear:
    path: ''
    unit: m/s
    indices:
    - 0
    - 1
    scale: 0.75
  angular:
    path: ''
    unit: rad/s
    indices:
    - 2
- name: trunk_cmd
  kind: joints
  role: action
  stream: action
  path: ''
  unit: rad
  target: body.torso
  select:
    indices:
    - 3
    - 4
    - 5
    - 6
  action:
    type: joint_target
- name: left_q_cmd
  kind: joints
  role: action
  stream: action
  path: ''
  unit: rad
  target: left.joints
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
- name: left_grip_cmd
  kind: gripper
  role: action
  stream: action
  path: ''
  select:
    indices:
    - 14
  unit: '1'
  closed: -1.0
  open: 1.0
  target: left.gripper
  action:
    type: joint_target
- name: right_q_cmd
  kind: joints
  role: action
  stream: action
  path: ''
  unit: rad
  target: right.joints
  select:
    indices:
    - 15
    - 16
    - 17
    - 18
    - 19
    - 20
    - 21
  action:
    type: joint_target
- name: right_grip_cmd
  kind: gripper
  role: action
  stream: action
  path: ''
  select:
    indices:
    - 22
  unit: '1'
  closed: -1.0
  open: 1.0
  target: right.gripper
  action:
    type: joint_target
