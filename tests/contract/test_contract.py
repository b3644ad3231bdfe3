"""Contract model, YAML line numbers, semantic checks and the `contract check` CLI."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dataengine.base.paths import contract_schema_path, contracts_dir
from dataengine.contract import check_contract_file, load_contract
from dataengine.contract.schema import contract_schema_text
from dataengine.synth import FORMATS
from dataengine.synth.contracts import contract_yaml
from dataengine.synth.robot import urdf_text

PANDA = contracts_dir() / "panda_robomimic_lift.yaml"
LINE = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<field>\S+): (?P<msg>.+)$")


def _line_of(text: str, needle: str, occurrence: int = 1) -> int:
    idx = -1
    for _ in range(occurrence):
        idx = text.index(needle, idx + 1)
    return text[:idx].count("\n") + 1


def _write(tmp_path: Path, text: str, name="c.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _synth_contract(tmp_path: Path, fmt="ros2-mcap") -> str:
    (tmp_path / "robot.urdf").write_text(urdf_text())
    return contract_yaml(fmt, seed=0)


def test_schema_file_is_current():
    assert contract_schema_path().read_text() == contract_schema_text(), (
        "contracts/schema.json is stale: run `dataengine contract schema --write`"
    )
    schema = json.loads(contract_schema_path().read_text())
    assert schema["additionalProperties"] is False
    assert {"source", "fields", "control", "language"} <= set(schema["required"])


def test_shipped_panda_contract_passes():
    lc = load_contract(PANDA)
    c = lc.contract
    assert c.control.supervision == "eef" and c.source.robot.arms == 1
    assert {f.target for f in c.fields} >= {"right.joints", "right.eef", "right.gripper"}
    assert len(lc.sha256) == 64


def test_shipped_dual_piper_contract_passes(shared_data):
    c = load_contract(contracts_dir() / "mm30_dual_piper.yaml").contract
    assert c.source.robot.base == "omni" and c.source.robot.arms == 2
    assert {cam.view for cam in c.cameras} == {"primary", "wrist_left", "wrist_right"}


def test_every_shipped_contract_passes(shared_data):
    shipped = [p for p in contracts_dir().glob("*.yaml") if p.name != "canonical80.yaml"]
    shipped += sorted(contracts_dir().glob("corpus/*.yaml"))  # the paper corpus's public sources
    assert len(shipped) >= 2 and any(p.parent.name == "corpus" for p in shipped)
    for p in shipped:
        assert check_contract_file(p) == [], p


@pytest.mark.parametrize("fmt", FORMATS)
def test_synthetic_contracts_pass(tmp_path, fmt):
    p = _write(tmp_path, _synth_contract(tmp_path, fmt))
    assert check_contract_file(p) == []
    c = load_contract(p).contract
    assert c.source.format == fmt and c.source.control_hz == 25.0


def _one_issue(path: Path):
    issues = check_contract_file(path)
    assert issues, "expected an issue"
    return issues


# (description, substitution old -> new, the text whose line the error must point at, field, message regex)
BREAKAGES = [
    (
        "typo key",
        ("  control_hz: 20\n", "  control_hz: 20\n  contol_hz: 20\n"),
        "contol_hz",
        "source.contol_hz",
        r"unknown key 'contol_hz' \(did you mean 'control_hz'\?\)",
    ),
    (
        "unknown unit",
        ("    unit: rad\n    target: right.joints", "    unit: radian\n    target: right.joints"),
        "unit: radian",
        "fields[0].unit",
        r"unknown unit 'radian'",
    ),
    (
        "wrong dimension",
        ("    unit: rad\n    target: right.joints", "    unit: mm/s\n    target: right.joints"),
        "unit: mm/s",
        "fields[0].unit",
        r"unit 'mm/s' is a linear_velocity",
    ),
    (
        "unknown segment",
        ("    target: right.joints", "    target: right.elbow"),
        "target: right.elbow",
        "fields[0].target",
        r"unknown canonical segment 'right.elbow'",
    ),
    (
        "overlap",
        (
            "  - name: eef\n",
            "  - {name: q2, kind: joints, role: state, stream: obs/q2, select: {indices: [0, 1]},\n"
            "     unit: rad, offset: 5, target: right.joints}\n  - name: eef\n",
        ),
        "target: right.joints}",
        "fields[1].target",
        r"state slots right.joints.5..right.joints.6 are already "
        r"filled by field 'q'",
    ),
    (
        "missing urdf",
        ("example-robot-data://panda_description/urdf/panda.urdf", "urdf/missing_panda.urdf"),
        "urdf/missing_panda.urdf",
        "source.robot.urdf",
        r"URDF not found: urdf/missing_panda.urdf",
    ),
    (
        "joint not in urdf",
        ("panda_joint6, panda_joint7]", "panda_joint6, panda_joint77]"),
        "urdf_joints:",
        "fields[0].urdf_joints[6]",
        r"joint 'panda_joint77' is not in panda.urdf; did you mean 'panda_joint7'|"
        r"joint 'panda_joint77' is not in panda.urdf; did you mean panda_joint7",
    ),
    (
        "link not in urdf",
        ("link: panda_hand", "link: panda_hnd"),
        "link: panda_hnd",
        "fields[1].frame.link",
        r"frame 'panda_hnd' is not a link of panda.urdf; did you mean panda_hand",
    ),
    (
        "bad enum",
        ("order: xyzw", "order: xwyz"),
        "order: xwyz",
        "fields[1].orientation.rotation.order",
        r"Input should be 'wxyz' or 'xyzw'",
    ),
    (
        "unknown kind",
        ("kind: gripper", "kind: grabber"),
        "kind: grabber",
        "fields[2].kind",
        r"kind .grabber. is not one of: joints, pose",
    ),
    (
        "missing key",
        ("  control_hz: 20\n", ""),
        "source:",
        "source.control_hz",
        r"missing required key 'control_hz'",
    ),
    (
        "unknown frame",
        ("frame: {parent: world}", "frame: {parent: wrld}"),
        "parent: wrld",
        "fields[3].frame.parent",
        r"unknown frame 'wrld'",
    ),
    (
        "two delays",
        (
            "action: {type: delta, delta_reference: state, rotation_delta_frame: world}",
            "action: {type: delta, delta_reference: state, rotation_delta_frame: world, delay_steps: 1, delay_s: 0.05}",
        ),
        "action: {type: delta, delta_reference: state, rotation_delta_frame: world, delay",
        "fields[3].action",
        r"not both",
    ),
    (
        "action type",
        ("action: {type: joint_target}", "action: {type: velocity}"),
        "action: {type: velocity}",
        "fields[4].action.type",
        r"a gripper action cannot be velocity",
    ),
    (
        "duplicate key",
        ("  control_hz: 20\n", "  control_hz: 20\n  control_hz: 30\n"),
        "control_hz: 30",
        "source.control_hz",
        r"duplicate key \(first at line \d+\)",
    ),
    (
        "language none",
        ("language: {source: metadata, key: problem_info.language_instruction}", "language: {source: none}"),
        "language: {source: none}",
        "language.source",
        r"tiers.require_language is true",
    ),
    (
        "bad split",
        ("episodes: {mode: per_group}", "episodes: {mode: topic, topic: /episode}"),
        "episodes:",
        "source.episodes.mode",
        r"does not apply to hdf5",
    ),
    (
        "tier typo",
        ("  min_length_steps: 40", "  min_lenght_steps: 40"),
        "min_lenght_steps",
        "tiers.min_lenght_steps",
        r"unknown key 'min_lenght_steps' \(did you mean 'min_length_steps'\?\)",
    ),
]


@pytest.mark.parametrize("name, sub, anchor, field, msg", BREAKAGES, ids=[b[0] for b in BREAKAGES])
def test_broken_contracts_name_file_line_and_field(tmp_path, name, sub, anchor, field, msg):
    text = PANDA.read_text()
    assert sub[0] in text, f"fixture drifted: {sub[0]!r} not in the Panda contract"
    broken = text.replace(sub[0], sub[1], 1)
    p = _write(tmp_path, broken)
    issues = _one_issue(p)
    lines = [str(i) for i in issues]
    hit = [i for i in issues if i.field == field and re.search(msg, i.message)]
    assert hit, f"no issue for {field} matching {msg!r}; got {lines}"
    assert hit[0].line == _line_of(broken, anchor), lines
    m = LINE.match(str(hit[0]))
    assert m and m["file"] == str(p) and int(m["line"]) == hit[0].line and m["field"] == field


def test_invalid_yaml_reports_its_line(tmp_path):
    p = _write(tmp_path, "name: x\nsource:\n  format: [ros1\n")
    (issue,) = check_contract_file(p)
    assert issue.line == 4 and "invalid YAML" in issue.message


def test_non_mapping_and_unreadable(tmp_path):
    assert "must be a YAML mapping" in str(check_contract_file(_write(tmp_path, "- a\n- b\n"))[0])
    assert "cannot read contract" in str(check_contract_file(tmp_path / "missing.yaml")[0])


def test_yaml_is_loaded_safely(tmp_path):
    p = _write(tmp_path, "name: !!python/object/apply:os.system ['echo pwned']\n")
    (issue,) = check_contract_file(p)
    assert "invalid YAML" in issue.message


def test_all_issues_reported_at_once(tmp_path):
    text = _synth_contract(tmp_path)
    text = text.replace("unit: deg", "unit: degree", 1).replace(
        "target: left.joints", "target: right.joints", 1
    )
    issues = check_contract_file(_write(tmp_path, text))
    msgs = " | ".join(str(i) for i in issues)
    assert "unknown unit 'degree'" in msgs and "already filled" in msgs


def test_cli_contract_check_exit_codes(tmp_path):
    good = [str(PANDA)]
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "contract", "check", *good], capture_output=True, text=True
    )
    assert r.returncode == 0 and r.stdout.strip().endswith(": ok")
    bad = _write(tmp_path, PANDA.read_text().replace("unit: rad\n", "unit: rads\n", 1))
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "contract", "check", str(PANDA), str(bad)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    errs = r.stderr.strip().splitlines()
    assert errs and all(LINE.match(e) for e in errs), errs
    assert errs[0].startswith(f"{bad}:")


def test_cli_schema_check_passes():
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "contract", "schema", "--check"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr


def test_a_missing_or_unknown_kind_is_named_plainly(tmp_path):
    from dataengine.base.errors import ContractError
    from dataengine.contract.loader import parse_contract_text
    from dataengine.synth import SynthConfig, write_synthetic

    write_synthetic(tmp_path / "s", SynthConfig(fmt="hdf5", episodes=1, seed=0, duration_s=2.0))
    text = (tmp_path / "s" / "contract.yaml").read_text()
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip() == "kind: joints")
    for doc, want in (
        ("\n".join(lines[:k] + lines[k + 1 :]), "missing required key 'kind'"),
        (text.replace("kind: joints", "kind: jionts", 1), "kind 'jionts' is not one of: joints, pose"),
    ):
        with pytest.raises(ContractError) as e:
            parse_contract_text(doc, "c.yaml", base_dir=tmp_path / "s")
        assert want in str(e.value) and "discriminator" not in str(e.value)


COMMANDS_ONLY = """contract_version: 1
name: duck-dunk
source:
  format: ros1
  files: [duck_dunk.bag]
  revision: 0bb2b0e6d0e6
  control_hz: 50
  robot: {name: wx250, embodiment: wx250}
