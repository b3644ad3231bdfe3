"""The frame-contract schema (pydantic). `contracts/schema.json` is generated from it.

A contract says, for one source dataset, what every recorded field means: where it lives (stream and path
inside the message), its unit, the canonical segment it fills, its frame (parent frame, TCP offset or URDF
frame), its rotation convention, its gripper range and direction, and, for actions, the control type and
temporal semantics. Unknown keys are errors everywhere: a typo must never be silently ignored.

Checks that need more than the document itself (the canonical layout, the unit table, the URDF) live in
`checks.py`, so this module stays a pure schema.
"""

from __future__ import annotations

import re
import string
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from dataengine.contract.thresholds import TierThresholds
from dataengine.core.rotations import RotationConvention

CANONICAL_VIEWS = ("primary", "wrist_left", "wrist_right")
SourceFormat = Literal[
    "ros1", "ros2-sqlite3", "ros2-mcap", "mcap", "hdf5", "lerobot", "zarr", "rlds", "lance"
]
Role = Literal["state", "action"]
SyncMode = Literal["asof", "interp", "hold"]
StampSource = Literal["header", "receive"]

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- rotation conventions (discriminated by `convention`) -------------------------------------------------


class QuatRotation(Strict):
    convention: Literal["quat"]
    order: Literal["wxyz", "xyzw"] = Field(description="component order; ROS and scipy use xyzw")

    def to_convention(self) -> RotationConvention:
        return RotationConvention("quat", quat_order=self.order)


class EulerRotation(Strict):
    convention: Literal["euler"]
    sequence: str = Field(pattern=r"^[xyz]{3}$", description="axis order, e.g. xyz or zyx")
    frame: Literal["intrinsic", "extrinsic"] = Field(
        description="intrinsic: rotate about the moving axes; extrinsic: about the fixed axes"
    )
    unit: Literal["rad", "deg"]

    @field_validator("sequence")
    @classmethod
    def _proper(cls, v: str) -> str:
        if v[0] == v[1] or v[1] == v[2]:
            raise ValueError("consecutive axes must differ (e.g. xyz, zyz)")
        return v

    def to_convention(self) -> RotationConvention:
        return RotationConvention(
            "euler",
            euler_seq=self.sequence,
            euler_intrinsic=self.frame == "intrinsic",
            degrees=self.unit == "deg",
        )


class AxisAngleRotation(Strict):
    convention: Literal["axis_angle"]
    unit: Literal["rad", "deg"] = Field(description="unit of the vector's magnitude (a rotation vector)")

    def to_convention(self) -> RotationConvention:
        return RotationConvention("axis_angle", degrees=self.unit == "deg")


class MatrixRotation(Strict):
    convention: Literal["matrix"]
    layout: Literal["row_major", "column_major"] = Field(description="how the 9 entries are flattened")

    def to_convention(self) -> RotationConvention:
        return RotationConvention("matrix", layout="rows" if self.layout == "row_major" else "columns")


class Rot6dRotation(Strict):
    convention: Literal["rot6d"]
    layout: Literal["rows", "columns"] = Field(description="first two rows or first two columns of R")

    def to_convention(self) -> RotationConvention:
        return RotationConvention("rot6d", layout=self.layout)


RotationSpec = Annotated[
    QuatRotation | EulerRotation | AxisAngleRotation | MatrixRotation | Rot6dRotation,
    Field(discriminator="convention"),
]


class FixedRotation(Strict):
    """A constant rotation written in any convention, e.g. `{convention: euler, sequence: xyz, ...,
    value: [0, 0, 90]}`."""

    rotation: RotationSpec
    value: list[float]

    @model_validator(mode="after")
    def _width(self) -> FixedRotation:
        w = self.rotation.to_convention().width
        if len(self.value) != w:
            raise ValueError(f"{self.rotation.convention} rotation needs {w} values, got {len(self.value)}")
        return self


class Transform(Strict):
    """A rigid offset: translation `xyz` (in `unit`) then an optional rotation (identity when omitted)."""

    xyz: list[float] = Field(min_length=3, max_length=3)
    unit: str = "m"
    rotation: FixedRotation | None = None


class StaticFrame(Strict):
    """A named frame fixed relative to its parent, e.g. an arm's mounting on the base."""

    name: str
    parent: str
    transform: Transform


# --- source -----------------------------------------------------------------------------------------------


