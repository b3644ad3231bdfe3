"""What lets pass 2 resume after a crash or kill -9 and end byte-identical to an uninterrupted run.

- A **done record** per staged episode (`staging/done/<uid>.json`), written after its staged files: which
  files, their sha256 and size, and the placement that decided their content. A rerun reuses a staged
  episode only when its record matches the plan and every file verifies.
- A **pack record** per packed file (`staging/packed/...json`): the staged parts it was made of and its
  sha256, so a rerun after a kill during packing skips the files already packed.
- The **final record** (`meta/final.json`), written after every packed file and all metadata: the plan's
  fingerprint and every file's sha256. Staging is removed only after it exists, so a finished dataset
  resumes from it alone (a rerun verifies the files and rebuilds only a damaged one).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

from dataengine.base.atomic import sha256_file, write_text
from dataengine.dataset import format as fmt


@dataclass(frozen=True, slots=True)
class StagedPart:
    key: str  # "data" or a video key
    rel: str  # path relative to the dataset root
    sha256: str
    size: int
    # a video: whether the file holds the source's packets (a stream copy) or our AV1 encode, and the source
    # codec when a copy was possible (also when this view had to be encoded: what decides that is in writer)
    copied: bool | None = None
    copyable: str | None = None
    preset: str | None = (
        None  # our encode's SVT-AV1 preset (None: a copy, or staged before presets were options)
    )
    content: str | None = None  # the key of what decided these bytes (passes.reuse), None: not reusable


@dataclass(frozen=True, slots=True)
class DoneRecord:
    uid: str
    placement: tuple  # (episode_index, from_index, task_index, retained, contract_sha256)
    parts: tuple[StagedPart, ...]

    @staticmethod
    def key_of(p) -> tuple:
        return (p.episode_index, p.from_index, p.task_index, list(p.retained), p.contract_sha256)

    @classmethod
    def of(cls, placement, parts) -> DoneRecord:
        return cls(placement.uid, cls.key_of(placement), tuple(parts))

    def part(self, key: str) -> StagedPart | None:
        return next((p for p in self.parts if p.key == key), None)

    def to_json(self) -> str:
        return json.dumps(
            {"uid": self.uid, "placement": list(self.placement), "parts": [asdict(p) for p in self.parts]},
            indent=1,
        )

    @classmethod
    def from_json(cls, text: str) -> DoneRecord:
        d = json.loads(text)
        return cls(d["uid"], tuple(d["placement"]), tuple(StagedPart(**p) for p in d["parts"]))


def staged_dir(uid: str) -> str:
    return f"{fmt.STAGING}/episodes/{uid}"


def _done_path(out: Path, uid: str) -> Path:
    return out / fmt.STAGING / "done" / f"{uid}.json"


def write_done(out: Path, record: DoneRecord) -> None:
    write_text(_done_path(out, record.uid), record.to_json())


def verified_done(out: Path, placement) -> DoneRecord | None:
    """The episode's done record when it matches this placement and every staged file is intact."""
    try:
        rec = DoneRecord.from_json(_done_path(out, placement.uid).read_text())
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if list(rec.placement) != list(DoneRecord.key_of(placement)):
        return None
    if any(p.key != "data" and p.copied is None for p in rec.parts):  # staged before copies were recorded
        return None
    for part in rec.parts:
        f = out / part.rel
        if not f.is_file() or f.stat().st_size != part.size or sha256_file(f) != part.sha256:
            return None
    return rec


# --- packed files -----------------------------------------------------------------------------------------


def _pack_record_path(out: Path, rel: str) -> Path:
    return out / fmt.STAGING / "packed" / (rel.replace("/", "__") + ".json")


def write_pack_record(out: Path, rel: str, members: list, sha256: str) -> None:
    write_text(_pack_record_path(out, rel), json.dumps({"members": members, "sha256": sha256}))


def verified_pack(out: Path, rel: str, members: list) -> str | None:
    """The packed file's sha256 when it was packed from exactly these members and is intact."""
    try:
        rec = json.loads(_pack_record_path(out, rel).read_text())
    except (OSError, ValueError):
        return None
    f = out / rel
    if rec.get("members") != members or not f.is_file() or sha256_file(f) != rec.get("sha256"):
        return None
    return rec["sha256"]


# --- the finished dataset ---------------------------------------------------------------------------------


def fingerprint(placements, data_mb: float, video_mb: float, preset: str = fmt.VIDEO["preset"]) -> str:
    """Everything that decides the written files: each episode's placement, the contract, the file sizes and
    the encoder's preset (left out at the default, so that a dataset written before it was an option keeps
    its fingerprint)."""
    sizes = [data_mb, video_mb] + ([] if str(preset) == fmt.VIDEO["preset"] else [str(preset)])
    h = hashlib.sha256(json.dumps(sizes).encode())
    for p in placements:
        h.update(json.dumps([p.uid, *DoneRecord.key_of(p)]).encode())
    return h.hexdigest()


def read_final(out: Path) -> dict | None:
    try:
        return json.loads((out / fmt.FINAL).read_text())
    except (OSError, ValueError):
        return None


def write_final(
    out: Path, fingerprint_: str, files: dict[str, str], meta: dict[str, str], sizes, copied=(), preset=None
) -> None:
    """`copied`: the video files holding a source's packets, not our encode. Kept here because a rebuild of a
    finished dataset writes info.json again when the staging that said so is long gone. `preset`: the
    encoder's, where it is not the default (a later `write` keeps it)."""
    doc = {"fingerprint": fingerprint_, "files": files, "meta": meta, "sizes": list(sizes)}
    if copied:  # only then, so that a dataset without copies keeps its bytes
        doc["copied"] = sorted(copied)
    if preset is not None and str(preset) != fmt.VIDEO["preset"]:
        doc["preset"] = str(preset)
    write_text(out / fmt.FINAL, json.dumps(doc, indent=0, sort_keys=True) + "\n")


def meta_hashes(out: Path) -> dict[str, str]:
    """sha256 of the metadata a finished dataset keeps (the manifest aside: planning again rewrites it)."""
    rels = [
        fmt.INFO,
        fmt.STATS,
        fmt.TASKS,
        fmt.CANONICAL,
        fmt.CONTRACT,
        fmt.CONTRACT_SHA,
        fmt.NORMALIZATION,
        fmt.REUSE,
    ]
    rels += sorted(p.relative_to(out).as_posix() for p in (out / "meta" / "episodes").rglob("*.parquet"))
    if (out / fmt.ROBOT_URDF).is_file():
        rels.append(fmt.ROBOT_URDF)
    return {rel: sha256_file(out / rel) for rel in rels if (out / rel).is_file()}


def damaged_files(out: Path, files: dict[str, str]) -> set[str]:
    return {rel for rel, sha in files.items() if not (out / rel).is_file() or sha256_file(out / rel) != sha}


def remove_staging(out: Path) -> None:
    shutil.rmtree(out / fmt.STAGING, ignore_errors=True)


def remove_orphans(out: Path, owned: set[str]) -> None:
    """Files under data/ and videos/ that the finished dataset does not list: the parts of an episode that
    turned unreadable, or files of an earlier packing. Only there, which the writer alone fills; empty
    directories go too."""
    for top in ("data", "videos"):
        root = out / top
        if not root.is_dir():
            continue
        for f in sorted(root.rglob("*")):
            if f.is_file() and f.relative_to(out).as_posix() not in owned:
                f.unlink()
        for d in sorted((d for d in root.rglob("*") if d.is_dir()), reverse=True):
            if not any(d.iterdir()):
                d.rmdir()
