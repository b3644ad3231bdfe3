# The canonical 80-D state/action layout (MM-ABC paper, Section 5.3): a = a_L (+) a_R (+) a_B in R^(29+29+22).
# State and action share it. Every index in the code base comes from this file.
# Ranges are half-open: [start, stop). `kind` says what the slots hold; `unit` is the SI unit of each slot
# (a list when the slots differ); `normalization` is how training statistics normalise the segment.
version: 1
dims: 80
blocks:
  left: 29
  right: 29
  body: 22
segments:
  - {name: left.joints,     start: 0,  stop: 7,  kind: joints,    group: left,  unit: rad, normalization: mean_std,
     doc: "up to 7 arm joints (prismatic joints in m)"}
  - {name: left.eef_pos,    start: 7,  stop: 10, kind: eef_pos,   group: left,  unit: m,   normalization: mean_std,
     components: [x, y, z], doc: "TCP position in the canonical parent frame"}
  - {name: left.eef_rot6d,  start: 10, stop: 16, kind: eef_rot6d, group: left,  unit: "1", normalization: identity,
     components: [r00, r10, r20, r01, r11, r21], doc: "first two columns of R (Zhou et al. 2019), column-major"}
  - {name: left.gripper,    start: 16, stop: 17, kind: gripper,   group: left,  unit: "1", normalization: identity,
     doc: "opening fraction, 0 = closed, 1 = open"}
  - {name: left.hand,       start: 17, stop: 29, kind: hand,      group: left,  unit: rad, normalization: mean_std,
     doc: "up to 12 hand joints"}
  - {name: right.joints,    start: 29, stop: 36, kind: joints,    group: right, unit: rad, normalization: mean_std,
     doc: "up to 7 arm joints (prismatic joints in m)"}
  - {name: right.eef_pos,   start: 36, stop: 39, kind: eef_pos,   group: right, unit: m,   normalization: mean_std,
     components: [x, y, z], doc: "TCP position in the canonical parent frame"}
  - {name: right.eef_rot6d, start: 39, stop: 45, kind: eef_rot6d, group: right, unit: "1", normalization: identity,
     components: [r00, r10, r20, r01, r11, r21], doc: "first two columns of R (Zhou et al. 2019), column-major"}
  - {name: right.gripper,   start: 45, stop: 46, kind: gripper,   group: right, unit: "1", normalization: identity,
     doc: "opening fraction, 0 = closed, 1 = open"}
  - {name: right.hand,      start: 46, stop: 58, kind: hand,      group: right, unit: rad, normalization: mean_std,
     doc: "up to 12 hand joints"}
  - {name: body.base_vel,   start: 58, stop: 61, kind: base_vel,  group: body,  unit: [m/s, m/s, rad/s], normalization: mean_std,
     components: [vx, vy, wz], doc: "base twist in the base frame"}
  - {name: body.base_pose,  start: 61, stop: 64, kind: base_pose, group: body,  unit: [m, m, rad], normalization: mean_std,
     components: [x, y, yaw], doc: "planar base pose relative to the first retained frame, yaw unwrapped"}
  - {name: body.torso,      start: 64, stop: 68, kind: torso,     group: body,  unit: rad, normalization: mean_std,
     doc: "up to 4 torso/waist joints"}
  - {name: body.lift,       start: 68, stop: 69, kind: lift,      group: body,  unit: m,   normalization: mean_std,
     doc: "lift height"}
  - {name: body.head,       start: 69, stop: 72, kind: head,      group: body,  unit: rad, normalization: mean_std,
     doc: "up to 3 head joints"}
  - {name: body.aux,        start: 72, stop: 80, kind: aux,       group: body,  unit: "1", normalization: mean_std,
     doc: "auxiliary channels, declared per contract"}
