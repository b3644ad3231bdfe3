# MM-30-style platform (paper, Section 5.2): two AgileX PiPER 6-DoF arms on an omnidirectional base,
# recorded as ROS 2 bags (MCAP storage), teleoperated in joint space.
contract_version: 1
name: mm30_dual_piper
description: Dual PiPER arms on an omnidirectional base; joint-space teleoperation, three cameras.
source:
  format: ros2-mcap
  files: ["bags/*"]
  revision: mm30-v1.0
  control_hz: 30
  robot:
    name: piper_x2_omni
    embodiment: mm30_dual_piper
    urdf: ../../shared/data/urdf/piper/piper_description.urdf  # one arm; both arms share it
    base: omni
    arms: 2
  episodes: {mode: per_file}
canonical_frame: base_link
frames:
  - name: left_arm_base
    parent: base_link
    transform: {xyz: [0.0, 0.25, 0.80], unit: m}
  - name: right_arm_base
    parent: base_link
    transform: {xyz: [0.0, -0.25, 0.80], unit: m}
cameras:
  - {view: primary, stream: /camera_f/color/image_raw/compressed, encoding: jpeg}
  - {view: wrist_left, stream: /camera_l/color/image_raw/compressed, encoding: jpeg}
  - {view: wrist_right, stream: /camera_r/color/image_raw/compressed, encoding: jpeg}
language: {source: stream, stream: /task/instruction}
control: {supervision: joint, action_source: stream}
fields:
  # --- state ---
  - name: left_q
    kind: joints
    role: state
    stream: /left_arm/joint_states
    path: position
    select: {names: [joint1, joint2, joint3, joint4, joint5, joint6]}
    unit: rad
    target: left.joints
    urdf_parent: left_arm_base
  - name: right_q
    kind: joints
    role: state
    stream: /right_arm/joint_states
    path: position
    select: {names: [joint1, joint2, joint3, joint4, joint5, joint6]}
    unit: rad
    target: right.joints
    urdf_parent: right_arm_base
  - name: left_eef
    kind: pose
    role: state
    stream: /left_arm/end_pose
    target: left.eef
    position: {path: pose.position, unit: m}
    orientation: {path: pose.orientation, rotation: {convention: quat, order: xyzw}}
    frame:
      parent: left_arm_base
      link: link6
      tcp: {xyz: [0.0, 0.0, 0.135], unit: m}
  - name: right_eef
    kind: pose
    role: state
    stream: /right_arm/end_pose
    target: right.eef
    position: {path: pose.position, unit: m}
    orientation: {path: pose.orientation, rotation: {convention: quat, order: xyzw}}
    frame:
      parent: right_arm_base
      link: link6
      tcp: {xyz: [0.0, 0.0, 0.135], unit: m}
  - name: left_grip
    kind: gripper
    role: state
    stream: /left_arm/joint_states
    select: {names: [joint7]}
    unit: m
    closed: 0.0
    open: 0.07
    target: left.gripper
  - name: right_grip
    kind: gripper
    role: state
    stream: /right_arm/joint_states
    select: {names: [joint7]}
    unit: m
    closed: 0.0
    open: 0.07
    target: right.gripper
  - name: base_twist
    kind: base_velocity
    role: state
    stream: /odom
    linear: {path: twist.twist.linear, unit: m/s}
    angular: {path: twist.twist.angular, unit: rad/s}
    frame: base
  - name: base_odom
    kind: base_pose
    role: state
    stream: /odom
    position: {path: pose.pose.position, unit: m}
    orientation: {path: pose.pose.orientation, rotation: {convention: quat, order: xyzw}}
  # --- action: master-arm joint targets and the base velocity command ---
  - name: left_q_cmd
    kind: joints
    role: action
    stream: /left_arm/joint_ctrl
    select: {names: [joint1, joint2, joint3, joint4, joint5, joint6]}
    unit: rad
    target: left.joints
    action: {type: joint_target, delay_steps: 0}
  - name: right_q_cmd
    kind: joints
    role: action
    stream: /right_arm/joint_ctrl
    select: {names: [joint1, joint2, joint3, joint4, joint5, joint6]}
    unit: rad
    target: right.joints
    action: {type: joint_target, delay_steps: 0}
  - name: left_grip_cmd
    kind: gripper
    role: action
    stream: /left_arm/joint_ctrl
    select: {names: [joint7]}
    sync: hold
    unit: m
    closed: 0.0
    open: 0.07
    target: left.gripper
    action: {type: joint_target}
  - name: right_grip_cmd
    kind: gripper
    role: action
    stream: /right_arm/joint_ctrl
    select: {names: [joint7]}
    sync: hold
    unit: m
    closed: 0.0
    open: 0.07
    target: right.gripper
    action: {type: joint_target}
  - name: base_cmd
    kind: base_velocity
    role: action
    stream: /cmd_vel
    sync: hold
    linear: {path: linear, unit: m/s}
    angular: {path: angular, unit: rad/s}
    action: {type: velocity}
tiers:
  eef_speed_max_mps: 1.5
