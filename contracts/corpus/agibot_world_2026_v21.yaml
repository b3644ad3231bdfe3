# AgiBot World 2026 (AgiBot G2): HF agibot-world/AgiBotWorld2026, tracks ImitationLearning etc. Every
# `<start>_<end>.tar.gz` shard of a task is a complete LeRobot v2.1 dataset: unpack each, and list them all
# under `source.files`. Follows the HF card and ../shared/CORPUS-SOURCES.md §10 (per-archive info.json as
# third-party converters read it). Replica: `dataengine synth OUT --dataset agibot_2026`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] robot_type g2a, 30 fps, per-episode parquet; AV1 video [C].
# - [D] observation.state and action carry `field_descriptions` ({block: {dimensions, indices}}) instead of
#   `names`, and [C] their length and indices change from archive to archive: every value here is read by
#   its block name (`state/joint/position[k]` is value k of that block), never by position.
# - [C] hand cameras are 1056 x 1280 but twice that in some shards: every view is scaled to one size
#   (`cameras[].size`); a shard already at the size is stream-copied.
# - [C] grippers: 0 = open, about -0.91 = closed, in the state and the action (the opposite sign of Beta's).
# - [I] joint/position is the left arm's 7 joints then the right's (as in AgiBot World Beta).
# - [I] end/position, end/orientation (xyzw) is the flange in the robot base; end/arm_* is the same flange
#   in arm_base_link, which moves with the 5-joint waist [C], and is not read.
# - [I] robot/velocity is (x_vel, yaw_vel) of a differential base command.
# - The waist (5 joints) fills no slot: the canonical torso has 4 and the joints' meaning is undocumented.
# - No FK check: the G2's URDF (AgibotTech/genie_sim, G2_omnipicker.urdf) is not among the shared URDFs;
#   set source.robot.urdf and add `link:` to the poses where you have it.
# Check on the real data first: `dataengine audit` on two shards (their field_descriptions), `dataengine
# plan` (t1_gripper_range: the gripper's -0.91; t1_joint_velocity: the joint order), `dataengine view --source`.
contract_version: 1
name: agibot_world_2026
description: AgiBot World 2026, AgiBot G2 (two 7-DoF arms, 3-DoF head, 5-DoF waist, wheeled base), absolute joint targets.
source:
  format: lerobot
  files: ["agibot_world_2026/*/*/task_*/*_*"]  # each unpacked shard (the folder holding meta/); or pass them to `dataengine convert`
  revision: agibot-world/AgiBotWorld2026
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: agibot_g2
    embodiment: agibot_g2
    base: differential
    arms: 2
  episodes: {mode: per_group}
canonical_frame: base_link
cameras:
  - {view: primary, stream: observation.images.top_head, encoding: video, size: {width: 640, height: 400}}
  - {view: wrist_left, stream: observation.images.hand_left, encoding: video, size: {width: 1280, height: 1056}}
  - {view: wrist_right, stream: observation.images.hand_right, encoding: video, size: {width: 1280, height: 1056}}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: left.joints,
     select: {names: ["state/joint/position[0]", "state/joint/position[1]", "state/joint/position[2]", "state/joint/position[3]", "state/joint/position[4]", "state/joint/position[5]", "state/joint/position[6]"]},
     velocity: {stream: observation.state, path: "", unit: rad/s, names: ["state/joint/velocity[0]", "state/joint/velocity[1]", "state/joint/velocity[2]", "state/joint/velocity[3]", "state/joint/velocity[4]", "state/joint/velocity[5]", "state/joint/velocity[6]"]}}
  - name: left_eef
    kind: pose
    role: state
    stream: observation.state
    target: left.eef
    position: {path: "", unit: m, names: ["state/end/position[0]", "state/end/position[1]", "state/end/position[2]"]}
    orientation: {path: "", names: ["state/end/orientation[0]", "state/end/orientation[1]", "state/end/orientation[2]", "state/end/orientation[3]"], rotation: {convention: quat, order: xyzw}}
    frame: {parent: base_link}  # [I] the flange in the robot base
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "",
     select: {names: ["state/left_effector/position[0]"]}, unit: "1", closed: -0.91, open: 0.0, target: left.gripper}  # [C]
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: right.joints,
     select: {names: ["state/joint/position[7]", "state/joint/position[8]", "state/joint/position[9]", "state/joint/position[10]", "state/joint/position[11]", "state/joint/position[12]", "state/joint/position[13]"]},
     velocity: {stream: observation.state, path: "", unit: rad/s, names: ["state/joint/velocity[7]", "state/joint/velocity[8]", "state/joint/velocity[9]", "state/joint/velocity[10]", "state/joint/velocity[11]", "state/joint/velocity[12]", "state/joint/velocity[13]"]}}
  - name: right_eef
    kind: pose
    role: state
    stream: observation.state
    target: right.eef
    position: {path: "", unit: m, names: ["state/end/position[3]", "state/end/position[4]", "state/end/position[5]"]}
    orientation: {path: "", names: ["state/end/orientation[4]", "state/end/orientation[5]", "state/end/orientation[6]", "state/end/orientation[7]"], rotation: {convention: quat, order: xyzw}}
    frame: {parent: base_link}  # [I] the flange in the robot base
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "",
     select: {names: ["state/right_effector/position[0]"]}, unit: "1", closed: -0.91, open: 0.0, target: right.gripper}  # [C]
  - {name: head, kind: joints, role: state, stream: observation.state, path: "", unit: rad, target: body.head,
     select: {names: ["state/head/position[0]", "state/head/position[1]", "state/head/position[2]"]}}
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: left.joints,
     select: {names: ["action/joint/position[0]", "action/joint/position[1]", "action/joint/position[2]", "action/joint/position[3]", "action/joint/position[4]", "action/joint/position[5]", "action/joint/position[6]"]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action, path: "",
     select: {names: ["action/left_effector/position[0]"]}, unit: "1", closed: -0.91, open: 0.0, target: left.gripper,
     action: {type: joint_target}}  # [C]
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: right.joints,
     select: {names: ["action/joint/position[7]", "action/joint/position[8]", "action/joint/position[9]", "action/joint/position[10]", "action/joint/position[11]", "action/joint/position[12]", "action/joint/position[13]"]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action, path: "",
     select: {names: ["action/right_effector/position[0]"]}, unit: "1", closed: -0.91, open: 0.0, target: right.gripper,
     action: {type: joint_target}}  # [C]
  - {name: head_cmd, kind: joints, role: action, stream: action, path: "", unit: rad, target: body.head,
     select: {names: ["action/head/position[0]", "action/head/position[1]", "action/head/position[2]"]},
     action: {type: joint_target}}
  - {name: base_cmd, kind: base_velocity, role: action, stream: action, frame: base, action: {type: velocity},
     linear: {path: "", unit: m/s, names: ["action/robot/velocity[0]"]},
     angular: {path: "", unit: rad/s, names: ["action/robot/velocity[1]"]}}  # [I] x_vel, yaw_vel
