"""Canonicalisation dispatches on the field's kind: every kind the contract language defines has a handler
(and its slots), and a kind without one fails naming the field instead of being skipped."""

import typing
from dataclasses import dataclass

import pytest

from dataengine.contract import load_contract
from dataengine.contract.model import FieldSpec
from dataengine.core.layout import canonical_layout
from dataengine.episode import sources
from dataengine.episode.canonicalize import (
    CANON_HANDLERS,
    FIELD_SLOTS,
    canon_handler,
    canonicalize,
    field_slots,
)
from dataengine.episode.episode_sync import sync_episode
from dataengine.synth import SynthConfig, write_synthetic


def _field_kinds() -> set[type]:
    """The field classes of the contract's discriminated union (Annotated[A | B | ..., Field(...)])."""
    union = typing.get_args(FieldSpec)[0]
    return set(typing.get_args(union))


def test_the_contract_defines_several_field_kinds():
    kinds = _field_kinds()
    assert len(kinds) >= 7
    assert all(typing.get_args(k.model_fields["kind"].annotation) for k in kinds)  # each a Literal kind


def test_every_field_kind_has_a_canonicalisation_handler():
    kinds = _field_kinds()
    assert set(CANON_HANDLERS) == kinds, (
        f"missing: {sorted(k.__name__ for k in kinds - set(CANON_HANDLERS))}, "
        f"not a field kind: {sorted(k.__name__ for k in set(CANON_HANDLERS) - kinds)}"
    )


def test_every_field_kind_has_its_slots():
    kinds = _field_kinds()
    assert set(FIELD_SLOTS) == kinds


@dataclass
class _WheelField:
    """A kind the contract language does not define (as a new one would be before it gets a handler)."""

    name: str = "wheel_odo"
    role: str = "state"
    kind: str = "wheel"


def test_a_kind_without_a_handler_fails_naming_the_field():
    with pytest.raises(TypeError, match=r"field 'wheel_odo'.*'wheel'"):
        canon_handler(_WheelField())
    with pytest.raises(TypeError, match="no slots for field kind _WheelField"):
        field_slots(canonical_layout(), _WheelField())


def test_canonicalize_refuses_a_field_it_has_no_handler_for(tmp_path):
    write_synthetic(tmp_path, SynthConfig(episodes=1, duration_s=2.0, width=32, height=24))
    lc = load_contract(tmp_path / "contract.yaml")
    se = sync_episode(lc, sources.read_episode(lc, sources.list_episodes(lc).refs[0]))
    assert canonicalize(lc, se).num_frames == len(se.grid_ns)
    lc.contract.fields.append(_WheelField())
    with pytest.raises(TypeError, match="wheel_odo"):
        canonicalize(lc, se)


def test_a_subclass_of_a_field_kind_uses_its_base_kinds_handler():
    kind = next(iter(CANON_HANDLERS))
    sub = type("Sub" + kind.__name__, (kind,), {})
    assert canon_handler(sub.model_construct(name="x")) is CANON_HANDLERS[kind]
