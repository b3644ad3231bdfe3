# RealSource World (RealSource RS-02): HF RealSourceData/RealSource-World, per-task folders, each a LeRobot v2.1
# dataset [I from the layout]: list every task folder under `source.files`. Follows the HF card and
# ../shared/CORPUS-SOURCES.md §7 (vectors from a third-party converter). Replica:
# `dataengine synth OUT --dataset realsource`.
#
# Facts and their standing ([D] documented, [C] third-party code, [I] inferred):
# - [D] 30 fps; head and two hand cameras 720 x 1280, AV1 [C]; a 57-D state and a 17-D action.
# - [C] names as below; another copy declares a 71-D state with the same first 17 entries: every value is
#   read by its name, never by position, so both widths read alike (and a missing name is named).
# - [C] the end poses are xyz + a w, x, y, z quaternion (`LeftEnd_Qw..Qz`).
# - [C] the action is the leader arm's joint readings: absolute joint targets for the follower.
# - [I] joints in degrees and velocities in deg/s (the RealMan SDK's default, FlagOpen/RoboCOIN@b3261fe7
#   README); t1_joint_velocity and t1_fk_disagreement decide on the real data.
# - [I] the end pose is the flange of each arm, in its arm's base, in metres. The RS-02 has no public URDF:
#   the RealMan RM75's (7 DoF) stands in for the FK check, which then judges the arm, not the placement.
# - [I] the arm bases stand at y = +-0.3 m on the lift's carriage, the canonical frame here (the arms ride
#   the lift; body.lift holds its height).
# - [I] grippers 0 = closed .. 1000 = open (the RealMan gripper's position range); Lift.position in mm.
# - [C] Lift.command is -1 / 0 / 1 (down, hold, up): not a target, not read.
# - The forces and torques fill no slot.
# Check on the real data first: `dataengine audit` (the state's width and the names; the joints' ranges
# against degrees; the grippers' range), `dataengine plan` on a few episodes (t1_fk_disagreement with the
# stand-in URDF: the quaternion order and the flange), `dataengine view --source`.
contract_version: 1
name: realsource_world
description: RealSource World, RS-02 (two 7-DoF arms on a lift), leader-arm joint targets.
source:
  format: lerobot
  files: ["realsource_world/*"]  # every task folder; or pass them to `dataengine convert`
  revision: RealSourceData/RealSource-World
  schema_version: v2.1
  control_hz: 30
  time_key: timestamp
  robot:
    name: realsource_rs02
    embodiment: realsource_rs02
    urdf: ../../../shared/data/urdf/realman/rm_75.urdf  # [I] one RM75 arm stands in for each RS-02 arm
    base: differential
    arms: 2
  episodes: {mode: per_group}
canonical_frame: lift_carriage
frames:
  - {name: left_arm_base, parent: lift_carriage, transform: {xyz: [0.0, 0.3, 0.0], unit: m}}   # [I]
  - {name: right_arm_base, parent: lift_carriage, transform: {xyz: [0.0, -0.3, 0.0], unit: m}}  # [I]
cameras:
  - {view: primary, stream: observation.images.head, encoding: video}
  - {view: wrist_left, stream: observation.images.left_hand, encoding: video}
  - {view: wrist_right, stream: observation.images.right_hand, encoding: video}
