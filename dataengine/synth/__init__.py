"""Synthetic sources with ground truth (`dataengine synth`).

Writes `OUT/source/` (the recorded files), `OUT/contract.yaml` (the contract describing them),
`OUT/robot.urdf` and `OUT/truth.json` (the exact canonical values the engine should recover, and every
planted defect with its frame range). Output is byte-identical for a given seed and configuration, and it
appears atomically: everything is written to a temporary sibling directory that is renamed at the end.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from dataengine.base.errors import EngineError
from dataengine.contract.thresholds import TierThresholds
from dataengine.core.layout import canonical_layout
from dataengine.synth import episode as E
from dataengine.synth import robot, writers
from dataengine.synth.contracts import ROS_FORMATS, contract_yaml

FORMATS = ("ros2-mcap", "ros2-sqlite3", "ros1", "hdf5", "lerobot")
TOLERANCE = {"ros2-mcap": 1e-9, "ros2-sqlite3": 1e-9, "ros1": 1e-9, "hdf5": 1e-9, "lerobot": 1e-5}


@dataclass(frozen=True)
class SynthConfig:
    fmt: str = "ros2-mcap"
    episodes: int = 3
    seed: int = 0
    defects: bool = False
    duration_s: float = 10.0
    width: int = 160
    height: int = 120

    def check(self) -> None:
        if self.fmt not in FORMATS:
            raise EngineError(f"synth: unknown --format {self.fmt!r}; choose one of {', '.join(FORMATS)}")
        if self.defects and self.episodes < 4:
            raise EngineError(
                "synth: --defects needs --episodes >= 4 (three episode-level defects plus "
                "at least one episode carrying the frame-level ones)"
            )
        if self.defects and self.duration_s < 10.0:
            raise EngineError("synth: --defects needs --duration >= 10 s to fit every planted defect")
        if self.width % 16 or self.height % 8:
            raise EngineError(
                "synth: --width must be a multiple of 16 and --height of 8 (code blocks, yuv420p)"
            )


def plan_defects(cfg: SynthConfig) -> tuple[dict[int, list[str]], dict[int, set[str]]]:
    """Which episode carries which defect: the last three carry one episode-level defect each, the
    frame-level ones are dealt round-robin over the others."""
    frame: dict[int, list[str]] = {i: [] for i in range(cfg.episodes)}
    whole: dict[int, set[str]] = {i: set() for i in range(cfg.episodes)}
    if cfg.defects:
        n_plain = cfg.episodes - len(E.EPISODE_DEFECTS)
        for k, kind in enumerate(E.EPISODE_DEFECTS):
            whole[n_plain + k].add(kind)
        for k, kind in enumerate(E.FRAME_DEFECTS):
            frame[k % n_plain].append(kind)
    return frame, whole


def _nan_to_none(a: np.ndarray) -> list:
    return [[None if not np.isfinite(v) else float(v) for v in row] for row in a]


def _truncate(path: Path, fraction: float = 0.5) -> None:
    size = path.stat().st_size
    with open(path, "r+b") as f:
        f.truncate(int(size * fraction))


def _episode_source(
    cfg: SynthConfig, ep: E.Episode, src: Path, lerobot_state: dict
) -> tuple[list[Path], Path]:
    """Write one episode; returns (files written, the file a truncation defect cuts)."""
    name = f"episode_{ep.index:03d}"
    if cfg.fmt in ROS_FORMATS:
        target = src / (name + ".bag" if cfg.fmt == "ros1" else name)
        files = writers.write_ros(ep, target, cfg.fmt, cfg.width, cfg.height)
        storage = [f for f in files if f.suffix in (".bag", ".mcap", ".db3")]
        return files, storage[0]
    if cfg.fmt == "hdf5":
        files = writers.write_hdf5(ep, src / f"{name}.hdf5", cfg.width, cfg.height)
        return files, files[0]
    files, row = writers.write_lerobot_episode(ep, src, lerobot_state["tasks"], cfg.width, cfg.height)
    lerobot_state["rows"].append(row)
    return files, files[0]


def write_synthetic(
    out_dir: str | Path, cfg: SynthConfig, force: bool = False, progress: bool = False
) -> dict:
    cfg.check()
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise EngineError(f"synth: {out} exists and is not empty (pass --force to replace it)")
    layout = canonical_layout()
    tmp = out.parent / f".{out.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    src = tmp / "source"
    src.mkdir(parents=True)
    frame_defects, whole_defects = plan_defects(cfg)
    grid_only = cfg.fmt in ("hdf5", "lerobot")
    lerobot_state: dict = {"tasks": {}, "rows": []}
    truth_eps, all_defects, cut = [], [], []
    try:
        bar = _progress(progress, cfg)
        with bar as p:
            task = p.add_task(f"synth {cfg.fmt}", total=cfg.episodes) if p else None
            for i in range(cfg.episodes):
                ep = E.build_episode(
                    i, cfg.seed, cfg.duration_s, layout, frame_defects[i], whole_defects[i], grid_only
                )
                files, storage = _episode_source(cfg, ep, src, lerobot_state)
                if "truncated_file" in ep.episode_defects:
                    cut.append(storage)
                    for d in ep.defects:
                        if d["kind"] == "truncated_file":
                            d["stream"] = storage.relative_to(tmp).as_posix()
                all_defects.extend(ep.defects)
                truth_eps.append(_episode_truth(ep, files, tmp))
                if p:
                    p.advance(task)
        if cfg.fmt == "lerobot":
            writers.fix_lerobot_global_index(src, lerobot_state["rows"])
            writers.write_lerobot_meta(
                src, lerobot_state["rows"], lerobot_state["tasks"], cfg.width, cfg.height
            )
        for f in cut:  # after the global index rewrite, which must read every parquet
            _truncate(f)
        (tmp / "robot.urdf").write_text(robot.urdf_text())
        (tmp / "contract.yaml").write_text(contract_yaml(cfg.fmt, cfg.seed))
        state_mask, action_mask = E.masks(layout)
        truth = {
            "generator": "dataengine synth",
            "config": asdict(cfg),
            "format": cfg.fmt,
            "seed": cfg.seed,
            "control_hz": E.CONTROL_HZ,
            "layout_dims": layout.dims,
            "rates_hz": {
                "joint_states": E.CONTROL_HZ if grid_only else E.JOINT_HZ,
                "odom_cmd_vel": E.CONTROL_HZ if grid_only else E.BASE_HZ,
                "cameras": E.CONTROL_HZ if grid_only else E.CAMERA_HZ,
            },
            "tolerance": TOLERANCE[cfg.fmt],
            "state_mask": state_mask.tolist(),
            "action_mask": action_mask.tolist(),
            "notes": {
                "state/action": "canonical 80-D on the control grid; null where the engine must report the frame "
                "invalid (NaN burst, timestamp jump, gap)",
                "base_pose": "relative to the episode's first grid frame; re-base on the first retained frame",
                "action": "action[t] acts on the step t -> t+1: joint targets = state joints at t+1",
                "camera_frame": "index drawn in the pixels of the camera frame that is current at each step "
                "(-1: none within the staleness limit)",
            },
            "defects": all_defects,
            "episodes": truth_eps,
        }
        (tmp / "truth.json").write_text(json.dumps(truth, separators=(",", ":")) + "\n")
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    total = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    return {"episodes": cfg.episodes, "bytes": total, "defects": all_defects, "out": str(out)}


def _episode_truth(ep: E.Episode, files: list[Path], root: Path) -> dict:
    return {
        "index": ep.index,
        "files": [f.relative_to(root).as_posix() for f in files],
        "language": ep.language,
        "num_frames": len(ep.grid_ns),
        "timestamps_ns": ep.grid_ns.tolist(),
        "valid": ep.valid.tolist(),
        "state": _nan_to_none(ep.truth_state),
        "action": _nan_to_none(ep.truth_action),
        "camera_frame": {v: a.tolist() for v, a in ep.camera_frame.items()},
        "defects": [d["kind"] for d in ep.defects],
        "expected": E.expected_decision(ep, TierThresholds().min_length_steps),
    }


class _NoProgress:
    def __enter__(self):
        return None

    def __exit__(self, *a):
        return False


def _progress(enabled: bool, cfg: SynthConfig):
    if not enabled:
        return _NoProgress()
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        transient=True,
    )


def tree_digest(root: str | Path) -> str:
    """sha256 over every file's relative path and bytes: equal digests mean byte-identical trees."""
    h = hashlib.sha256()
    root = Path(root)
    for f in sorted(p for p in root.rglob("*") if p.is_file()):
        h.update(f.relative_to(root).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


__all__ = ["FORMATS", "SynthConfig", "plan_defects", "tree_digest", "write_synthetic"]