class RobotSpec(Strict):
    name: str
    embodiment: str = Field(description="profile / embodiment id used in the mixture, e.g. mm30_dual_piper")
    urdf: str | None = Field(
        None, description="path relative to this contract, or example-robot-data://<pkg>/..."
    )
    base: Literal["fixed", "omni", "differential", "legged"] = "fixed"
    arms: Literal[1, 2] = 1


class EpisodeSplit(Strict):
    """How source files become episodes."""

    mode: Literal["per_file", "per_group", "topic", "marker"] = Field(
        "per_file",
        description="per_file: one bag/file is one episode; per_group: one HDF5 demo / LeRobot "
        "episode / zarr slice each; topic: a new episode at each message on `topic`; "
        "marker: at each message on `topic` whose `path` equals `value`",
    )
    topic: str | None = None
    path: str | None = None
    value: str | int | float | bool | None = None

    @model_validator(mode="after")
    def _needs(self) -> EpisodeSplit:
        if self.mode in ("topic", "marker") and not self.topic:
            raise ValueError(f"episode split `{self.mode}` needs `topic`")
        if self.mode == "marker" and (self.path is None or self.value is None):
            raise ValueError("episode split `marker` needs `path` and `value`")
        return self


# the fields LeRobot's video_path templates use: v3.0 video_key, chunk_index, file_index; v2.1 video_key,
# episode_chunk, episode_index
VIDEO_PATH_FIELDS = {"video_key", "chunk_index", "file_index", "episode_chunk", "episode_index"}


SIDECAR_FIELDS = {"episode", "task", "video_key"}


class SidecarSpec(Strict):
    """Files beside each episode's file, for a release that ships them in files or archives of their own
    (AgiBot World Beta: `observations/<task>/<episode>/videos/*.mp4` and `task_info/task_<task>.json` beside
    `proprio_stats/<task>/<episode>/proprio_stats.h5`; ABC-130k: `annotation.mcap` beside `episode.mcap`).
    Templates are relative to the episode file's folder: `{episode}` is that folder's name, `{task}` its
    parent's, `{video_key}` a camera's `stream`."""

    videos: str | None = Field(
        None,
        description="each camera's video, e.g. ../../../observations/{task}/{episode}/videos/{video_key}.mp4; "
        "row k meets frame k",
    )
    metadata: str | None = Field(
        None,
        description="a JSON file of the episode's metadata (language, labels), e.g. "
        "../../../task_info/task_{task}.json: an object, or a list of objects of which the one whose "
        "`match` key equals {episode}",
    )
    match: str = Field("episode_id", description="the key that names the episode in a list of records")
    topics: str | None = Field(
        None,
        description="MCAP: another MCAP file whose topics join the episode's, e.g. annotation.mcap (ABC-130k's "
        "/instruction); a topic in both is read from the episode's own file",
    )

    @model_validator(mode="after")
    def _fields(self) -> SidecarSpec:
        for name in ("videos", "metadata", "topics"):
            t = getattr(self, name)
            if t is None:
                continue
            try:
                used = {f for _, f, _, _ in string.Formatter().parse(t) if f is not None}
            except ValueError as e:
                raise ValueError(f"sidecars.{name} {t!r}: {e}") from None
            unknown = sorted(used - SIDECAR_FIELDS)
            if unknown:
                raise ValueError(
                    f"sidecars.{name} {t!r}: unknown field(s) {', '.join(unknown)}; it may use "
                    f"{', '.join(sorted(SIDECAR_FIELDS))}"
                )
            if name == "videos" and "video_key" not in used:
                raise ValueError(f"sidecars.videos {t!r} needs {{video_key}}")
        return self


def ntsc_exact(hz: float) -> float:
    """29.97 -> 30000/1001 (and 59.94, 23.976, 119.88 alike): a rate within 5e-5 of n * 1000 / 1001 for a
    whole n, but not itself whole, is that NTSC rate; any other rate is kept as written."""
    n = round(hz * 1.001)
    if n >= 1 and abs(hz - round(hz)) > 1e-3 and abs(hz - n * 1000 / 1001) <= 5e-5 * hz:
        return n * 1000 / 1001
    return hz


