# Interbotix WidowX 200 diagnostic recording (../shared/data/rosbag1/interbotix_xsarm/waist_diagnostics.bag):
# the diagnostic tool swings the waist through a sinusoid while every other joint holds by design.
# What the engine must not mistake for defects here, and why the whole 106 s is kept:
# - the wrist rotation holds one encoder count for 16.8 s and the gripper never moves: idle channels,
#   not stale ones (the stream keeps changing: the waist moves in every message);
# - the JointState header stamps come in pairs every few messages (20 ms then 3 ms at 100 Hz): the bus's
#   own irregularity, judged against itself (tiers.jitter_chance), not sustained jitter;
# - one 64 ms hole is shorter than the stream's max age in sync (stale_max_age_s, 0.2 s): bridged.
# Effort is Dynamixel present current in mA (not mapped); /wx200/commands/joint_single commands only the
# waist (10 Hz), so the action is the next state.
contract_version: 1
name: wx200_waist
description: WidowX 200 arm, waist sinusoid diagnostic, joint states at 100 Hz with velocities.
source:
  format: ros1
  files: ["../../shared/data/rosbag1/interbotix_xsarm/waist_diagnostics.bag"]
  revision: 0bb2b0e6d0e6
  control_hz: 100
  robot: {name: wx200, embodiment: wx200_arm, urdf: ../../shared/data/urdf/interbotix_xsarm/wx200_DERIVED.urdf}
canonical_frame: wx200/base_link
language: {source: constant, value: swing the waist while the other joints hold}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: q, kind: joints, role: state, stream: /wx200/joint_states, path: position,
     select: {names: [waist, shoulder, elbow, wrist_angle, wrist_rotate]}, unit: rad, target: right.joints,
     velocity: {path: velocity, unit: rad/s}}
  - {name: grip, kind: gripper, role: state, stream: /wx200/joint_states, path: position,
     select: {names: [left_finger]}, unit: m, closed: 0.015, open: 0.037, target: right.gripper}
  - {name: eef, kind: fk_pose, role: state, target: right.eef, joints: q, link: wx200/ee_gripper_link,
     parent: wx200/base_link}
