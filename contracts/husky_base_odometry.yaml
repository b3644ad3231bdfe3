# Clearpath Husky outdoor drive (../shared/data/rosbag1/robot_localization_husky): wheel odometry only.
# A base-only profile: the action is the next base twist (the bag has no command topic).
contract_version: 1
name: husky_base
description: Husky differential-drive base, wheel odometry at 10 Hz, no arm, no camera.
source:
  format: ros1
  files: ["../../shared/data/rosbag1/robot_localization_husky/test1.bag"]
  revision: 1cb953379378
  control_hz: 10
  robot: {name: husky, embodiment: husky_base, base: differential, arms: 1}
language: {source: constant, value: drive along the path}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: base_twist, kind: base_velocity, role: state, stream: /husky_velocity_controller/odom,
     linear: {path: twist.twist.linear, unit: m/s}, angular: {path: twist.twist.angular, unit: rad/s}, frame: base}
  - {name: base_odom, kind: base_pose, role: state, stream: /husky_velocity_controller/odom,
     position: {path: pose.pose.position, unit: m},
     orientation: {path: pose.pose.orientation, rotation: {convention: quat, order: xyzw}}}
