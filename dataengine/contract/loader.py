"""Load a contract from YAML and report every problem as `FILE:LINE: field.path: message`.

YAML is composed with the safe loader to keep each node's line, so schema errors from pydantic and
semantic findings from `checks` both point at the line that needs editing. Duplicate keys (which YAML
loaders otherwise resolve silently, last one wins) are errors too.
"""

from __future__ import annotations

import difflib
import hashlib
import io
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml
from pydantic import BaseModel, ValidationError

from dataengine.base.errors import ContractError, Issue
from dataengine.contract import extends
from dataengine.contract import model as m
from dataengine.contract.checks import semantic_findings
from dataengine.contract.model import Contract
from dataengine.core.layout import Layout, canonical_layout

# Discriminator keys: pydantic puts the tag value in an error's location; it is not a YAML key.
_TAG_KEYS = ("kind", "convention")


@dataclass(frozen=True)
class LoadedContract:
    contract: Contract
    path: Path
    text: str
    sha256: str

    @property
    def base_dir(self) -> Path:
        return self.path.parent


@lru_cache(maxsize=1)
def _known_keys() -> tuple[str, ...]:
    keys: set[str] = set()
    for obj in vars(m).values():
        if isinstance(obj, type) and issubclass(obj, BaseModel):
            keys.update(obj.model_fields)
    return tuple(sorted(keys))


def _line_of(node: yaml.Node | None) -> int | None:
    return node.start_mark.line + 1 if node is not None else None