class SourceSpec(Strict):
    format: SourceFormat
    files: list[str] = Field(min_length=1, description="globs relative to the contract's directory")
    revision: str | None = Field(None, description="upstream revision (git commit, dataset version)")
    sha256: str | None = Field(None, pattern=r"^[0-9a-f]{64}$", description="checksum pinning the source")
    schema_version: str | None = Field(None, description="source schema, e.g. LeRobot codebase_version")
    control_hz: float = Field(
        gt=0,
        le=1000,
        description="the control clock every stream is synced to; an NTSC rate written short (29.97, 59.94, "
        "23.976) is read as the exact n * 1000 / 1001 its cameras run at, so that the video's timestamps, the "
        "rows' and from_timestamp never drift apart",
    )
    robot: RobotSpec
    episodes: EpisodeSplit = EpisodeSplit()
    time_key: str | None = Field(
        None,
        description="grid formats (HDF5, LeRobot, zarr): key or column holding "
        "each sample's time; absent: sample index / control_hz",
    )
    time_unit: Literal["s", "ms", "us", "ns"] = "s"
    stamps: dict[str, str] = Field(
        default_factory=dict,
        description="JSON/protobuf MCAP: topic -> path of the message's own stamp (a {sec, nsec} struct, or "
        "a number in `time_unit`), where it is not at `timestamp` or `header.stamp`; read by `timestamp: header`",
    )
    video_pairing: Literal["index", "timestamp"] = Field(
        "index",
        description="LeRobot: pair row k with the video frame at its frame_index (the order LeRobot writes "
        "frames in), or with the frame at its timestamp (LeRobot's loader rule: frame j is at j / fps); the "
        "offset between the two is measured and recorded either way",
    )
    video_path: str | None = Field(
        None,
        description="LeRobot: the video path template, relative to the dataset, instead of its metadata's, "
        "for a set whose files are elsewhere, e.g. video/{video_key}/chunk-{chunk_index:03d}/"
        "file-{file_index:03d}.mp4 (v3.0) or video/chunk-{episode_chunk:03d}/{video_key}/"
        "episode_{episode_index:06d}.mp4 (v2.1)",
    )
    sidecars: SidecarSpec | None = Field(
        None,
        description="HDF5: each episode's videos and metadata in files of their own beside it; MCAP: a "
        "second MCAP file of topics beside it",
    )
    hook: str | None = Field(
        None,
        description="name of a registered source hook (entry point "
        "`dataengine.hooks`); a last resort, never a module path",
    )

    @field_validator("control_hz")
    @classmethod
    def _exact_ntsc(cls, v: float) -> float:
        return ntsc_exact(v)

    @model_validator(mode="after")
    def _pinned(self) -> SourceSpec:
        if not (self.revision or self.sha256):
            raise ValueError("pin the source with `revision` or `sha256`")
        return self

    @model_validator(mode="after")
    def _sidecars(self) -> SourceSpec:
        sc = self.sidecars
        if sc is None:
            return self
        if self.format == "mcap":
            if sc.videos or sc.metadata:
                raise ValueError(
                    "an MCAP source's sidecars are `topics` (another MCAP file), not videos or metadata"
                )
        elif self.format != "hdf5":
            raise ValueError(f"sidecars are for HDF5 and MCAP sources, not format {self.format}")
        elif sc.topics:
            raise ValueError("sidecars.topics is for MCAP sources (another MCAP file beside each episode)")
        return self

    @model_validator(mode="after")
    def _video_path(self) -> SourceSpec:
        if self.video_path is None:
            return self
        if self.format != "lerobot":
            raise ValueError(f"video_path is for LeRobot sources, not format {self.format}")
        t = self.video_path
        if t.startswith("/") or ".." in t.split("/") or "\\" in t:
            raise ValueError(f"video_path {t!r} must be relative to the dataset and stay inside it")
        try:
            names = {f for _, f, _, _ in string.Formatter().parse(t) if f is not None}
        except ValueError as e:
            raise ValueError(f"video_path {t!r}: {e}") from None
        unknown = sorted(names - VIDEO_PATH_FIELDS)
        if unknown or "video_key" not in names:
            raise ValueError(
                f"video_path {t!r}: "
                + (f"unknown field(s) {', '.join(unknown)}; " if unknown else "")
                + f"it needs {{video_key}} and may use {', '.join(sorted(VIDEO_PATH_FIELDS - {'video_key'}))}"
            )
        return self


class CameraCrop(Strict):
    """A region of the recorded frame, in pixels: e.g. the left image of a side-by-side stereo pair."""

    x: int = Field(ge=0, description="left edge")
    y: int = Field(ge=0, description="top edge")
    width: int = Field(gt=0, multiple_of=2, description="even: the written video is 4:2:0")
    height: int = Field(gt=0, multiple_of=2, description="even: the written video is 4:2:0")


