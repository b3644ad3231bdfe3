"""JSON Schema export of the contract model, for editors (`contracts/schema.json`)."""

from __future__ import annotations

import json

from dataengine.contract.model import Contract

SCHEMA_ID = "https://mmabc.dev/schemas/contract-v1.json"


def contract_json_schema() -> dict:
    schema = Contract.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["$id"] = SCHEMA_ID
    return schema


def contract_schema_text() -> str:
    """Deterministic text (sorted keys, trailing newline) so staleness is a plain string compare."""
    return json.dumps(contract_json_schema(), indent=2, sort_keys=True) + "\n"
