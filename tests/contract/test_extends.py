"""`extends`: a subset's contract as its dataset's contract plus what differs. The merge rules, errors that
point at the file and line to edit (the base's or the subset's), paths rebased onto the subset's folder, a
loop or a missing base refused in one line, and a plan pinned to the merged contract (an edit of the base
is a changed contract)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from dataengine.base.errors import ContractError
from dataengine.base.paths import contracts_dir
from dataengine.contract.loader import check_contract_file, load_contract

BASE = contracts_dir() / "corpus" / "robocoin_split_aloha_v21.yaml"
SUBSET = contracts_dir() / "corpus" / "robocoin_split_aloha_50fps_v21.yaml"


def _here(shared_data: Path) -> str:
    """The base contract for another folder: its URDF by absolute path."""
    return BASE.read_text().replace("../../../shared/data", str(shared_data))


def _write(p: Path, text: str) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def test_the_shipped_50fps_subset_is_its_base_with_only_the_rate_and_files_changed(shared_data):
    base, sub = load_contract(BASE).contract, load_contract(SUBSET).contract
    assert sub.source.control_hz == 50 and base.source.control_hz == 30
    assert sub.name == "robocoin_split_aloha_50fps" and sub.source.files == ["robocoin/Split_aloha_50fps_*"]
    skip = {"name", "description", "extends", "source"}
    assert sub.model_dump(exclude=skip) == base.model_dump(exclude=skip)
    assert sub.source.model_dump(exclude={"files", "control_hz"}) == base.source.model_dump(
        exclude={"files", "control_hz"}
    )
    lc = load_contract(SUBSET)
    doc = yaml.safe_load(lc.text)  # self-contained: what a dataset records as its contract
    assert (
        "extends" not in doc and doc["source"]["control_hz"] == 50 and len(doc["fields"]) == len(base.fields)
    )


def test_fields_merge_by_name_cameras_by_view_and_a_new_kind_replaces_the_item(shared_data, tmp_path):
    _write(tmp_path / "base.yaml", _here(shared_data))
    sub = _write(
        tmp_path / "sub.yaml",
        "extends: base.yaml\nname: sub\n"
        "fields:\n"
        "  - {name: left_grip, closed: 0.0, open: 100.0}\n"  # a platform whose gripper runs 0..100
        "cameras:\n"
        "  - {view: primary, stream: observation.images.cam_high_left}\n"
        "tiers: {min_length_steps: 7}\n",
    )
    c = load_contract(sub).contract
    grip = c.field("left_grip")
    assert (grip.closed, grip.open) == (0.0, 100.0) and grip.stream == "observation.state"  # the rest kept
    assert [cam.stream for cam in c.cameras][0] == "observation.images.cam_high_left" and len(c.cameras) == 3
    assert c.tiers.min_length_steps == 7 and c.source.control_hz == 30
    # a field of another kind under a base field's name replaces it whole (no keys of the old kind left over)
    _write(sub, "extends: base.yaml\nname: sub\nfields:\n"
                "  - {name: left_grip, kind: gripper, role: state, stream: observation.state, path: '',\n"
                "     select: {names: [left_gripper_open]}, unit: '1', closed: 0.0, open: 1.0, target: left.gripper}\n")  # fmt: skip
    assert load_contract(sub).contract.field("left_grip").closed == 0.0


def test_paths_from_a_base_in_another_folder_are_rebased_onto_the_subset(shared_data, tmp_path):
    sub = _write(tmp_path / "mine" / "sub.yaml", f"extends: {BASE}\nname: mine\n")
    c = load_contract(sub).contract
    urdf = (sub.parent / c.source.robot.urdf).resolve()
    assert urdf == (BASE.parent / load_contract(BASE).contract.source.robot.urdf).resolve()
    assert (sub.parent / c.source.files[0]).resolve() == (BASE.parent / "robocoin/Split_aloha_*").resolve()


def test_errors_point_at_the_file_and_line_to_edit(shared_data, tmp_path):
    base = _write(tmp_path / "base.yaml", _here(shared_data))
    sub = _write(tmp_path / "sub.yaml", "extends: base.yaml\nname: sub\nsource:\n  control_hz: -5\n")
    (issue,) = check_contract_file(sub)
    assert (issue.file, issue.line, issue.field) == (str(sub), 4, "source.control_hz"), issue
    # a mistake inherited from the base is the base's to fix, at its line (and both are said at once)
    text = base.read_text().replace("  schema_version: v2.1\n", "  schema_version: v2.1\n  colour: red\n")
    base.write_text(text)
    ours, theirs = check_contract_file(sub)
    line = text.splitlines().index("  colour: red") + 1
    assert ours.file == str(sub) and "greater than 0" in ours.message, ours
    assert (theirs.file, theirs.line) == (str(base), line) and "unknown key 'colour'" in theirs.message, (
        theirs
    )
    assert str(theirs).startswith(f"{base}:{line}: source.colour:"), str(theirs)


def test_a_change_to_a_misspelt_field_names_the_bases_fields(shared_data, tmp_path):
    _write(tmp_path / "base.yaml", _here(shared_data))
    sub = _write(
        tmp_path / "sub.yaml", "extends: base.yaml\nname: sub\nfields:\n  - {name: left_gripp, open: 100.0}\n"
    )
    (issue,) = check_contract_file(sub)
    assert (issue.file, issue.line, issue.field) == (str(sub), 4, "fields"), issue
    assert "no field 'left_gripp' in" in issue.message and "left_grip," in issue.message, issue.message
    assert "a new one needs its `kind`" in issue.message


def test_a_missing_base_or_a_loop_is_refused_in_one_line(tmp_path):
    sub = _write(tmp_path / "sub.yaml", "name: sub\nextends: nowhere.yaml\n")
    (issue,) = check_contract_file(sub)
    assert issue.line == 2 and issue.field == "extends" and "cannot read base contract" in issue.message
    assert str(tmp_path / "nowhere.yaml") in issue.message
    _write(tmp_path / "a.yaml", "extends: b.yaml\nname: a\n")
    _write(tmp_path / "b.yaml", "extends: a.yaml\nname: b\n")
    with pytest.raises(ContractError) as e:
        load_contract(tmp_path / "a.yaml")
    assert "extend each other in a loop" in str(e.value) and "a.yaml" in str(e.value)


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "dataengine.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)  # fmt: skip


@pytest.mark.slow
def test_a_plan_of_a_subset_contract_is_pinned_to_the_merged_contract(shared_data, tmp_path):
    """The dataset records the merged contract; editing the base after the plan is a changed contract for
    pass 2, as editing the subset itself would be."""
    from dataengine.synth.replicas import write_replica

    write_replica(tmp_path / "r", "robocoin_split_aloha_50fps", 1, duration_s=3.0)
    base = _write(tmp_path / "c" / "base.yaml", _here(shared_data))
    sub = _write(
        tmp_path / "c" / "sub.yaml", SUBSET.read_text().replace("robocoin_split_aloha_v21.yaml", "base.yaml")
    )
    r = _cli("plan", sub, tmp_path / "r/source", "-o", tmp_path / "out")
    assert r.returncode == 0, r.stdout + r.stderr
    (row,) = pq.read_table(tmp_path / "out/meta/manifest.parquet").to_pylist()
    assert row["status"] == "retained" and row["retained_stop"] == 150  # 3 s at 50 Hz
    text = base.read_text()
    base.write_text(text.replace("  control_hz: 30\n", "  control_hz: 30\n  time_unit: ms\n"))
    r = _cli("write", tmp_path / "out")
    assert r.returncode != 0 and "the contract changed since the plan was made" in r.stdout + r.stderr
    base.write_text(text)
    r = _cli("write", tmp_path / "out")
    assert r.returncode == 0, r.stdout + r.stderr
    recorded = yaml.safe_load((tmp_path / "out/meta/contract.yaml").read_text())
    assert "extends" not in recorded and recorded["source"]["control_hz"] == 50
    json.loads((tmp_path / "out/meta/info.json").read_text())  # a complete dataset
    shutil.rmtree(tmp_path / "r")
