# Interbotix WidowX 250 puppet recording (../shared/data/rosbag1/interbotix_xsarm/duck_dunk.bag): torque off,
# a person moves the arm by hand, and the puppet node republishes the measured joint positions as commands.
# The bag holds no JointState, so those commands are mapped as the state and the action is the next state.
# - the joint order of /wx250/commands/joint_group (waist, shoulder, elbow, wrist_angle, wrist_rotate) is
#   implicit, not in the message: a swap of two joints that stay inside their URDF limits cannot be told
#   from the numbers (README, "What cannot be detected");
# - /wx250/commands/joint_single (name: gripper) is the finger separation in m, 2 x left_finger, so the
#   URDF's left_finger range 0.015..0.037 m is 0.030..0.074 here;
# - moved by hand, the arm goes past two URDF limits: the shoulder to -1.901 (limit -1.885) and the elbow to
#   1.641 (limit 1.606). Those are real overshoots, not a select or unit mistake, so the tolerance is widened.
contract_version: 1
name: wx250_puppet
description: WidowX 250 moved by hand (puppet record mode), joint commands at 50 Hz republished as measured.
source:
  format: ros1
  files: ["../../shared/data/rosbag1/interbotix_xsarm/duck_dunk.bag"]
  revision: 0bb2b0e6d0e6
  control_hz: 50
  robot: {name: wx250, embodiment: wx250_arm, urdf: ../../shared/data/urdf/interbotix_xsarm/wx250_DERIVED.urdf}
canonical_frame: wx250/base_link
language: {source: constant, value: dunk the duck}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: q, kind: joints, role: state, stream: /wx250/commands/joint_group, timestamp: receive, path: cmd,
     select: {indices: [0, 1, 2, 3, 4]}, urdf_joints: [waist, shoulder, elbow, wrist_angle, wrist_rotate],
     unit: rad, target: right.joints}
  - {name: grip, kind: gripper, role: state, stream: /wx250/commands/joint_single, timestamp: receive,
     path: cmd, unit: m, closed: 0.030, open: 0.074, target: right.gripper}
  - {name: eef, kind: fk_pose, role: state, target: right.eef, joints: q, link: wx250/ee_gripper_link,
     parent: wx250/base_link}
tiers: {joint_limit_tol_rad: 0.04}
