"""Check codes, failures and the report (rich table, JSON, JUnit XML)."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from xml.etree import ElementTree as ET

# Stable check codes: CI jobs and the mutation suite refer to them. Order is the report's order.
CHECKS: dict[str, str] = {
    "meta.files": "required metadata files exist and parse",
    "dataset.empty": "the dataset holds at least one episode (an empty one passes only with --allow-empty)",
    "schema.info": "info.json declares the canonical features (80-D state/action, masks, time, videos)",
    "schema.parquet": "every data file reads and its columns match the declared features",
    "schema.counts": "total_frames, total_episodes, total_tasks, episode lengths, row ranges, rows per data file",
    "schema.index": "index continuity, frame_index, episode_index and task_index per row",
    "values.finite": "every unmasked entry is finite",
    "values.masked_zero": "every masked entry is exactly 0",
    "values.duplicate_episode": "no episode's state and action are an exact copy of another episode's",
    "values.state_frozen": "the moving part of the state is not bitwise identical for longer than the contract's "
    "frozen_max_s (2 s) mid-episode while the action changes: a stale stream (any LeRobot dataset: nor for its "
    "whole episode)",
    "values.constant": "any LeRobot dataset: no state or action channel constant over a whole episode (a warning)",
    "values.spike": "no one-frame spike in a joint or position slot (out and straight back, beyond its typical "
    "step or resolution, its spread and an absolute floor: the contract's spike thresholds)",
    "values.action_frozen": "no action slot constant for the whole episode while its state slot moves beyond "
    "its stillness threshold (an idle joint's constant command is none)",
    "values.action_lag": "joint targets lead or meet the state, never trail it by 3+ frames",
    "values.action_scale": "joint targets span about what their joints move (not 57x more or less: another "
    "unit than the state's)",
    "values.action_swap": "each joint target tracks its own joint's state, not another joint's",
    "time.timestamp": "timestamp == frame_index / fps (within 1e-6 s beyond float32 rounding)",
    "time.sync": "any LeRobot dataset: consecutive timestamps 1/fps apart within LeRobot's tolerance_s (1e-4 s)",
    "time.source_monotonic": "source_timestamp_ns strictly increases",
    "time.gap": "no source time step above the contract's gap factor x nominal",
    "video.open": "every referenced video file opens with one video stream",
    "video.frames": "decoded frame count per episode and view equals its rows; a file holds its episodes' frames",
    "video.pts": "frame k is presented at from_timestamp + k / fps",
    "video.span": "episodes tile their (packed) video file in order: from 0, each from = the last to, to - from = length / fps",
    "video.seek": "each episode starts on a keyframe; seeking to random frames decodes the sequential picture",
    "video.resolution": "frames decode at the declared height and width",
    "video.codec": "every video file holds the codec meta/info.json states (the file's, as PyAV reads it)",
    "video.encoder": "info.json's video facts are the file's: pix_fmt, a keyframe at least every video.g frames for "
    "our encodes, and no encoder settings stated for a stream copy",
    "video.black": "no black or near-empty frame (luma at most 20, or flat)",
    "video.frozen": "no camera frozen (consecutive frames alike) for 30+ frames while the state moves",
    "video.content": "synthetic sources: the frame's code blocks and tint match its view and order",
    "rot.orthonormal": "6-D slots: unit columns, orthogonal, det = 1",
    "rot.roundtrip": "6-D -> matrix -> 6-D reproduces the stored values",
    "rot.continuity": "no rotation jump above 90 deg between consecutive frames (a reflection shows here)",
    "contract.slots": "every unmasked slot is one the contract maps",
    "contract.mask_profile": "row masks equal the profile masks in canonical.json, less the slots the manifest "
    "masks for that episode",
    "contract.control_mode": "the action mask supervises only what the control mode declares",
    "contract.joint_limits": "joint slots within the URDF limits (when the dataset carries a URDF)",
    "contract.gripper_range": "gripper slots within [0, 1]",
    "stats.match": "meta/stats.json and every episode's stats/ columns in meta/episodes equal statistics recomputed from the parquet",
    "manifest.episodes": "retained manifest rows and episodes on disk match one to one",
    "manifest.sha256": "the sha256 the manifest records for every output file verifies (each file hashed once)",
}

MAX_LISTED = 20  # failures per check kept in full; the rest are counted


def ranges(ks: list[int]) -> str:
    """[0, 1, 2, 5] -> '0..2, 5': episodes named in one finding, however many."""
    out, ks = [], sorted(ks)
    i = 0
    while i < len(ks):
        j = i
        while j + 1 < len(ks) and ks[j + 1] == ks[j] + 1:
            j += 1
        out.append(f"{ks[i]}" if i == j else f"{ks[i]}..{ks[j]}")
        i = j + 1
    return ", ".join(out)


@dataclass
class Failure:
    check: str
    dataset: str
    episode: int | None
    where: str  # "frame 12", a file, a field
    expected: str
    actual: str
    message: str = ""

    def line(self) -> str:
        ep = f"episode {self.episode}: " if self.episode is not None else ""
        return (
            f"{self.check}: {self.dataset}: {ep}{self.where}: expected {self.expected}, got {self.actual}"
            + (f" ({self.message})" if self.message else "")
        )


@dataclass
class Tally:
    checked: int = 0
    failed: int = 0
    skipped: str = ""  # why a check did not run (e.g. "no URDF in the dataset")
    warned: int = 0  # findings worth a look that fail only under --strict


@dataclass
class Report:
    datasets: list[str] = field(default_factory=list)
    tallies: dict[str, Tally] = field(default_factory=lambda: {c: Tally() for c in CHECKS})
    failures: list[Failure] = field(default_factory=list)
    dropped: dict[str, int] = field(default_factory=dict)  # failures beyond MAX_LISTED per check
    episodes_checked: int = 0
    sampled: bool = False
    digests: dict[int, str] = field(default_factory=dict)  # episode -> sha256 of its state and action bytes
    partial: dict | None = None  # a shard's mergeable state (--shard I/N), written into its JSON report
    warnings: list[Failure] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # what the reader should know: the mode, a tolerance
    what: dict[str, str] = field(
        default_factory=dict
    )  # a check's meaning where it differs (any LeRobot dataset)

    def describe(self, check: str) -> str:
        return self.what.get(check, CHECKS[check])

    def ran(self, check: str, n: int = 1) -> None:
        self.tallies[check].checked += n

    def skip(self, check: str, why: str) -> None:
        if not self.tallies[check].skipped:
            self.tallies[check].skipped = why

    def fail(self, f: Failure) -> None:
        self.tallies[f.check].failed += 1
        self._keep(f)

    def warn(self, f: Failure) -> None:
        self.tallies[f.check].warned += 1
        if sum(1 for x in self.warnings if x.check == f.check) < MAX_LISTED:
            self.warnings.append(f)

    def harden(self) -> None:
        """--strict: every warning becomes a failure."""
        for t in self.tallies.values():
            t.failed, t.warned = t.failed + t.warned, 0
        for f in self.warnings:
            self._keep(f)
        self.warnings = []

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)

    def _keep(self, f: Failure) -> None:
        if sum(1 for x in self.failures if x.check == f.check) < MAX_LISTED:
            self.failures.append(f)
        else:
            self.dropped[f.check] = self.dropped.get(f.check, 0) + 1

    def merge(self, other: Report) -> None:
        for c, t in other.tallies.items():
            mine = self.tallies[c]
            mine.checked += t.checked
            mine.failed += t.failed
            mine.warned += t.warned
            mine.skipped = mine.skipped or t.skipped
        for f in other.failures:
            self._keep(f)
        for f in other.warnings:
            if sum(1 for x in self.warnings if x.check == f.check) < MAX_LISTED:
                self.warnings.append(f)
        for text in other.notes:
            self.note(text)
        self.what.update(other.what)
        for c, n in other.dropped.items():
            self.dropped[c] = self.dropped.get(c, 0) + n
        self.episodes_checked += other.episodes_checked
        self.digests.update(other.digests)

    @property
    def ok(self) -> bool:
        return all(t.failed == 0 for t in self.tallies.values())

    def failed_checks(self) -> list[str]:
        return [c for c, t in self.tallies.items() if t.failed]

    def to_dict(self) -> dict:
        return {
            "ok": self.ok,
            "datasets": self.datasets,
            "episodes_checked": self.episodes_checked,
            "sampled": self.sampled,
            "checks": {
                c: {"description": self.describe(c), **asdict(t), "status": _status(t)}
                for c, t in self.tallies.items()
            },
            "failures": [asdict(f) for f in self.failures],
            "failures_not_listed": self.dropped,
            "warnings": [asdict(f) for f in self.warnings],
            "notes": self.notes,
            **({"partial": self.partial} if self.partial is not None else {}),
        }

    @classmethod
    def from_dict(cls, d: dict) -> Report:
        """A report read back from its JSON (to merge shards)."""
        rep = cls(datasets=list(d.get("datasets", [])), sampled=bool(d.get("sampled")))
        rep.episodes_checked = int(d.get("episodes_checked", 0))
        for c, t in d.get("checks", {}).items():
            if c in rep.tallies:
                rep.tallies[c] = Tally(
                    int(t["checked"]), int(t["failed"]), t.get("skipped") or "", int(t.get("warned", 0))
                )
        rep.failures = [Failure(**f) for f in d.get("failures", [])]
        rep.warnings = [Failure(**f) for f in d.get("warnings", [])]
        rep.notes = list(d.get("notes", []))
        rep.what = {
            c: t["description"]
            for c, t in d.get("checks", {}).items()
            if t.get("description") != CHECKS.get(c)
        }
        rep.dropped = dict(d.get("failures_not_listed", {}))
        return rep

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1) + "\n"

    def to_junit(self) -> str:
        suite = ET.Element(
            "testsuite",
            name="dataengine-validate",
            tests=str(len(CHECKS)),
            failures=str(len(self.failed_checks())),
            skipped=str(sum(1 for t in self.tallies.values() if _status(t) == "skipped")),
        )
        for c, t in self.tallies.items():
            case = ET.SubElement(suite, "testcase", classname="dataengine-validate", name=c)
            if t.failed:
                lines = [f.line() for f in self.failures if f.check == c]
                more = self.dropped.get(c, 0)
                if more:
                    lines.append(f"... and {more} more")
                el = ET.SubElement(
                    case, "failure", message=f"{t.failed} of {t.checked} failed: {self.describe(c)}"
                )
                el.text = "\n".join(lines)
            elif _status(t) == "skipped":
                ET.SubElement(case, "skipped", message=t.skipped or "nothing to check")
            elif t.warned:
                out = ET.SubElement(case, "system-out")
                out.text = "\n".join(f"warning: {f.line()}" for f in self.warnings if f.check == c)
        ET.indent(suite)
        return ET.tostring(suite, encoding="unicode", xml_declaration=True) + "\n"


def _status(t: Tally) -> str:
    if t.failed:
        return "failed"
    if t.checked == 0:
        return "skipped"
    if t.warned:
        return "warning"
    return "passed"
