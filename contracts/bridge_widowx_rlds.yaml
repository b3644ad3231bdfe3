# BridgeData on a WidowX 250 (toy-sink kitchen), RLDS/TFDS layout: Octo's debug fixture
# (../shared/data/rlds/octo_bridge_debug/bridge_dataset/1.0.0), 25 episodes, truncated to 10 steps.
# state: EEF x y z (m), roll pitch yaw (rad), gripper (1.0 open, about 0.1 around an object);
# action: delta x y z, delta roll pitch yaw, gripper command (1 open, 0 closed). features.json's
# descriptions ("7x joint velocities, ...") are template text and say nothing about this.
# Euler convention, inferred and checked on all 50 episodes: extrinsic xyz (scipy "xyz"), and the action's
# rotation is a world-frame delta. R(t+1) R(t)^-1 of the state matches the action with a median error of
# 0.0147 rad, against 0.0177 for body-frame deltas, 0.0189 for raw angle differences and 0.0208 or more
# for intrinsic XYZ or zyx readings; the position delta matches state(t+1) - state(t) to 3.5 mm (median,
# the commands move 10 mm a step). No URDF of the WidowX is here, so no FK cross-check.
contract_version: 1
name: bridge_widowx_rlds
description: BridgeData (WidowX 250) pick-and-place demos, delta-EEF control at 5 Hz, over-the-shoulder camera.
source:
  format: rlds
  # the train split only: every val episode is a copy of a train one (same file_path and episode_id, in
  # another order); reading both, pass 1 rejects the copies as t0_duplicate_episode
  files: ["../../shared/data/rlds/octo_bridge_debug/bridge_dataset/1.0.0/bridge_dataset-train.tfrecord-*"]
  revision: octo-tests-debug_dataset-bridge_dataset-1.0.0
  control_hz: 5  # BridgeData's nominal rate; RLDS stores none
  robot: {name: widowx_250, embodiment: widowx_bridge, base: fixed, arms: 1}
  episodes: {mode: per_group}
canonical_frame: base_link
cameras:
  # image_0 is the fixed over-the-shoulder view; image_1..2 are other fixed views, image_3 (the wrist) is
  # black in this fixture. has_image_* say 0 for all four: they are not used.
  - {view: primary, stream: steps/observation/image_0, encoding: jpeg}
language: {source: stream, stream: steps/language_instruction}
control: {supervision: eef, action_source: stream}
fields:
  - name: eef
    kind: pose
    role: state
    stream: steps/observation/state
    target: right.eef
    position: {unit: m, indices: [0, 1, 2]}
    orientation: {rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}, indices: [3, 4, 5]}
    frame: {parent: base_link}
  - {name: grip, kind: gripper, role: state, stream: steps/observation/state, path: "", select: {indices: [6]},
     unit: "1", closed: 0.0, open: 1.0, target: right.gripper}
  - name: eef_cmd
    kind: pose
    role: action
    stream: steps/action
    target: right.eef
    position: {unit: m, indices: [0, 1, 2]}
    orientation: {rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}, indices: [3, 4, 5]}
    frame: {parent: base_link}
    action: {type: delta, delta_reference: state, rotation_delta_frame: world}
  - {name: grip_cmd, kind: gripper, role: action, stream: steps/action, path: "", select: {indices: [6]},
     unit: "1", closed: 0.0, open: 1.0, target: right.gripper, action: {type: joint_target}}
tiers:
  min_length_steps: 5  # the fixture's episodes are cut to 10 steps
