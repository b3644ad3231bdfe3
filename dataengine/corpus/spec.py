"""The corpus file: many profiles (a contract and its sources each), the mixture, packing and executor,
one output root. A strict pydantic model like contracts, with its JSON Schema in contracts/
(`dataengine corpus schema`)."""

from __future__ import annotations

import glob
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from dataengine.base.errors import ContractError, Issue

SCHEMA_ID = "https://mmabc.dev/schemas/corpus-v1.json"
_GLOB = re.compile(r"[*?[]")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ProfileSpec(_Strict):
    contract: str = Field(description="frame contract, relative to the corpus file")
    sources: list[str] | None = Field(
        None,
        description="source files or globs, relative to the corpus file (default: the contract's `source.files`)",
    )


class MixtureSpec(_Strict):
    alpha: float = Field(0.4, gt=0, le=1, description="p~ = hours ** alpha")
    cap: float = Field(0.2, gt=0, le=1, description="CapNorm: no profile above this probability")


class PackingSpec(_Strict):
    data_file_mb: float = Field(
        100.0, ge=0, description="data files of at most this size (0: one per episode)"
    )
    video_file_mb: float = Field(500.0, ge=0, description="video files of at most this size per view")


class VideoSpec(_Strict):
    preset: int = Field(
        10,
        ge=0,
        le=13,
        description="SVT-AV1 preset of every profile's AV1 encodes (10: the format's; 4.x runs 12 and 13 as "
        "11, and the metadata records what ran); copied views are not encoded",
    )


class ExecutorSpec(_Strict):
    kind: Literal["local", "ray"] = "local"
    workers: int | None = Field(None, ge=1, description="workers (local) or tasks in flight (a Ray cluster)")
    ray_address: str | None = Field(None, description="an existing Ray cluster (else RAY_ADDRESS)")
    profiles_at_once: int = Field(
        4,
        ge=1,
        description="profiles built at the same time, on one shared executor (1: one after another)",
    )


class CorpusSpec(_Strict):
    name: str = Field(min_length=1)
    output: str = Field(description="output root, relative to the corpus file; each profile in OUTPUT/NAME")
    profiles: list[ProfileSpec] = Field(min_length=1)
    mixture: MixtureSpec = MixtureSpec()
    packing: PackingSpec = PackingSpec()
    video: VideoSpec = VideoSpec()
    executor: ExecutorSpec = ExecutorSpec()


@dataclass(frozen=True)
class LoadedCorpus:
    path: Path
    spec: CorpusSpec

    @property
    def base_dir(self) -> Path:
        return self.path.resolve().parent

    @property
    def output(self) -> Path:
        return (self.base_dir / self.spec.output).resolve()

    def contract_path(self, p: ProfileSpec) -> Path:
        return (self.base_dir / p.contract).resolve()

    def sources(self, p: ProfileSpec) -> list[Path] | None:
        """The profile's sources, globs expanded in sorted order (AgiBot World 2026's shards); a glob that
        matches nothing stays as written, so it is reported as a missing source."""
        if not p.sources:
            return None
        out: list[Path] = []
        for s in p.sources:
            full = self.base_dir / s
            hits = sorted(Path(h).resolve() for h in glob.glob(str(full))) if _GLOB.search(s) else []
            out.extend(h for h in hits or [full.resolve()] if h not in out)
        return out


def load_corpus(path: str | Path) -> LoadedCorpus:
    from dataengine.contract.loader import validate_yaml_model

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ContractError([Issue(str(p), None, "", f"cannot read the corpus file: {e.strerror}")]) from None
    spec = validate_yaml_model(text, str(p), CorpusSpec)
    lc = LoadedCorpus(p, spec)
    issues = []
    for i, prof in enumerate(spec.profiles):
        if not lc.contract_path(prof).is_file():
            issues.append(
                Issue(str(p), None, f"profiles[{i}].contract", f"no such file: {lc.contract_path(prof)}")
            )
        for s in lc.sources(prof) or []:
            if not s.exists():
                issues.append(Issue(str(p), None, f"profiles[{i}].sources", f"no such source: {s}"))
    if issues:
        raise ContractError(issues)
    return lc


def corpus_schema_text() -> str:
    schema = CorpusSpec.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = SCHEMA_ID
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"
