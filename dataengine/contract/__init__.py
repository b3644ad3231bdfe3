"""Frame contracts: the declarative description of one source dataset (paper, Section 5.4).

`model` holds the pydantic schema, `loader` reads YAML with line numbers, `checks` runs the semantic
checks that need the layout, the unit table and the URDF.
"""

from dataengine.contract.loader import LoadedContract, check_contract_file, load_contract
from dataengine.contract.model import Contract

__all__ = ["Contract", "LoadedContract", "check_contract_file", "load_contract"]