language: {source: constant, value: dunk the duck}
control: {supervision: joint, action_source: stream}
fields:
  - {name: arm_cmd, kind: joints, role: action, stream: /wx250/commands/joint_group, timestamp: receive,
     path: cmd, select: {indices: [0, 1, 2, 3, 4]}, unit: rad, target: right.joints,
     action: {type: joint_target}}
  - {name: grip_cmd, kind: gripper, role: action, stream: /wx250/commands/joint_single, timestamp: receive,
     path: cmd, unit: m, closed: 0.042, open: 0.072, target: right.gripper, action: {type: joint_target}}
"""


def test_a_contract_of_commands_only_is_refused_with_the_way_out(tmp_path):
    """No state field: no grid to sync to and nothing to check the commands against (the plan used to say
    `0 control steps`). The check says so in one line, and the way out passes."""
    (issue,) = check_contract_file(_write(tmp_path, COMMANDS_ONLY))
    assert str(issue).count("\n") == 0 and issue.field == "fields"
    assert (
        issue.message.startswith("no field has role: state") and "action_source: next_state" in issue.message
    )
    fixed = (
        COMMANDS_ONLY.replace("action_source: stream", "action_source: next_state")
        .replace("role: action", "role: state")
        .replace(",\n     action: {type: joint_target}}", "}")
        .replace(", action: {type: joint_target}}", "}")
    )
    assert check_contract_file(_write(tmp_path, fixed, "fixed.yaml")) == []
