"""The optional parts of the package and the extra that installs each: the core (contracts, adapters,
engine, validator) converts and validates on its own; a command that needs more says, in one line,
which extra to install instead of failing with a traceback."""

from __future__ import annotations

import importlib.util

from dataengine.base.errors import EngineError

DIST = "mmabc-dataengine"

# top-level module -> the extra that installs it (pyproject.toml's [project.optional-dependencies])
EXTRA_OF = {
    "torch": "loader",
    "rerun": "view",
    "matplotlib": "report",
    "ray": "cluster",
    "transformers": "model",
    "safetensors": "model",
    "google": "protobuf",  # google.protobuf: protobuf MCAP channels; [rlds] installs it too
    "google_crc32c": "rlds",
    "lance": "lance",  # Lance tables (Hy-Embodied)
}


def install_hint(extra: str) -> str:
    return f"pip install '{DIST}[{extra}]'"


def missing_extra_message(e: ImportError, what: str = "this command") -> str | None:
    """One line naming the extra for an ImportError of an optional module; None for any other."""
    name = (getattr(e, "name", None) or "").split(".")[0]
    extra = EXTRA_OF.get(name)
    if extra is None:
        return None
    return f"{what} needs {name}, from the [{extra}] extra: {install_hint(extra)}"


def require(module: str, what: str, extra: str | None = None) -> None:
    """Refuse now, in one line, when `module` (an optional dependency) is not installed; `extra` names the
    extra to install when it is not the module's own (a format that needs more than that module)."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        top = module.split(".")[0]
        extra = extra or EXTRA_OF.get(top, "all")
        raise EngineError(f"{what} needs {module}, from the [{extra}] extra: {install_hint(extra)}")