class CameraSize(Strict):
    """The size every frame of a view is scaled to, in pixels (after any crop)."""

    width: int = Field(gt=0, multiple_of=2, description="even: the written video is 4:2:0")
    height: int = Field(gt=0, multiple_of=2, description="even: the written video is 4:2:0")


class CameraSpec(Strict):
    view: Literal["primary", "wrist_left", "wrist_right"]
    stream: str = Field(description="topic, HDF5 key or LeRobot video key")
    encoding: Literal["jpeg", "png", "raw", "video"] = "jpeg"
    crop: CameraCrop | None = Field(
        None,
        description="write only this region of each frame (a packed stereo pair's left half); the view is "
        "then encoded again, never stream-copied",
    )
    size: CameraSize | None = Field(
        None,
        description="scale every frame to this size, for a view recorded at several sizes across a "
        "profile's sources (AgiBot World 2026's archives): one dataset holds one size per view. Episodes "
        "already at this size (and without a crop) are still stream-copied",
    )
    timestamp: StampSource = "header"
    max_age_s: float | None = Field(
        None, gt=0, description="as-of staleness limit; default: tier stale_max_age_s"
    )
    required: bool = True


class LanguageSpec(Strict):
    source: Literal["constant", "stream", "metadata", "none"]
    value: str | None = Field(None, description="the instruction, for source: constant")
    stream: str | None = Field(None, description="topic or key holding the instruction, for source: stream")
    path: str = Field(
        "data",
        description="for source: stream, the field of a message holding the text (std_msgs/String's `data`; "
        "a protobuf or JSON message's own field)",
    )
    key: str | None = Field(None, description="metadata key (HDF5 attr, LeRobot task), for source: metadata")

    @model_validator(mode="after")
    def _needs(self) -> LanguageSpec:
        need = {"constant": "value", "stream": "stream", "metadata": "key"}.get(self.source)
        if need and getattr(self, need) in (None, ""):
            raise ValueError(f"language source `{self.source}` needs `{need}`")
        return self


# --- action semantics -------------------------------------------------------------------------------------


class ActionSemantics(Strict):
    """What a recorded command means. Canonical: action[t] acts on the step from state t to t+1."""

    type: Literal["joint_target", "pose_target", "delta", "velocity"]
    delay_steps: int | None = Field(
        None, ge=-100, le=100, description="command takes effect this many steps after it was recorded"
    )
    delay_s: float | None = Field(None, ge=-10, le=10, description="the same delay in seconds")
    delta_reference: Literal["state", "previous_action"] | None = Field(
        None, description="for type delta: what the delta is added to"
    )
    rotation_delta_frame: Literal["body", "world"] = "body"

    @model_validator(mode="after")
    def _consistent(self) -> ActionSemantics:
        if self.delay_steps is not None and self.delay_s is not None:
            raise ValueError("give the delay as `delay_steps` or `delay_s`, not both")
        if self.type == "delta" and self.delta_reference is None:
            raise ValueError("a delta action needs `delta_reference` (state or previous_action)")
        if self.type != "delta" and self.delta_reference is not None:
            raise ValueError("`delta_reference` only applies to type delta")
        return self


# --- fields -----------------------------------------------------------------------------------------------


class _FieldBase(Strict):
    name: str = Field(description="identifier, unique in the contract")
    role: Role
    stream: str = Field(description="topic (ROS/MCAP), dataset key (HDF5/zarr) or column (LeRobot)")
    timestamp: StampSource = Field("header", description="header.stamp or the bag's receive time")
    sync: SyncMode = "interp"
    max_age_s: float | None = Field(
        None, gt=0, description="as-of staleness limit; default: tier stale_max_age_s"
    )
    action: ActionSemantics | None = Field(None, description="required for role action")

    @field_validator("name")
    @classmethod
    def _ident(cls, v: str) -> str:
        if not _IDENT.match(v):
            raise ValueError("must be an identifier (letters, digits, _)")
        return v

    @model_validator(mode="after")
    def _action_iff_role(self):
        if self.role == "action" and self.action is None:
            raise ValueError("an action field needs `action:` (type and temporal semantics)")
        if self.role == "state" and self.action is not None:
            raise ValueError("`action:` only applies to role action")
        return self


