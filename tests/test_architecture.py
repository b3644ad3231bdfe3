"""Dependency rules of DESIGN.md, enforced on the source tree."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
OURS = {"dataengine", "adapters", "validator", "model"}


def _imports(pkg: str) -> list[tuple[str, str]]:
    out = []
    for f in sorted((REPO / pkg).rglob("*.py")):
        tree = ast.parse(f.read_text(), str(f))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                out += [(str(f.relative_to(REPO)), a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                out.append((str(f.relative_to(REPO)), node.module))
    return out


def test_validator_never_imports_our_other_packages():
    bad = [(f, m) for f, m in _imports("validator") if m.split(".")[0] in OURS - {"validator"}]
    assert not bad, f"validator must stay independent: {bad}"


def test_adapters_import_no_project_package():
    bad = [(f, m) for f, m in _imports("adapters") if m.split(".")[0] in OURS - {"adapters"}]
    assert not bad, bad


def test_model_uses_only_loader_and_layout_of_dataengine():
    allowed = {"dataengine.loader", "dataengine.layout"}
    bad = [
        (f, m)
        for f, m in _imports("model")
        if m.split(".")[0] in {"adapters", "validator"} or (m.startswith("dataengine") and m not in allowed)
    ]
    assert not bad, bad


def test_every_package_has_a_role_docstring():
    for pkg in ("adapters", "dataengine", "validator", "model"):
        doc = ast.get_docstring(ast.parse((REPO / pkg / "__init__.py").read_text()))
        assert doc and len(doc) > 150, pkg
