"""`extends: BASE.yaml`: a subset's contract written as its dataset's contract plus what differs (RoboCOIN's
50 fps AgileX subsets beside its 30 fps ones, a platform whose gripper runs 0..100 beside one at 0..1).

The merge is done on the YAML node trees, so every value keeps the file and line it came from and an error
points at the file that needs editing. Rules:
- mappings merge key by key, recursively; any other value in the extending contract replaces the base's;
- `fields` and `frames` merge item by item by `name`, `cameras` by `view`: an item whose name is in the
  base is merged into that item (replaced whole when it sets another `kind`), a new one is appended; items
  cannot be removed (copy the contract for that);
- `source.files` and `source.robot.urdf` taken from a base in another folder are rebased onto the
  extending contract's folder, so they still name the same files.

The merged contract is self-contained (no `extends`), and is what a dataset records as its contract.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import yaml

from dataengine.base.errors import ContractError, Issue

KEY = "extends"
MAX_CHAIN = 8  # bases of bases: more is a loop or a mistake
NAMED_LISTS = {("fields",): "name", ("frames",): "name", ("cameras",): "view"}
NEW_ITEM_NEEDS = {("fields",): "kind", ("frames",): "parent", ("cameras",): "stream"}  # else: a misspelt name
PATHS = (("source", "files"), ("source", "robot", "urdf"))


def extends_of(root: yaml.Node) -> yaml.Node | None:
    """The `extends` value node of a contract's top-level mapping, or None."""
    if not isinstance(root, yaml.MappingNode):
        return None
    return next((v for k, v in root.value if k.value == KEY), None)


def resolve(
    root: yaml.MappingNode, file: str, compose: Callable[[str, str], yaml.Node], chain=()
) -> yaml.Node:
    """The contract `root` (read from `file`) merged onto its base, recursively; `compose(text, file)` reads a
    base's node tree. Raises ContractError naming the `extends` line for a base that cannot be used."""
    ext = extends_of(root)
    own = yaml.MappingNode(
        root.tag, [(k, v) for k, v in root.value if k.value != KEY], root.start_mark, root.end_mark
    )
    if ext is None:
        return own
    line = ext.start_mark.line + 1

    def refuse(msg: str):
        raise ContractError([Issue(file, line, KEY, msg)])

    if not isinstance(ext, yaml.ScalarNode) or not str(ext.value).strip():
        refuse("extends names one base contract file (a path relative to this contract)")
    base_path = (Path(file).parent / str(ext.value)).resolve()
    if str(base_path) in chain or base_path == Path(file).resolve():
        refuse(
            f"{ext.value}: contracts extend each other in a loop ({' -> '.join([*chain, str(base_path)])})"
        )
    if len(chain) >= MAX_CHAIN:
        refuse(f"more than {MAX_CHAIN} contracts extend one another")
    try:
        text = base_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        refuse(f"cannot read base contract {base_path}: {getattr(e, 'strerror', None) or e}")
    base = compose(text, str(base_path))
    if not isinstance(base, yaml.MappingNode):
        refuse(f"base contract {base_path} is not a YAML mapping")
    base = resolve(base, str(base_path), compose, (*chain, str(Path(file).resolve())))
    _rebase(base, base_path.parent, Path(file).parent)
    return _merge(base, own, ())


def _merge(base: yaml.Node, over: yaml.Node, path: tuple) -> yaml.Node:
    if isinstance(base, yaml.MappingNode) and isinstance(over, yaml.MappingNode):
        pairs = list(base.value)
        at = {k.value: i for i, (k, _) in enumerate(pairs)}
        for k, v in over.value:
            if k.value in at:
                i = at[k.value]
                pairs[i] = (k, _merge(pairs[i][1], v, (*path, k.value)))  # its key: errors point here
            else:
                pairs.append((k, v))
        return yaml.MappingNode(base.tag, pairs, base.start_mark, base.end_mark, flow_style=base.flow_style)
    key = NAMED_LISTS.get(path)
    if key and isinstance(base, yaml.SequenceNode) and isinstance(over, yaml.SequenceNode):
        items = list(base.value)
        at = {_scalar(i, key): n for n, i in enumerate(items) if _scalar(i, key) is not None}
        for item in over.value:
            name = _scalar(item, key)
            if name is None or name not in at:
                _check_new(item, name, path, list(at), base)
                items.append(item)
                continue
            old = items[at[name]]
            kind = _scalar(item, "kind")
            items[at[name]] = (
                item if kind is not None and kind != _scalar(old, "kind") else _merge(old, item, ())
            )
        return yaml.SequenceNode(base.tag, items, base.start_mark, base.end_mark, flow_style=base.flow_style)
    return over


def _check_new(item: yaml.Node, name: str | None, path: tuple, names: list[str], base: yaml.Node) -> None:
    """An item the base does not have is a new one, which must be complete enough to be one: a change to a
    misspelt name says so, instead of failing as an item without its `kind`."""
    need = NEW_ITEM_NEEDS[path]
    if name is None or _scalar(item, need) is not None:
        return
    mark, where = item.start_mark, base.start_mark.name
    raise ContractError(
        [
            Issue(
                mark.name,
                mark.line + 1,
                path[0],
                f"no {path[0][:-1]} {name!r} in {where} to change (it has {', '.join(names) or 'none'}); "
                f"a new one needs its `{need}`",
            )
        ]
    )


def _scalar(node: yaml.Node, key: str) -> str | None:
    if not isinstance(node, yaml.MappingNode):
        return None
    v = next((v for k, v in node.value if k.value == key), None)
    return str(v.value) if isinstance(v, yaml.ScalarNode) else None


def _rebase(root: yaml.MappingNode, base_dir: Path, own_dir: Path) -> None:
    """Relative paths of the base (already relative to base_dir), made relative to own_dir, in place."""
    if base_dir.resolve() == own_dir.resolve():
        return
    for keys in PATHS:
        node = root
        for k in keys[:-1]:
            node = next((v for kn, v in getattr(node, "value", []) if getattr(kn, "value", None) == k), None)
            if not isinstance(node, yaml.MappingNode):
                break
        else:
            for i, (kn, v) in enumerate(node.value):
                if kn.value == keys[-1]:
                    node.value[i] = (kn, _rebased(v, base_dir, own_dir))


def _rebased(node: yaml.Node, base_dir: Path, own_dir: Path) -> yaml.Node:
    if isinstance(node, yaml.SequenceNode):
        return yaml.SequenceNode(node.tag, [_rebased(v, base_dir, own_dir) for v in node.value],
                                 node.start_mark, node.end_mark, flow_style=node.flow_style)  # fmt: skip
    if (
        not isinstance(node, yaml.ScalarNode)
        or not node.value
        or os.path.isabs(node.value)
        or "://" in node.value
    ):
        return node
    moved = os.path.relpath(os.path.abspath(base_dir / node.value), os.path.abspath(own_dir))
    return yaml.ScalarNode(node.tag, moved, node.start_mark, node.end_mark, style=node.style)