class ValueSelect(Strict):
    """Which entries of the value at `path` to take: by JointState name or by index."""

    names: list[str] | None = Field(None, min_length=1)
    indices: list[int] | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _one(self) -> ValueSelect:
        if self.names is not None and self.indices is not None:
            raise ValueError("select by `names` or by `indices`, not both")
        return self


class JointVelocity(Strict):
    """Where the same joints' measured velocities are, when the source records them. They fill no canonical
    slot: Tier 1 compares them with the derivative of the positions, which exposes a wrong unit or index
    on either side."""

    path: str = Field("velocity", description="dotted path inside the message; empty: the value itself")
    unit: str = Field(description="rad/s, deg/s, or m/s for prismatic joints")
    stream: str | None = Field(None, description="another stream than the field's (e.g. a separate HDF5 key)")
    indices: list[int] | None = Field(
        None,
        min_length=1,
        description="array entries, in slot order; default: the positions' `select` (JointState names)",
    )
    names: list[str] | None = Field(
        None,
        min_length=1,
        description="entries by the dataset's own per-value names, in slot order (a LeRobot feature's "
        "`names` or `field_descriptions`), when they differ from the positions'",
    )

    @model_validator(mode="after")
    def _one(self) -> JointVelocity:
        if self.names is not None and self.indices is not None:
            raise ValueError("select velocities by `names` or by `indices`, not both")
        return self


class Calibration(Strict):
    """A linear map from recorded values to physical ones, for joints recorded in normalised units
    (-100..100, 0..1) or raw counts: `raw` maps onto `physical`, given in the field's `unit`. One pair for
    every joint of the field, or one pair per joint."""

    raw: list[float] | list[list[float]] = Field(description="[lo, hi], or one [lo, hi] per joint")
    physical: list[float] | list[list[float]] = Field(description="the same, in the field's unit")

    @model_validator(mode="after")
    def _pairs(self) -> Calibration:
        for name in ("raw", "physical"):
            v = getattr(self, name)
            pairs = v if v and isinstance(v[0], list) else [v]
            if any(len(p) != 2 for p in pairs):
                raise ValueError(f"calibration.{name} must be [lo, hi] or a list of [lo, hi] pairs")
            if name == "raw" and any(p[0] == p[1] for p in pairs):
                raise ValueError("calibration.raw: lo and hi must differ")
        if isinstance(self.raw[0], list) != isinstance(self.physical[0], list) or (
            isinstance(self.raw[0], list) and len(self.raw) != len(self.physical)
        ):
            raise ValueError("calibration: raw and physical need the same shape")
        return self

    def apply(self, v):
        """Recorded (N, width) values to physical ones in the field's unit."""
        import numpy as np

        raw, phys = np.asarray(self.raw, dtype=float), np.asarray(self.physical, dtype=float)
        raw, phys = raw.reshape(-1, 2), phys.reshape(-1, 2)  # one row, or one per joint
        return phys[:, 0] + (v - raw[:, 0]) * (phys[:, 1] - phys[:, 0]) / (raw[:, 1] - raw[:, 0])


class JointsField(_FieldBase):
    """Joint positions (or targets) to a joints/hand/torso/head/lift segment."""

    kind: Literal["joints"]
    target: str = Field(description="canonical segment, e.g. left.joints")
    path: str = Field("position", description="dotted path inside the message, e.g. position")
    select: ValueSelect = Field(description="JointState names or array indices, in slot order")
    unit: str
    offset: int = Field(0, ge=0, description="first slot of the segment this field fills")
    urdf_joints: list[str] | None = Field(
        None,
        description="URDF joint names in the same order, when they differ from `select.names` (used for FK)",
    )
    urdf_parent: str | None = Field(
        None,
        description="frame the URDF root sits in for FK of these joints "
        "(default: canonical_frame); e.g. an arm's mount frame "
        "when one single-arm URDF serves both arms",
    )
    velocity: JointVelocity | None = Field(
        None, description="the joints' measured velocities, checked against the positions (state only)"
    )
    calibration: Calibration | None = Field(
        None,
        description="recorded values in normalised units or counts: their linear map to `unit` (without it, "
        "values that saturate at round bounds are rejected as t1_normalized_units)",
    )

    @model_validator(mode="after")
    def _velocity_fits(self) -> JointsField:
        v = self.velocity
        if v is None:
            return self
        if self.role != "state":
            raise ValueError("`velocity:` applies to state joints only")
        for key in ("indices", "names"):
            sel = getattr(v, key)
            if sel is not None and len(sel) != self.width:
                raise ValueError(f"velocity.{key} has {len(sel)} entries for {self.width} joints")
        if v.indices is None and v.names is None and self.select.names is None:
            raise ValueError("velocity needs `indices` when the positions are selected by index")
        return self

    @model_validator(mode="after")
    def _calibration_fits(self) -> JointsField:
        cal = self.calibration
        if cal is not None and isinstance(cal.raw[0], list) and len(cal.raw) != self.width:
            raise ValueError(f"calibration has {len(cal.raw)} pairs for {self.width} joints")
        return self

    @property
    def width(self) -> int:
        s = self.select
        return len(s.names) if s.names is not None else len(s.indices or [])


