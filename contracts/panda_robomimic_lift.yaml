# Single-arm fixed-base Franka Panda, robomimic/LIBERO HDF5 layout (data/demo_N/obs/...), operational-space
# delta control. A single arm fills the right block.
contract_version: 1
name: panda_robomimic_lift
description: Panda lift demos; OSC delta-pose actions normalised to [-1, 1]; gripper -1 open, +1 closed.
source:
  format: hdf5
  files: ["*.hdf5"]
  revision: robomimic-v0.1-lift-ph
  control_hz: 20
  robot:
    name: panda
    embodiment: panda_fixed
    urdf: example-robot-data://panda_description/urdf/panda.urdf
    base: fixed
    arms: 1
  episodes: {mode: per_group}
canonical_frame: panda_link0
frames:
  # robosuite reports poses in its world frame; the robot base sits at (-0.56, 0, 0.912) in it
  - name: world
    parent: panda_link0
    transform: {xyz: [0.56, 0.0, -0.912], unit: m}
cameras:
  - {view: primary, stream: obs/agentview_image, encoding: raw}
  - {view: wrist_right, stream: obs/robot0_eye_in_hand_image, encoding: raw}
language: {source: metadata, key: problem_info.language_instruction}
control: {supervision: eef, action_source: stream}
fields:
  - name: q
    kind: joints
    role: state
    stream: obs/robot0_joint_pos
    path: ""
    select: {indices: [0, 1, 2, 3, 4, 5, 6]}
    urdf_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    unit: rad
    target: right.joints
  - name: eef
    kind: pose
    role: state
    stream: obs/robot0_eef_pos
    target: right.eef
    position: {unit: m}
    orientation: {stream: obs/robot0_eef_quat, rotation: {convention: quat, order: xyzw}}
    frame:
      parent: world
      link: panda_hand
      tcp: {xyz: [0.0, 0.0, 0.1034], unit: m}
  - name: grip
    kind: gripper
    role: state
    stream: obs/robot0_gripper_qpos
    path: ""
    select: {indices: [0]}
    unit: m
    closed: 0.0
    open: 0.04
    target: right.gripper
  - name: eef_cmd
    kind: pose
    role: action
    stream: actions
    sync: hold
    target: right.eef
    position: {unit: m, indices: [0, 1, 2], scale: 0.05}
    # -0.5 in the world frame, as robosuite's OSC_POSE controller (which made robomimic's demos) was measured
    # on the robosuite Lift fixture (contracts/robosuite_lift_panda.yaml: per-axis correlation -0.96 / -0.88
    # / -0.99 with +0.5). Not verified on a robomimic file here: on yours, a wrong sign fails
    # t1_delta_direction on nearly every episode and the plan is refused, so the data decides.
    orientation: {rotation: {convention: axis_angle, unit: rad}, indices: [3, 4, 5], scale: -0.5}
    frame: {parent: world}
    action: {type: delta, delta_reference: state, rotation_delta_frame: world}
  - name: grip_cmd
    kind: gripper
    role: action
    stream: actions
    path: ""
    select: {indices: [6]}
    sync: hold
    unit: "1"
    closed: 1.0
    open: -1.0
    target: right.gripper
    action: {type: joint_target}
tiers:
  min_length_steps: 40
