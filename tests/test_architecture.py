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


def _modules() -> list[tuple[Path, ast.Module]]:
    out = []
    for pkg in OURS:
        for f in sorted((REPO / pkg).rglob("*.py")):
            out.append((f, ast.parse(f.read_text(), str(f))))
    return out


def test_no_module_imports_another_modules_private_names():
    """`from .plan import _contract` couples two modules through a name one of them calls internal."""
    bad = []
    for f, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                bad += [
                    f"{f.relative_to(REPO)}: {a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.endswith("__")
                ]
    assert not bad, bad


# the written dataset's file names: only dataengine/corpus/ (and the independent validator) spell them
FORMAT_NAMES = ("info.json", "canonical.json", "normalization.json", "stats.json", "chunk-000", "file-000")


def _strings(tree: ast.Module):
    """String constants that are not docstrings (messages in f-strings count: they are code)."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            yield node.value


def test_only_the_corpus_module_knows_where_the_written_dataset_keeps_things():
    """The readers of a written dataset (loader, view, report, mixture, stats, cli, model) go through
    dataengine.corpus; source readers (adapters/, the audit of a LeRobot source) and source writers
    (dataengine/synth) describe other formats and are exempt."""
    exempt = ("dataengine/corpus/", "validator/", "adapters/", "dataengine/synth/", "dataengine/audit.py")
    bad = []
    for f, tree in _modules():
        rel = f.relative_to(REPO).as_posix()
        if rel.startswith(exempt):
            continue
        for s in _strings(tree):
            bad += [f"{rel}: {s!r}" for name in FORMAT_NAMES if name in s]
    assert not bad, bad