class ValuePath(Strict):
    path: str = Field(
        "", description="dotted path inside the message, e.g. pose.position; empty: the value itself"
    )
    unit: str
    indices: list[int] | None = Field(None, description="entries to take when the path holds an array")
    names: list[str] | None = Field(
        None,
        min_length=1,
        description="entries to take by the dataset's own per-value names (a LeRobot feature's `names`), "
        "instead of indices",
    )
    stream: str | None = Field(None, description="another stream than the field's (e.g. a separate HDF5 key)")
    scale: float = Field(
        1.0,
        description="extra factor before the unit, e.g. a controller's output range for "
        "normalised [-1, 1] commands",
    )

    @model_validator(mode="after")
    def _one_selection(self):
        if self.names is not None and self.indices is not None:
            raise ValueError("select entries by `names` or by `indices`, not both")
        return self


class OrientationPath(Strict):
    path: str = Field(
        "", description="dotted path inside the message, e.g. pose.orientation; empty: the value"
    )
    rotation: RotationSpec
    indices: list[int] | None = None
    names: list[str] | None = Field(
        None, min_length=1, description="entries by the dataset's own per-value names, instead of indices"
    )
    stream: str | None = Field(None, description="another stream than the field's (e.g. a separate HDF5 key)")
    scale: float = Field(1.0, description="extra factor on Euler or axis-angle values (normalised commands)")

    @model_validator(mode="after")
    def _one_selection(self):
        if self.names is not None and self.indices is not None:
            raise ValueError("select entries by `names` or by `indices`, not both")
        return self


class FrameSpec(Strict):
    parent: str = Field(description="frame the pose is expressed in: the canonical frame or one of `frames`")
    link: str | None = Field(
        None, description="URDF link whose pose is recorded (e.g. the flange); enables the FK cross-check"
    )
    tcp: Transform | None = Field(None, description="offset from the recorded link to the TCP")


class PoseField(_FieldBase):
    """An end-effector pose to `<arm>.eef` (fills eef_pos and eef_rot6d)."""

    kind: Literal["pose"]
    target: Literal["left.eef", "right.eef"]
    position: ValuePath
    orientation: OrientationPath
    frame: FrameSpec


class FkPoseField(Strict):
    """An end-effector pose computed by FK from a joints field (the source records no pose)."""

    kind: Literal["fk_pose"]
    name: str
    role: Role
    target: Literal["left.eef", "right.eef"]
    joints: str = Field(description="name of the joints field to run FK on")
    link: str = Field(description="URDF link whose pose FK computes")
    parent: str = Field(description="frame the URDF root sits in: the canonical frame or one of `frames`")
    tcp: Transform | None = None


class GripperEncoding(Strict):
    """Another unit and range the same key may be recorded in, episode by episode."""

    unit: str
    closed: float
    open: float

    @model_validator(mode="after")
    def _range(self) -> GripperEncoding:
        if self.closed == self.open:
            raise ValueError("`closed` and `open` must differ")
        return self


