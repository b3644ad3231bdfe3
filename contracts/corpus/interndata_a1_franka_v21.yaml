# InternData-A1 (Shanghai AI Lab / InternRobotics), simulated Franka subsets: HF InternRobotics/InternData-A1,
# sim/<suite>/franka/<task>, LeRobot v2.1, one dataset per robot and task. Follows the HF card and
# ../shared/CORPUS-SOURCES.md §6. Replica: `dataengine synth OUT --dataset interndata_franka`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; states.joint.position[7], states.gripper.position[1], actions.* the same; cameras
#   images.rgb.head and images.rgb.hand. No per-value names are published: joints are read by index, in
#   the Panda's order [I].
# - [C] the gripper key holds metres (finger qpos x 2: 0 = closed .. 0.08 = open) in some episodes and a
#   normalised 0..1 in others: `alternatives` lets each episode be read in the encoding its values fit and
#   span best, recorded per episode (t1_gripper_encoding). An episode that fits both and opens less than
#   half of either cannot be told: its gripper slot is masked. One in 0..1 that opens at most 8 % reads as
#   metres: no reading of the numbers alone can tell it.
# - [I] the TCP is not recorded for the Franka: the EEF slots hold the flange (panda_link8) by FK; the TCP
#   offset per gripper is not documented.
# - [I] actions are absolute joint targets.
# Check on the real data first: `dataengine audit` (the gripper range per episode), `dataengine view --source`.
contract_version: 1
name: interndata_franka
description: InternData-A1 simulated Franka Panda, absolute joint targets, gripper in metres or 0..1 per episode.
source:
  format: lerobot
  files: ["interndata_a1_franka"]  # your download of one sim/<suite>/franka/<task>; or pass its path
  revision: InternRobotics/InternData-A1
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: franka_panda
    embodiment: interndata_franka
    urdf: ../../../shared/data/urdf/panda/urdf/panda.urdf
    base: fixed
    arms: 1
  episodes: {mode: per_group}
canonical_frame: panda_link0
cameras:
  - {view: primary, stream: images.rgb.head, encoding: video}
  - {view: wrist_right, stream: images.rgb.hand, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: q, kind: joints, role: state, stream: states.joint.position, path: "", unit: rad, target: right.joints,
     select: {indices: [0, 1, 2, 3, 4, 5, 6]},
     urdf_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]}
  - {name: eef, kind: fk_pose, role: state, target: right.eef, joints: q, link: panda_link8, parent: panda_link0}
  - {name: grip, kind: gripper, role: state, stream: states.gripper.position, path: "", select: {indices: [0]},
     unit: m, closed: 0.0, open: 0.08, alternatives: [{unit: "1", closed: 0.0, open: 1.0}], target: right.gripper}
  - {name: q_cmd, kind: joints, role: action, stream: actions.joint.position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: grip_cmd, kind: gripper, role: action, stream: actions.gripper.position, path: "", select: {indices: [0]},
     unit: m, closed: 0.0, open: 0.08, alternatives: [{unit: "1", closed: 0.0, open: 1.0}], target: right.gripper,
     action: {type: joint_target}}
