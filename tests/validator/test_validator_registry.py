"""The validator's checks as a registry (validator/registry.py): every code in report.CHECKS has a
registered function and nothing else is registered, the kinds agree with what the generic validator skips,
`--list-checks` and the README table come from the registry, and no function in validator/ is over 80 lines."""

import ast
import re
import subprocess
import sys
from pathlib import Path

from validator import catalog, generic
from validator.registry import FOREIGN, KINDS, LEVELS, OURS, REGISTRY
from validator.report import CHECKS

REPO = Path(__file__).resolve().parents[2]
MAX_LINES = 80


def test_every_check_code_has_a_registered_function_and_none_is_unknown():
    assert catalog.mismatches() == []
    registered = {code for c in REGISTRY for code in c.codes}
    assert registered == set(CHECKS)
    for c in REGISTRY:
        assert c.level in LEVELS and c.kinds and set(c.kinds) <= set(KINDS) and c.reads, c


def test_every_module_that_registers_checks_is_imported_by_the_catalog():
    users = {p.stem for p in (REPO / "validator").glob("*.py") if "@check(" in p.read_text()}
    assert users == {m.__name__.rsplit(".", 1)[-1] for m in catalog.MODULES}


def test_the_foreign_kind_is_exactly_what_the_generic_validator_does_not_skip():
    for code in CHECKS:
        assert (FOREIGN in catalog.kinds_of(code)) == (code not in generic.NOT_APPLICABLE), code


def test_the_episode_checks_of_ours_report_in_the_order_of_their_sections():
    """The loop's order is the report's: rows, values, time, motion, rotations, contract, videos, stats."""
    from validator.registry import checks

    order = [c.codes[0] for c in checks("episode", OURS)]
    assert order[0] == "schema.parquet" and order[-1] == "stats.match"
    first = {code: order.index(code) for code in order}
    assert first["values.finite"] < first["time.timestamp"] < first["values.state_frozen"]
    assert first["values.state_frozen"] < first["rot.orthonormal"] < first["contract.mask_profile"]
    assert first["contract.gripper_range"] < first["video.open"] < first["video.content"]


def test_list_checks_prints_one_unwrapped_line_per_check(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "validator.cli", "--list-checks"],
        capture_output=True,
        text=True,
        env={"COLUMNS": "40", "PATH": "/usr/bin:/bin", "PYTHONPATH": str(REPO)},
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines == catalog.lines() and len(lines) == 1 + len(CHECKS)
    for line, (code, what) in zip(lines[1:], CHECKS.items(), strict=True):
        assert line.startswith(code + " ") and line.endswith(what), line
        kinds = ", ".join(catalog.kinds_of(code))
        assert kinds in ("ours", "foreign", "ours, foreign") and f"  {kinds}  " in line, line


def test_the_readme_table_is_the_generated_one():
    text = (REPO / "README.md").read_text()
    pattern = re.escape(catalog.README_BEGIN) + r".*?" + re.escape(catalog.README_END)
    found = re.findall(pattern, text, re.S)
    assert len(found) == 1, "README.md: the generated check table (between its markers) is missing or twice"
    assert found[0] == catalog.markdown(), (
        "README.md's check table differs from the registry: replace it with "
        "`python -c 'from validator import catalog; print(catalog.markdown())'`"
    )


def test_no_function_in_the_validator_is_over_80_lines():
    long = []
    for p in sorted((REPO / "validator").glob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_LINES:
                    long.append(f"{p.name}:{node.lineno} {node.name} ({n} lines)")
    assert not long, long
