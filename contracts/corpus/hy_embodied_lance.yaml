# Hy-Embodied-0.5 VLA data (Tencent Hunyuan): HF tencent/Hy-Embodied-0.5-VLA-Data, 22 Lance tables with a
# LeRobot v3.0 schema, a handheld fingertip UMI rig (no robot). Follows
# Tencent-Hunyuan/Hy-Embodied-0.5-VLA@8ba4c8cbdf42a4bcf0a19be4bd2841405dfe15e9 README.md, its loader
# (hy_vla/data/umi_dataset.py) and ../shared/CORPUS-SOURCES.md §4. Needs the [lance] extra. Replica:
# `dataengine synth OUT --dataset hy_embodied`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] Lance tables, 30 fps, 240 x 424 images of three cameras; [C] images as JPEG bytes in columns, column
#   names with `.` spelt `_`, each table's metadata in `<table>/<table>_meta/` (or `meta/`).
# - [D] observation.state [16]: per hand xyz, a quaternion, the gripper; [C] the quaternion is x, y, z, w
#   and the left hand comes first.
# - [D] the gripper's travel in mm: 0 = fully open .. 90 = fully closed (closing increases).
# - [D] action [2] is the two gripper targets only; [C] the loader builds its action chunks from future
#   states: so does this contract (action_source: next_state), and the recorded targets are not read.
# - [D] poses in the UMI world frame (x forward, y left, z up); [I] in metres.
# - No URDF (a handheld rig): no FK check. A quaternion read in the wrong order stays a unit quaternion and
#   moves as smoothly: no check here can tell; check it in `dataengine view --source` against the wrist view.
# Check on the real data first: `dataengine audit` on one table (the 16 values' ranges: metres, the 0..90
# gripper), `dataengine view --source` (the quaternion order, the hands' sides).
contract_version: 1
name: hy_embodied_umi
description: Hy-Embodied-0.5 VLA data, a handheld two-fingertip UMI rig, EEF poses and grippers.
source:
  format: lance
  files: ["hy_embodied/table_*"]  # every table; or pass them to `dataengine convert`
  revision: Tencent-Hunyuan/Hy-Embodied-0.5-VLA@8ba4c8cbdf42a4bcf0a19be4bd2841405dfe15e9
  schema_version: v3.0
  control_hz: 30
  time_key: timestamp
  robot:
    name: hy_umi
    embodiment: hy_umi_handheld
    base: fixed
    arms: 2
  episodes: {mode: per_group}
canonical_frame: umi_world
cameras:
  - {view: primary, stream: observation.images.cam_high, encoding: jpeg}
  - {view: wrist_left, stream: observation.images.cam_left_wrist, encoding: jpeg}
  - {view: wrist_right, stream: observation.images.cam_right_wrist, encoding: jpeg}
language: {source: metadata, key: task}
control: {supervision: eef, action_source: next_state}
fields:
  - name: left_eef
    kind: pose
    role: state
    stream: observation.state
    target: left.eef
    position: {path: "", unit: m, indices: [0, 1, 2]}  # [I] metres
    orientation: {path: "", indices: [3, 4, 5, 6], rotation: {convention: quat, order: xyzw}}  # [C]
    frame: {parent: umi_world}
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {indices: [7]},
     unit: mm, closed: 90.0, open: 0.0, target: left.gripper}
  - name: right_eef
    kind: pose
    role: state
    stream: observation.state
    target: right.eef
    position: {path: "", unit: m, indices: [8, 9, 10]}
    orientation: {path: "", indices: [11, 12, 13, 14], rotation: {convention: quat, order: xyzw}}
    frame: {parent: umi_world}
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {indices: [15]},
     unit: mm, closed: 90.0, open: 0.0, target: right.gripper}
