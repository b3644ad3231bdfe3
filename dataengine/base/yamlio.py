"""YAML output for files people edit (contracts, drafts): block style, key order kept, no anchors."""

from __future__ import annotations

import yaml


class _NoAliasDumper(yaml.SafeDumper):
    """Write repeated values out in full: anchors (&id001) make a contract hard to read and edit."""

    def ignore_aliases(self, data) -> bool:
        return True


def dump_yaml(doc) -> str:
    return yaml.dump(doc, Dumper=_NoAliasDumper, sort_keys=False, width=110)
