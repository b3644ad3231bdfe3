"""The core works without the extras, and a command that needs one names it in one line: checked here in
seconds by hiding the optional modules from a subprocess (tests/project/test_install.py does it for real, in
fresh venvs), and against pyproject.toml's extras."""

import tomllib
from pathlib import Path

import pytest
from hidden_extras import run_hidden

from dataengine.base.errors import EngineError
from dataengine.base.extras import EXTRA_OF, missing_extra_message, require

REPO = Path(__file__).resolve().parents[2]
DIST_OF = {  # module -> the distribution that installs it
    "torch": "torch",
    "rerun": "rerun-sdk",
    "matplotlib": "matplotlib",
    "ray": "ray",
    "transformers": "transformers",
    "safetensors": "safetensors",
    "google": "protobuf",
    "google_crc32c": "google-crc32c",
    "lance": "pylance",
}


def test_every_optional_module_names_an_extra_that_installs_it():
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for module, extra in EXTRA_OF.items():
        names = [r.split(">")[0].split("<")[0].split("=")[0].split("[")[0].strip() for r in extras[extra]]
        assert DIST_OF[module] in names, (module, extra, extras[extra])
    core = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    assert not any(r.startswith(tuple(DIST_OF.values())) for r in core), core  # none of them is core
    assert set(extras["all"][0].split("[")[1].rstrip("]").split(",")) == set(extras) - {"all", "dev"}


def test_require_and_the_import_error_message_name_the_extra():
    with pytest.raises(EngineError, match=r"dataengine view needs no_such_mod_x, from the \[all\] extra"):
        require("no_such_mod_x", "dataengine view")
    msg = missing_extra_message(ModuleNotFoundError("No module named 'rerun'", name="rerun.blueprint"))
    assert msg == "this command needs rerun, from the [view] extra: pip install 'mmabc-dataengine[view]'"
    assert missing_extra_message(ModuleNotFoundError("x", name="yaml")) is None  # a core module: a real bug


@pytest.mark.slow
def test_the_core_converts_and_validates_with_every_extra_hidden(tmp_path):
    r = run_hidden(
        tmp_path, "synth", tmp_path / "src", "--format", "ros2-mcap", "--episodes", "2", "--duration", "4"
    )
    assert r.returncode == 0, r.stderr[-2000:]
    r = run_hidden(
        tmp_path, "convert", tmp_path / "src" / "contract.yaml", "-o", tmp_path / "ds", "--workers", "1"
    )
    assert r.returncode == 0, r.stderr[-2000:]
    r = run_hidden(tmp_path, tmp_path / "ds", module="validator.cli")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]


@pytest.mark.parametrize(
    "argv, extra",
    [
        (["view", "DS", "--episode", "0", "--save", "v.rrd"], "view"),
        (["report", "DS", "-o", "report"], "report"),
        (["sample", "DS", "--save", "s.png"], "loader"),
        (["plan", "SRC/contract.yaml", "-o", "out", "--executor", "ray"], "cluster"),
        (["plan", str(REPO / "contracts/corpus/hy_embodied_lance.yaml"), "SRC", "-o", "out"], "lance"),
        (["audit", "SRC/table_000"], "lance"),  # a Lance table, told by its layout
    ],
)
def test_a_command_whose_extra_is_missing_says_which_in_one_line(tmp_path, argv, extra):
    (tmp_path / "DS").mkdir()
    (tmp_path / "SRC").mkdir()
    (tmp_path / "SRC" / "contract.yaml").write_text("contract_version: 1\n")
    (tmp_path / "SRC/table_000/_versions").mkdir(parents=True)
    (tmp_path / "SRC/table_000/data").mkdir()
    (tmp_path / "SRC/table_000/data/0.lance").write_bytes(b"")
    r = run_hidden(tmp_path, *argv)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr[-2000:]
    assert f"from the [{extra}] extra: pip install 'mmabc-dataengine[{extra}]'" in lines[0], lines
    assert not (tmp_path / "out").exists()  # refused before anything is written


def test_mmabc_without_torch_names_the_model_extra(tmp_path):
    r = run_hidden(tmp_path, "train", "--mixture", tmp_path, "--steps", "1", module="model.cli")
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "mmabc-dataengine[model]" in lines[0], r.stderr[-2000:]