class GripperField(_FieldBase):
    """Gripper opening, normalised with the declared range and direction to 0 = closed, 1 = open."""

    kind: Literal["gripper"]
    target: Literal["left.gripper", "right.gripper"]
    path: str = "position"
    select: ValueSelect | None = Field(None, description="one name or index when the path holds an array")
    unit: str
    closed: float = Field(description="raw value when fully closed")
    open: float = Field(description="raw value when fully open; may be below `closed` (inverted range)")
    tolerance: float = Field(
        0.02,
        ge=0.0,
        le=0.5,
        description="how far past closed or open, as a fraction of the range, raw values may go before "
        "t1_gripper_range flags the frame (they are clipped to 0..1 either way); raise it for a gripper "
        "whose measured state overshoots its command, e.g. ABC-130k's 1.03 over an open of 1",
    )
    alternatives: list[GripperEncoding] = Field(
        default_factory=list,
        description="other encodings the key holds in some episodes (InternData-A1's Franka: metres in some, "
        "0..1 in others): each episode is read in the one whose range its values fit and span best, "
        "recorded as t1_gripper_encoding; an episode that fits several and opens less than half of each "
        "cannot be told, and its gripper slot is masked",
    )

    @model_validator(mode="after")
    def _range(self) -> GripperField:
        if self.closed == self.open:
            raise ValueError("`closed` and `open` must differ")
        if self.select is not None and len((self.select.names or []) + (self.select.indices or [])) != 1:
            raise ValueError("a gripper field selects exactly one value")
        return self


class BaseVelocityField(_FieldBase):
    """Planar base twist (vx, vy, wz) to body.base_vel, rotated into the base frame when needed."""

    kind: Literal["base_velocity"]
    target: Literal["body.base_vel"] = "body.base_vel"
    linear: ValuePath = Field(
        description="path to the linear velocity; x and y are used (one value: a differential base's "
        "forward speed, vy = 0)"
    )
    angular: ValuePath = Field(description="path to the angular velocity; z is used")
    frame: Literal["base", "odom"] = Field(
        "base", description="frame the twist is expressed in; odom twists are rotated by the base yaw"
    )
    base_pose: str | None = Field(None, description="base_pose field supplying yaw, for frame: odom")


class BasePoseField(_FieldBase):
    """Planar base pose to body.base_pose, made relative to the first retained frame."""

    kind: Literal["base_pose"]
    target: Literal["body.base_pose"] = "body.base_pose"
    position: ValuePath
    orientation: OrientationPath


class ScalarField(_FieldBase):
    """Plain values (lift height, auxiliary channels) to a segment, converted by unit."""

    kind: Literal["scalar"]
    target: str
    path: str
    select: ValueSelect | None = None
    unit: str
    offset: int = Field(0, ge=0)
    labels: list[str] | None = Field(None, description="what each value is, for body.aux")

    @property
    def width(self) -> int:
        if self.select is None:
            return 1
        return len(self.select.names or self.select.indices or [])


FieldSpec = Annotated[
    JointsField | PoseField | FkPoseField | GripperField | BaseVelocityField | BasePoseField | ScalarField,
    Field(discriminator="kind"),
]


class ControlSpec(Strict):
    supervision: Literal["joint", "eef"] = Field(
        description="which representation supervises the action (the source's control mode)"
    )
    action_source: Literal["stream", "next_state"] = Field(
        "stream", description="next_state: the source has no action stream; action[t] = state[t+1]"
    )


# --- the contract -----------------------------------------------------------------------------------------


class Contract(Strict):
    """One source dataset or subset, described completely enough to convert it without code."""

    contract_version: Literal[1] = 1
    extends: str | None = Field(
        None,
        description="a base contract (path relative to this one) that this one changes: mappings merge key by "
        "key, fields and frames by name, cameras by view; resolved when loading (dataengine.contract.extends)",
    )
    name: str = Field(pattern=r"^[a-z0-9][a-z0-9_.-]*$", description="profile id, lowercase")
    description: str | None = None
    source: SourceSpec
    canonical_frame: str = Field("base_link", description="the parent frame of every canonical pose")
    frames: list[StaticFrame] = Field(default_factory=list)
    cameras: list[CameraSpec] = Field(default_factory=list)
    language: LanguageSpec
    control: ControlSpec
    fields: list[FieldSpec] = Field(min_length=1)
    tiers: TierThresholds = Field(default_factory=TierThresholds)

    @model_validator(mode="after")
    def _unique(self) -> Contract:
        names = [f.name for f in self.fields]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"duplicate field names: {', '.join(dup)}")
        views = [c.view for c in self.cameras]
        dupv = sorted({v for v in views if views.count(v) > 1})
        if dupv:
            raise ValueError(f"camera view mapped twice: {', '.join(dupv)}")
        fnames = [f.name for f in self.frames]
        if len(set(fnames)) != len(fnames) or self.canonical_frame in fnames:
            raise ValueError("static frame names must be unique and differ from canonical_frame")
        return self

    def field(self, name: str):
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(name)

    def fields_by_role(self, role: Role) -> list:
        return [f for f in self.fields if f.role == role]