def _locate(root: yaml.Node, loc: tuple) -> tuple[yaml.Node, tuple]:
    """Walk `loc` down the YAML node tree; return the node to report (the key of the deepest element found,
    so a missing key points at its parent's key) and the loc actually used (discriminator tags that pydantic
    puts in a location but that are not YAML keys are skipped)."""
    node, anchor, used = root, root, []
    items = list(loc)
    k = 0
    while k < len(items):
        el = items[k]
        nxt = None
        if isinstance(node, yaml.MappingNode) and isinstance(el, str):
            nxt = next(((kn, vn) for kn, vn in node.value if kn.value == el), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(el, int) and 0 <= el < len(node.value):
            nxt = (node.value[el], node.value[el])
        if nxt is None:
            if isinstance(el, str) and k + 1 < len(items):  # a union tag such as 'joints' for kind: joints
                k += 1
                continue
            used.append(el)
            break
        anchor, node = nxt
        used.append(el)
        k += 1
    return anchor, tuple(used)


def _fmt_loc(loc: tuple) -> str:
    out = ""
    for el in loc:
        out += f"[{el}]" if isinstance(el, int) else (f".{el}" if out else str(el))
    return out


def _duplicate_keys(node: yaml.Node, path: tuple, file: str) -> list[Issue]:
    issues: list[Issue] = []
    if isinstance(node, yaml.MappingNode):
        seen: dict[str, int] = {}
        for kn, vn in node.value:
            if kn.value in seen:
                issues.append(
                    Issue(
                        file,
                        _line_of(kn),
                        _fmt_loc(path + (kn.value,)),
                        f"duplicate key (first at line {seen[kn.value]})",
                    )
                )
            else:
                seen[kn.value] = _line_of(kn)
            issues.extend(_duplicate_keys(vn, path + (kn.value,), file))
    elif isinstance(node, yaml.SequenceNode):
        for i, vn in enumerate(node.value):
            issues.extend(_duplicate_keys(vn, path + (i,), file))
    return issues


def _todos(node: yaml.Node, path: tuple, file: str) -> list[Issue]:
    """Draft markers (`TODO: ...` values) left in a contract, one issue each."""
    out: list[Issue] = []
    if isinstance(node, yaml.ScalarNode) and isinstance(node.value, str) and node.value.startswith("TODO"):
        out.append(Issue(file, _line_of(node), _fmt_loc(path), f"unresolved {node.value}"))
    elif isinstance(node, yaml.MappingNode):
        for kn, vn in node.value:
            out.extend(_todos(vn, path + (kn.value,), file))
    elif isinstance(node, yaml.SequenceNode):
        for i, vn in enumerate(node.value):
            out.extend(_todos(vn, path + (i,), file))
    return out


def _pydantic_message(err: dict, known: tuple[str, ...] | None = None) -> str:
    t = err["type"]
    if t == "extra_forbidden":
        key = str(err["loc"][-1])
        close = difflib.get_close_matches(key, known or _known_keys(), n=1, cutoff=0.75)
        return f"unknown key {key!r}" + (f" (did you mean {close[0]!r}?)" if close else "")
    if t == "missing":
        return f"missing required key {err['loc'][-1]!r}"
    if t in ("union_tag_not_found", "union_tag_invalid"):
        ctx = err.get("ctx", {})
        tag = str(ctx.get("discriminator", "")).strip("'")
        choices = str(ctx.get("expected_tags", "")).replace("'", "")
        if t == "union_tag_not_found":
            return f"missing required key {tag!r}" + (f" (one of: {choices})" if choices else "")
        return f"{tag} {ctx.get('tag')!r} is not one of: {choices}"
    msg = err["msg"]
    return msg.removeprefix("Value error, ")


MAX_CONTRACT_BYTES = 1 << 20  # the largest shipped contract is under 5 KB
MAX_NODES = 100_000  # YAML nodes after alias expansion: an alias bomb ("billion laughs") expands past this
MAX_DEPTH = 64  # nesting levels; the deepest shipped contract has 7


def _expanded(root: yaml.Node) -> tuple[int, int]:
    """(nodes, depth) of the document with every alias expanded, computed without expanding: an alias is
    the same node object, counted once per use through a memo (no recursion: depth is bounded above)."""
    memo: dict[int, tuple[int, int]] = {}
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        if id(node) in memo:
            continue
        kids = (
            [c for kv in node.value for c in kv]
            if isinstance(node, yaml.MappingNode)
            else list(node.value)
            if isinstance(node, yaml.SequenceNode)
            else []
        )
        if done or not kids:
            sizes = [memo[id(k)] for k in kids]
            memo[id(node)] = (
                min(MAX_NODES + 1, 1 + sum(s for s, _ in sizes)),
                1 + max((d for _, d in sizes), default=0),
            )
            continue
        stack.append((node, True))
        stack.extend((k, False) for k in kids if id(k) not in memo)
    return memo[id(root)]


# libyaml's safe loader where PyYAML was built with it: the same documents and marks, ~10x faster (the
# pure-Python parser was a quarter of a small plan)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Named(io.StringIO):
    """The text as a stream named after its file: every node's mark then says which file it came from (a
    contract that `extends` another mixes both)."""

    def __init__(self, text: str, name: str):
        super().__init__(text)
        self.name = name


def _file_of(node: yaml.Node | None, default: str) -> str:
    name = getattr(getattr(node, "start_mark", None), "name", None)
    return name if name and not name.startswith("<") else default


def _compose(text: str, file: str) -> yaml.Node:
    """The YAML node tree, refusing what a contract never needs and a parser must not be made to do."""
    if len(text) > MAX_CONTRACT_BYTES:
        raise ContractError(
            [
                Issue(
                    file,
                    None,
                    "",
                    f"{len(text) / 1e6:.1f} MB: a contract is at most {MAX_CONTRACT_BYTES >> 20} MB",
                )
            ]
        )
    depth = bracket = 0
    for ch in text:  # flow nesting ([[[...) is what would exhaust the parser's recursion
        bracket += 1 if ch in "[{" else -1 if ch in "]}" else 0
        depth = max(depth, bracket)
    if depth > MAX_DEPTH:
        raise ContractError([Issue(file, None, "", f"nesting {depth} levels deep: at most {MAX_DEPTH}")])
    try:
        try:
            root = yaml.compose(_Named(text, file), Loader=_SAFE_LOADER)
        except yaml.YAMLError:
            # the pure-Python parser says what is wrong more plainly ("found character '\t'"): a bad file
            # is parsed again by it, to raise its error instead
            root = yaml.compose(_Named(text, file), Loader=yaml.SafeLoader)
    except RecursionError:
        raise ContractError(
            [Issue(file, None, "", f"nesting too deep to parse: at most {MAX_DEPTH} levels")]
        ) from None
    if root is not None:
        nodes, depth = _expanded(root)
        if nodes > MAX_NODES:
            raise ContractError(
                [
                    Issue(
                        file,
                        _line_of(root),
                        "",
                        f"aliases expand to over {MAX_NODES} YAML nodes (an alias bomb?)",
                    )
                ]
            )
        if depth > MAX_DEPTH:
            raise ContractError([Issue(file, None, "", f"nesting {depth} levels deep: at most {MAX_DEPTH}")])
    return root


def _composed_contract(text: str, file: str) -> tuple[yaml.MappingNode, list[Issue]]:
    """One contract file's node tree and its duplicate keys, refusing invalid YAML, a non-mapping and TODOs
    (a draft: what is left to fill in, and nothing else)."""
    try:
        root = _compose(text, file)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(e, "problem", None) or str(e)
        raise ContractError([Issue(file, line, "", f"invalid YAML: {problem}")]) from None
    if root is None or not isinstance(root, yaml.MappingNode):
        raise ContractError([Issue(file, _line_of(root) or 1, "", "a contract must be a YAML mapping")])
    issues = _duplicate_keys(root, (), file)
    todos = _todos(root, (), file)
    if todos:
        raise ContractError(issues + todos)
    return root, issues


def _base_contract(text: str, file: str) -> yaml.MappingNode:
    root, issues = _composed_contract(text, file)
    if issues:
        raise ContractError(issues)
    return root


def parse_contract_text(
    text: str, file: str, base_dir: Path | None = None, layout: Layout | None = None, semantic: bool = True
) -> Contract:
    """Parse and check a contract; raises ContractError with every issue found."""
    return parse_contract_document(text, file, base_dir, layout, semantic)[0]


def parse_contract_document(
    text: str, file: str, base_dir: Path | None = None, layout: Layout | None = None, semantic: bool = True
) -> tuple[Contract, dict | None]:
    """The contract and, when it `extends` another, the merged document it stands for (else None)."""
    root, issues = _composed_contract(text, file)
    merged = None
    if extends.extends_of(root) is not None:
        root = extends.resolve(root, file, _base_contract)
        try:
            merged = _SAFE_LOADER("").construct_document(root)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise ContractError(
                [
                    Issue(
                        getattr(mark, "name", file), mark.line + 1 if mark else None, "", f"invalid YAML: {e}"
                    )
                ]
            ) from None
    try:
        data = merged if merged is not None else yaml.load(text, Loader=_SAFE_LOADER)
    except yaml.YAMLError as e:  # e.g. a python/object tag: composes, but safe loading refuses it
        mark = getattr(e, "problem_mark", None)
        raise ContractError(
            [
                Issue(
                    file,
                    mark.line + 1 if mark else None,
                    "",
                    f"invalid YAML: {getattr(e, 'problem', None) or e}",
                )
            ]
        ) from None
    try:
        contract = Contract.model_validate(data)
    except ValidationError as e:
        for err in e.errors():
            loc = tuple(err["loc"])
            if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
                loc += (str(err.get("ctx", {}).get("discriminator", "")).strip("'"),)  # point at `kind:`
            node, used = _locate(root, loc)
            issues.append(Issue(_file_of(node, file), _line_of(node), _fmt_loc(used), _pydantic_message(err)))
        raise ContractError(sorted(issues, key=lambda i: (i.file != file, i.line or 0, i.field))) from None
    if semantic:
        for loc, msg in semantic_findings(contract, layout or canonical_layout(), base_dir or Path(".")):
            node, used = _locate(root, loc)
            issues.append(Issue(_file_of(node, file), _line_of(node), _fmt_loc(loc), msg))
    if issues:
        raise ContractError(sorted(issues, key=lambda i: (i.file != file, i.line or 0, i.field)))
    return contract, merged


def load_contract(path: str | Path, layout: Layout | None = None, semantic: bool = True) -> LoadedContract:
    """Load and check a contract. `semantic=False` skips the checks that need the layout, units and URDF;
    only for a contract whose sha256 was already checked in full (pass 2, workers)."""
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise ContractError([Issue(str(p), None, "", f"cannot read contract: {e.strerror}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ContractError([Issue(str(p), None, "", "contract is not UTF-8 text")]) from None
    contract, merged = parse_contract_document(text, str(p), p.parent, layout, semantic=semantic)
    if merged is not None:  # what the contract stands for, self-contained: recorded and pinned as such
        text = merged_text(p, merged)
        raw = text.encode()
    return LoadedContract(contract, p, text, hashlib.sha256(raw).hexdigest())


def merged_text(path: Path, merged: dict) -> str:
    from dataengine.base.yamlio import dump_yaml

    head = (
        f"# {path.name} merged onto the contract it extends (`extends` resolved, paths relative to "
        f"{path.name}'s folder)\n"
    )
    return head + dump_yaml(merged)


def check_contract_file(path: str | Path) -> list[Issue]:
    """All issues of one contract file; empty when it is valid."""
    try:
        load_contract(path)
    except ContractError as e:
        return e.issues
    return []


def validate_yaml_model(text: str, file: str, model: type[BaseModel]):
    """Any of our YAML files (a corpus file, say) against its pydantic model, with the contract's errors:
    every issue as `FILE:LINE: field.path: message`, raised together as one ContractError."""
    try:
        root = _compose(text, file)  # the same limits as a contract's
        data = yaml.load(text, Loader=_SAFE_LOADER)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        line = mark.line + 1 if mark is not None else None
        raise ContractError(
            [Issue(file, line, "", f"invalid YAML: {getattr(e, 'problem', None) or e}")]
        ) from None
    if root is None or not isinstance(root, yaml.MappingNode):
        raise ContractError([Issue(file, _line_of(root) or 1, "", "expected a YAML mapping")])
    issues = _duplicate_keys(root, (), file)
    module = sys.modules[model.__module__]  # its models' keys, for "did you mean"
    known = tuple(
        sorted(
            {
                k
                for o in vars(module).values()
                if isinstance(o, type) and issubclass(o, BaseModel)
                for k in o.model_fields
            }
        )
    )
    try:
        value = model.model_validate(data)
    except ValidationError as e:
        for err in e.errors():
            node, used = _locate(root, tuple(err["loc"]))
            issues.append(Issue(file, _line_of(node), _fmt_loc(used), _pydantic_message(err, known)))
    if issues:
        raise ContractError(sorted(issues, key=lambda i: (i.line or 0, i.field)))
    return value
