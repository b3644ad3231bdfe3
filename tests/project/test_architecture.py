"""Dependency rules of DESIGN.md, enforced on the source tree."""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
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
    allowed = {"dataengine.loader", "dataengine.readers.loader", "dataengine.core.layout"}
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


# the written dataset's file names: only dataengine/dataset/ (and the independent validator) spell them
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


def test_only_the_dataset_package_knows_where_the_written_dataset_keeps_things():
    """The readers of a written dataset (loader, view, report, mixture, cli, model) go through
    dataengine.dataset; source readers (adapters/, the audit of a LeRobot source) and source writers
    (dataengine/synth) describe other formats and are exempt."""
    exempt = ("dataengine/dataset/", "validator/", "adapters/", "dataengine/synth/", "dataengine/audit.py")
    bad = []
    for f, tree in _modules():
        rel = f.relative_to(REPO).as_posix()
        if rel.startswith(exempt):
            continue
        for s in _strings(tree):
            bad += [f"{rel}: {s!r}" for name in FORMAT_NAMES if name in s]
    assert not bad, bad


# dataengine's packages by stage, bottom first: a module imports only from its own package or lower ones
LAYERS = {
    "base": 0,
    "core": 1,
    "contract": 2,
    "synth": 3,
    "episode": 3,
    "dataset": 4,
    "passes": 5,
    "corpus": 6,
    "readers": 6,
    "loader": 7,  # the public face of readers.loader
    "audit": 7,
    "cli": 8,
}


def _engine_imports() -> list[tuple[str, str, str]]:
    """(file, importing module, imported module) for every import of dataengine by dataengine, lazy ones in
    functions included, relative ones resolved."""
    out = []
    for f in sorted((REPO / "dataengine").rglob("*.py")):
        parts = list(f.relative_to(REPO).with_suffix("").parts)
        me = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        pkg = parts[:-1]
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target == "dataengine" or target.startswith("dataengine."):
                    for a in node.names:
                        sub = f"{target}.{a.name}"
                        mod = sub if (REPO / (sub.replace(".", "/") + ".py")).is_file() else target
                        out.append((str(f.relative_to(REPO)), me, mod))
            elif isinstance(node, ast.Import):
                out += [
                    (str(f.relative_to(REPO)), me, a.name)
                    for a in node.names
                    if a.name.startswith("dataengine")
                ]
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_engine_packages_follow_the_data_flow_with_no_import_upwards():
    unknown = sorted({_layer(m) for _, m, _ in _engine_imports()} - set(LAYERS) - {"__init__", None})
    assert not unknown, f"packages without a layer in LAYERS: {unknown}"
    bad = [
        f"{f}: {me} -> {mod}"
        for f, me, mod in _engine_imports()
        if _layer(mod) in LAYERS
        and _layer(me) in LAYERS
        and _layer(mod) != _layer(me)
        and LAYERS[_layer(mod)] >= LAYERS[_layer(me)]
        and not (_layer(me) == "loader" and _layer(mod) == "readers")
    ]
    assert not bad, bad


def test_no_module_of_the_engine_imports_itself_through_a_circle():
    graph: dict[str, set[str]] = {}
    for _, me, mod in _engine_imports():
        if mod not in (me, "dataengine"):
            graph.setdefault(me, set()).add(mod)
    seen, stack, circles = set(), [], []

    def visit(m):
        if m in stack:
            circles.append(stack[stack.index(m) :] + [m])
            return
        if m in seen:
            return
        seen.add(m)
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            visit(n)
        stack.pop()

    for m in sorted(graph):
        visit(m)
    assert not circles, circles


MAX_FUNCTION_LINES = 80  # issue 33: a function longer than a screen is split by meaning


def test_no_function_outside_tests_and_benchmarks_is_over_80_lines():
    """Every def in our packages, nested ones on their own (a long inner function is still long)."""
    long = []
    for pkg in sorted(OURS):
        for f in sorted((REPO / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(f.read_text(), str(f))):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = node.end_lineno - node.lineno + 1
                    if n > MAX_FUNCTION_LINES:
                        long.append(f"{f.relative_to(REPO)}:{node.lineno} {node.name} ({n} lines)")
    assert not long, "over 80 lines, split by meaning: " + "; ".join(long)
