# ABC-130k (XDOF / Amazon FAR), the raw release: HF XDOF/ABC-130k, one MCAP per episode with protobuf
# messages. Follows: the HF card, amazon-far/abc@e5e1fbc692e43a52009bef38cf3f6cf02902c9d8 export_mcap.py
# (the exporter that made the LeRobot port) and ../shared/CORPUS-SOURCES.md §1. Replica: `dataengine synth
# OUT --dataset abc130k_mcap`, the same episodes as `--dataset abc130k` (the port) before the exporter
# resampled them; both contracts give the same canonical data.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] data/<split>/task=<task>/episode_<uuid>/episode.mcap, and annotation.mcap beside it with
#   /instruction (read here through source.sidecars.topics) and /subtask-annotation (not read).
# - [D] topics /{left,right}-arm-state (6 joints, rad), /{left,right}-ee-state (the gripper),
#   /{left,right}-arm-action and -ee-action (the leader arm's commands), every value at `.position`;
#   cameras /top-camera (mono episodes: 640 x 480), /left-wrist-camera, /right-wrist-camera (H.264).
# - [D] the exporter resamples every topic onto a fixed causal 30 Hz clock (the last sample at or before
#   each tick): here every field is read `sync: asof` on the 30 Hz grid, which gives the port's numbers.
# - [D] the exporter fills a missing topic with zeros; read raw, a missing topic is t0_field_missing for
#   that episode (named in its finding), never zeros.
# - [C] gripper 0 = closed, 1 = open (finger opening / 0.0475 m); the measured state overshoots 1
#   (`tolerance: 0.05`). TCP = the flange (URDF link `gripper`) + 0.1347 m along its z axis, each arm in
#   its own base frame; that the URDF's `gripper` frame has the MJCF site's z axis is [I].
# - [I] the message types: the stamp at `timestamp` (google.protobuf.Timestamp), the cameras as
#   foxglove.CompressedVideo (one H.264 access unit per message, no B-frames), the instruction's text at
#   `text` (language.path). `dataengine audit` on one episode shows the real schemas: fix the paths here.
# - [I] where the two arm bases stand: +-0.3 m on y, as in the port's contract.
# - Stereo episodes: /top-camera is then a 640 x 400 preview with the left/right insets baked in [D]; this
#   contract reads it as the primary view all the same. Split stereo episodes out (session-metadata) or
#   read /top-left-camera for them.
# Check on the real data first: `dataengine audit` on one episode.mcap and its annotation.mcap (the
# schemas, each topic's rate), and `dataengine view --source` (the gripper closes in the middle of a pick).
contract_version: 1
name: abc130k_raw
description: ABC-130k raw MCAP (protobuf), two static I2RT YAM arms, joint-space leader-follower teleoperation.
source:
  format: mcap
  files: ["ABC-130k/data/train/task=*/episode_*/episode.mcap"]  # your download
  revision: XDOF/ABC-130k (raw MCAP; exporter amazon-far/abc@e5e1fbc6)
  control_hz: 30
  robot:
    name: yam_bimanual
    embodiment: abc_yam_bimanual
    urdf: ../../../shared/data/urdf/i2rt_yam/yam.urdf  # one arm; both arms share it
    base: fixed
    arms: 2
  episodes: {mode: per_file}
  sidecars: {topics: annotation.mcap}
canonical_frame: workcell
frames:
  - {name: left_arm_base, parent: workcell, transform: {xyz: [0.0, 0.3, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: workcell, transform: {xyz: [0.0, -0.3, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: /top-camera, encoding: video}
  - {view: wrist_left, stream: /left-wrist-camera, encoding: video}
  - {view: wrist_right, stream: /right-wrist-camera, encoding: video}
language: {source: stream, stream: /instruction, path: text}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: /left-arm-state, path: position, sync: asof, unit: rad,
     target: left.joints, urdf_parent: left_arm_base, select: {indices: [0, 1, 2, 3, 4, 5]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - {name: right_q, kind: joints, role: state, stream: /right-arm-state, path: position, sync: asof, unit: rad,
     target: right.joints, urdf_parent: right_arm_base, select: {indices: [0, 1, 2, 3, 4, 5]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6]}
  - {name: left_eef, kind: fk_pose, role: state, target: left.eef, joints: left_q, link: gripper,
     parent: left_arm_base, tcp: {xyz: [0.0, 0.0, 0.1347], unit: m}}
  - {name: right_eef, kind: fk_pose, role: state, target: right.eef, joints: right_q, link: gripper,
     parent: right_arm_base, tcp: {xyz: [0.0, 0.0, 0.1347], unit: m}}
  - {name: left_grip, kind: gripper, role: state, stream: /left-ee-state, path: position, sync: asof,
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: left.gripper}
  - {name: right_grip, kind: gripper, role: state, stream: /right-ee-state, path: position, sync: asof,
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: right.gripper}
  - {name: left_q_cmd, kind: joints, role: action, stream: /left-arm-action, path: position, sync: asof,
     unit: rad, target: left.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: right_q_cmd, kind: joints, role: action, stream: /right-arm-action, path: position, sync: asof,
     unit: rad, target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: /left-ee-action, path: position, sync: asof,
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: left.gripper,
     action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: /right-ee-action, path: position, sync: asof,
     select: {indices: [0]}, unit: "1", closed: 0.0, open: 1.0, tolerance: 0.05, target: right.gripper,
     action: {type: joint_target}}