language: {source: metadata, key: task}
control: {supervision: joint, action_source: stream}
fields:
  - {name: left_q, kind: joints, role: state, stream: observation.state, path: "", unit: deg, target: left.joints,
     urdf_parent: left_arm_base, select: {names: [LeftFollowerArm_Joint1.pos, LeftFollowerArm_Joint2.pos, LeftFollowerArm_Joint3.pos, LeftFollowerArm_Joint4.pos, LeftFollowerArm_Joint5.pos, LeftFollowerArm_Joint6.pos, LeftFollowerArm_Joint7.pos]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7],
     velocity: {stream: observation.state, path: "", unit: deg/s, names: [LeftJoint_Vel1, LeftJoint_Vel2, LeftJoint_Vel3, LeftJoint_Vel4, LeftJoint_Vel5, LeftJoint_Vel6, LeftJoint_Vel7]}}  # [I] degrees
  - name: left_eef
    kind: pose
    role: state
    stream: observation.state
    target: left.eef
    position: {path: "", unit: m, names: [LeftEnd_X, LeftEnd_Y, LeftEnd_Z]}  # [I] metres
    orientation: {path: "", names: [LeftEnd_Qw, LeftEnd_Qx, LeftEnd_Qy, LeftEnd_Qz], rotation: {convention: quat, order: wxyz}}
    frame: {parent: left_arm_base, link: Link7}  # [I] the flange, in the arm's base
  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {names: [LeftGripper.pos]},
     unit: "1", closed: 0.0, open: 1000.0, target: left.gripper}  # [I] range and direction
  - {name: left_q_cmd, kind: joints, role: action, stream: action, path: "", unit: deg, target: left.joints,
     select: {names: [LeftLeaderArm_Joint1.pos, LeftLeaderArm_Joint2.pos, LeftLeaderArm_Joint3.pos, LeftLeaderArm_Joint4.pos, LeftLeaderArm_Joint5.pos, LeftLeaderArm_Joint6.pos, LeftLeaderArm_Joint7.pos]}, action: {type: joint_target}}
  - {name: left_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [LeftGripper.pos]},
     unit: "1", closed: 0.0, open: 1000.0, target: left.gripper, action: {type: joint_target}}
  - {name: right_q, kind: joints, role: state, stream: observation.state, path: "", unit: deg, target: right.joints,
     urdf_parent: right_arm_base, select: {names: [RightFollowerArm_Joint1.pos, RightFollowerArm_Joint2.pos, RightFollowerArm_Joint3.pos, RightFollowerArm_Joint4.pos, RightFollowerArm_Joint5.pos, RightFollowerArm_Joint6.pos, RightFollowerArm_Joint7.pos]},
     urdf_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7],
     velocity: {stream: observation.state, path: "", unit: deg/s, names: [RightJoint_Vel1, RightJoint_Vel2, RightJoint_Vel3, RightJoint_Vel4, RightJoint_Vel5, RightJoint_Vel6, RightJoint_Vel7]}}  # [I] degrees
  - name: right_eef
    kind: pose
    role: state
    stream: observation.state
    target: right.eef
    position: {path: "", unit: m, names: [RightEnd_X, RightEnd_Y, RightEnd_Z]}  # [I] metres
    orientation: {path: "", names: [RightEnd_Qw, RightEnd_Qx, RightEnd_Qy, RightEnd_Qz], rotation: {convention: quat, order: wxyz}}
    frame: {parent: right_arm_base, link: Link7}  # [I] the flange, in the arm's base
  - {name: right_grip, kind: gripper, role: state, stream: observation.state, path: "", select: {names: [RightGripper.pos]},
     unit: "1", closed: 0.0, open: 1000.0, target: right.gripper}  # [I] range and direction
  - {name: right_q_cmd, kind: joints, role: action, stream: action, path: "", unit: deg, target: right.joints,
     select: {names: [RightLeaderArm_Joint1.pos, RightLeaderArm_Joint2.pos, RightLeaderArm_Joint3.pos, RightLeaderArm_Joint4.pos, RightLeaderArm_Joint5.pos, RightLeaderArm_Joint6.pos, RightLeaderArm_Joint7.pos]}, action: {type: joint_target}}
  - {name: right_grip_cmd, kind: gripper, role: action, stream: action, path: "", select: {names: [RightGripper.pos]},
     unit: "1", closed: 0.0, open: 1000.0, target: right.gripper, action: {type: joint_target}}
  - {name: lift, kind: scalar, role: state, stream: observation.state, path: "", select: {names: [Lift.position]},
     unit: mm, target: body.lift}  # [I] mm
