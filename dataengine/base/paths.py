"""Where the project's declarative data lives.

`contracts/` sits at the top of the checkout, beside the packages; an installed copy can point elsewhere
with MMABC_CONTRACTS_DIR.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]  # dataengine/base/paths.py -> the checkout


def cache_root() -> Path:
    """The engine's cache: $DATAENGINE_CACHE_DIR, else $XDG_CACHE_HOME/dataengine or ~/.cache/dataengine.
    Everything in it can be deleted at any time; it only saves work."""
    root = os.environ.get("DATAENGINE_CACHE_DIR")
    if root:
        return Path(root)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "dataengine"


def contracts_dir() -> Path:
    override = os.environ.get("MMABC_CONTRACTS_DIR")
    return Path(override) if override else REPO_ROOT / "contracts"


def canonical_layout_path() -> Path:
    return contracts_dir() / "canonical80.yaml"


def contract_schema_path() -> Path:
    return contracts_dir() / "schema.json"


def corpus_schema_path() -> Path:
    return contracts_dir() / "corpus.schema.json"
