# DROID 1.0.1 (Khazatsky et al. 2024), the RLDS release: gs://gresearch/robotics/droid/1.0.1 (TFDS).
# Follows: the feature list posted in droid-dataset/droid issue #12, the droid-dataset docs and
# ../shared/CORPUS-SOURCES.md §9. Replica: `dataengine synth OUT --dataset droid_rlds`, the same episodes
# as `--dataset droid` (the LeRobot port), and both contracts give the same canonical data.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 15 Hz (RLDS stores no time: control_hz times the steps); Franka Panda + Robotiq 2F-85;
#   observation/joint_position[7] (rad), gripper_position[1], cartesian_position[6] (x y z in m, roll
#   pitch yaw in rad) in the robot base; three 180 x 320 JPEG views.
# - [C] action_dict/joint_position = absolute joint targets (what the LeRobot port calls `action`).
#   `steps/action` is ambiguous (docs: joint velocities; the port's names: Cartesian velocity + gripper):
#   it is not read.
# - [D] cartesian_position is the wrist (flange, URDF panda_link8), not the TCP (DROID issue #2): the pose
#   field names that link, so Tier 1 checks it against FK of the joints (t1_fk_disagreement). The Robotiq
#   TCP offset is not published with the data [I]: the EEF slots hold the flange pose.
# - [I] Euler sequence extrinsic xyz (scipy "xyz", as DROID's code uses); a wrong sequence fails the same
#   FK check.
# - [I] gripper_position 0 = open, 1 = closed (DROID/Robotiq convention): closed 1.0, open 0.0.
# - [I] TFDS stores float64 tensors in a float_list: float32 precision, as the port's float32.
# - [D] many idle steps (Tier 3 trims a still prefix or suffix); failures are included and known only by
#   `/failure/` in episode_metadata/file_path, which the engine does not read yet: it converts them, so
#   filter them by that path when mixing (the port has is_episode_successful).
# - [D] use 1.0.1, not 1.0.0: full language annotations for about 75k episodes, against about 30k.
# Check on the real data first: `dataengine audit droid/1.0.1` (the splits, the step counts, the
# gripper's range), and `dataengine view --source` on one episode (the gripper closes on the object).
contract_version: 1
name: droid_rlds
description: DROID 1.0.1 RLDS release, Franka Panda with a Robotiq 2F-85, absolute joint targets.
source:
  format: rlds
  files: ["droid/1.0.1"]  # the TFDS version directory of your download; or pass it to `dataengine convert`
  revision: gs://gresearch/robotics/droid/1.0.1
  control_hz: 15
  robot:
    name: franka_panda_robotiq
    embodiment: droid_franka
    urdf: ../../../shared/data/urdf/panda/urdf/panda.urdf
    base: fixed
    arms: 1
  episodes: {mode: per_group}
canonical_frame: panda_link0
cameras:
  - {view: primary, stream: steps/observation/exterior_image_1_left, encoding: jpeg}
  - {view: wrist_right, stream: steps/observation/wrist_image_left, encoding: jpeg}
language: {source: stream, stream: steps/language_instruction}
control: {supervision: joint, action_source: stream}
fields:
  - {name: q, kind: joints, role: state, stream: steps/observation/joint_position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]},
     urdf_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]}
  - name: eef
    kind: pose
    role: state
    stream: steps/observation/cartesian_position
    target: right.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}
    orientation:
      path: ""
      indices: [3, 4, 5]
      rotation: {convention: euler, sequence: xyz, frame: extrinsic, unit: rad}
    frame: {parent: panda_link0, link: panda_link8}
  - {name: grip, kind: gripper, role: state, stream: steps/observation/gripper_position, path: "",
     select: {indices: [0]}, unit: "1", closed: 1.0, open: 0.0, target: right.gripper}
  - {name: q_cmd, kind: joints, role: action, stream: steps/action_dict/joint_position, path: "", unit: rad,
     target: right.joints, select: {indices: [0, 1, 2, 3, 4, 5, 6]}, action: {type: joint_target}}
  - {name: grip_cmd, kind: gripper, role: action, stream: steps/action_dict/gripper_position, path: "",
     select: {indices: [0]}, unit: "1", closed: 1.0, open: 0.0, target: right.gripper,
     action: {type: joint_target}}
