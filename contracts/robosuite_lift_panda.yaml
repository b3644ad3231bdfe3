# robosuite v1.0 raw demo (../shared/data/hdf5/robosuite_v1_lift_panda): MuJoCo states [time, qpos(16),
# qvel(15)], OSC_POSE delta actions normalised to [-1, 1] (0.05 m, 0.5 rad), gripper +1 closed / -1 open.
# The file records no EEF pose: it comes from FK of the joints (Panda URDF from example-robot-data).
contract_version: 1
name: robosuite_lift_panda
description: robosuite Lift with a Panda, one human teleop demo, no cameras in the raw format.
source:
  format: hdf5
  files: ["../../shared/data/hdf5/robosuite_v1_lift_panda/demo.hdf5"]
  revision: 05a0adcf9778
  control_hz: 20
  robot: {name: panda, embodiment: panda_robosuite, urdf: "example-robot-data://panda_description/urdf/panda.urdf",
          base: fixed, arms: 1}
  episodes: {mode: per_group}
canonical_frame: panda_link0
frames:
  - {name: world, parent: panda_link0, transform: {xyz: [0.56, 0.0, -0.912], unit: m}}
language: {source: constant, value: lift the cube}
control: {supervision: eef, action_source: stream}
fields:
  - {name: q, kind: joints, role: state, stream: states, path: "", select: {indices: [1, 2, 3, 4, 5, 6, 7]},
     urdf_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7],
     unit: rad, target: right.joints, velocity: {path: "", indices: [17, 18, 19, 20, 21, 22, 23], unit: rad/s}}
  - {name: eef, kind: fk_pose, role: state, target: right.eef, joints: q, link: panda_hand, parent: panda_link0,
     tcp: {xyz: [0.0, 0.0, 0.1034], unit: m}}
  - {name: grip, kind: gripper, role: state, stream: states, path: "", select: {indices: [8]}, unit: m,
     closed: 0.0, open: 0.04, target: right.gripper}
  - name: eef_cmd
    kind: pose
    role: action
    stream: actions
    sync: hold
    target: right.eef
    position: {unit: m, indices: [0, 1, 2], scale: 0.05}
    # -0.5, not 0.5: in this demo the TCP (FK of the joints) turns about minus each commanded axis in the
    # world frame (per-axis correlation -0.96 / -0.88 / -0.99 over the 412 steps, while the position
    # deltas point where it moves, 0.97), so the target is the state turned by minus the command
    orientation: {rotation: {convention: axis_angle, unit: rad}, indices: [3, 4, 5], scale: -0.5}
    frame: {parent: world}
    action: {type: delta, delta_reference: state, rotation_delta_frame: world}
  - {name: grip_cmd, kind: gripper, role: action, stream: actions, path: "", select: {indices: [6]}, sync: hold,
     unit: "1", closed: 1.0, open: -1.0, target: right.gripper, action: {type: joint_target}}
tiers:
  min_length_steps: 80
