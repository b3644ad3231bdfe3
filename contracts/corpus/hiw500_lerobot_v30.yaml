# HIW-500, Humanoids In-the-Wild (BitRobot, Unitree, Hugging Face; CC BY 4.0): HF BitRobot/HIW-500-LeRobot,
# LeRobot v3.0. Follows the HF card's meta/info.json (as summarised in ../shared/CORPUS-SOURCES.md §11).
# Replica: `dataengine synth OUT --dataset hiw500`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; observation.state float32[29] in the G1's motor order, named `k<Joint>.q` (rad), with the
#   released typo `kLeftWristyaw.q`; selected here by those names, the typo included.
# - [D] observation.images.head is a stereo pair packed side by side (480 x 1280): the primary view is its
#   left half (`crop`); the wrist views are RGB 480 x 640.
# - [D] the action is a whole-body-controller command (base twist, pelvis orientation and height, two EE
#   poses, VR triggers), not joint targets; its EE frames, handedness and Euler order are undocumented (HF
#   discussion #3), and the WBC itself is proprietary (#2). Nothing of it is read: the action is the next
#   frame's joints (`action_source: next_state`).
# - [I] the EEF slots hold each wrist (`*_wrist_yaw_link`) by FK from the pelvis through the waist: the
#   Dex1-1 gripper's TCP is not published, and no gripper value is recorded in the state.
# - [D] the legs (12 of the 29) are recorded; the canonical layout has no legs, so they are not mapped.
# Check on the real data first: `dataengine audit` (the 29 names; the head video 1280 wide),
# `dataengine view` of one episode (the left image of the pair, not the right), and the joint limits in
# `dataengine plan` against g1_29dof_rev_1_0.urdf. Episodes under 30 s or without subtasks are aborted
# runs [C]: `tiers.min_length_steps: 900` drops the short ones.
contract_version: 1
name: hiw500
description: HIW-500, Unitree G1 29-DoF humanoid under whole-body VR teleoperation, in homes.
source:
  format: lerobot
  files: ["hiw500_lerobot"]  # your download; or pass the path to `dataengine convert`
  revision: BitRobot/HIW-500-LeRobot
  schema_version: v3.0
  control_hz: 30
  time_key: timestamp
  robot:
    name: unitree_g1_29dof
    embodiment: hiw500_g1
    urdf: ../../../shared/data/urdf/unitree_g1/g1_29dof_rev_1_0.urdf
    base: legged
    arms: 2
  episodes: {mode: per_group}
canonical_frame: pelvis
cameras:
  - {view: primary, stream: observation.images.head, encoding: video,
     crop: {x: 0, y: 0, width: 640, height: 480}}  # the left image of the packed pair
  - {view: wrist_left, stream: observation.images.left_wrist, encoding: video}
  - {view: wrist_right, stream: observation.images.right_wrist, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: next_state}
fields:
  - {name: waist, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: body.torso,
     select: {names: [kWaistYaw.q, kWaistRoll.q, kWaistPitch.q]},
     urdf_joints: [waist_yaw_joint, waist_roll_joint, waist_pitch_joint]}
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: left.joints,
     select: {names: [kLeftShoulderPitch.q, kLeftShoulderRoll.q, kLeftShoulderYaw.q, kLeftElbow.q, kLeftWristRoll.q, kLeftWristPitch.q, kLeftWristyaw.q]},
     urdf_joints: [left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint, left_elbow_joint, left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint]}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: right.joints,
     select: {names: [kRightShoulderPitch.q, kRightShoulderRoll.q, kRightShoulderYaw.q, kRightElbow.q, kRightWristRoll.q, kRightWristPitch.q, kRightWristYaw.q]},
     urdf_joints: [right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint, right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint]}
  - {name: left_hand_pose, kind: fk_pose, role: state, target: left.eef, joints: left_q, link: left_wrist_yaw_link,
     parent: pelvis}
  - {name: right_hand_pose, kind: fk_pose, role: state, target: right.eef, joints: right_q, link: right_wrist_yaw_link,
     parent: pelvis}
