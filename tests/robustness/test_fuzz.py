"""Fuzzing: random mutations of every shipped contract never raise anything but a ContractError of
`FILE:LINE: path: message` issues; byte flips in small TFRecord, MCAP and ROS 1 files never raise out of
the readers and never hang (each case has a time limit)."""

import random
import signal
from contextlib import contextmanager
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dataengine.base.errors import ContractError
from dataengine.base.paths import contracts_dir
from dataengine.contract.loader import parse_contract_text

CONTRACTS = sorted(p for p in contracts_dir().glob("*.yaml") if p.name != "canonical80.yaml")
ODD_VALUES = [
    None,
    0,
    -1,
    1e308,
    float("nan"),
    "",
    "rad",
    "m/s",
    "deg",
    "left.joints",
    "body.aux",
    [],
    {},
    [0, 99],
    "../../etc/passwd",
    "x" * 300,
    True,
    {"convention": "quat"},
    "TODO: x",
    -0.0,
]


def _paths(node, prefix=()):
    """Every (path to a value) in a YAML document."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*prefix, i))


def _mutate(doc, path, how: str, value):
    if not path:
        return value
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    key = path[-1]
    if how == "delete":
        del parent[key]
    elif how == "rename" and isinstance(parent, dict):
        parent[f"{key}x"] = parent.pop(key)
    else:
        parent[key] = value
    return doc


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    contract=st.sampled_from(CONTRACTS),
    pick=st.integers(min_value=0, max_value=10**6),
    how=st.sampled_from(["set", "delete", "rename"]),
    value=st.sampled_from(ODD_VALUES),
)
def test_mutated_contracts_fail_with_issues_never_a_traceback(contract, pick, how, value):
    doc = yaml.safe_load(contract.read_text())
    paths = list(_paths(doc))[1:]
    doc = _mutate(doc, paths[pick % len(paths)], how, value)
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    try:
        parse_contract_text(text, str(contract), contract.parent)
    except ContractError as e:
        assert e.issues and all(str(i).startswith(str(contract)) for i in e.issues)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(text=st.text(max_size=400))
def test_arbitrary_text_is_a_contract_or_a_contract_error(text):
    try:
        parse_contract_text(text, "fuzz.yaml", Path("."))
    except ContractError as e:
        assert e.issues


# --- byte flips in the readers -----------------------------------------------------------------------------


@contextmanager
def _limit(seconds: int):
    def boom(*_):
        raise TimeoutError(f"a damaged file took over {seconds} s: the reader hangs")

    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _flips(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.choice([1, 2, 8, 64])):
        i = rng.randrange(len(b))
        b[i] = rng.randrange(256)
    if rng.random() < 0.2:
        b = b[: rng.randrange(len(b))]  # and sometimes a truncation
    return bytes(b)


def _read_all(fmt: str, path: Path) -> None:
    """List and read every episode the way pass 1 does; a damaged file may only yield errors."""
    from adapters import rlds, ros
    from adapters.types import AdapterError, FieldRequest, ReadOptions, StreamRequest

    try:
        if fmt == "rlds":
            refs = rlds.episodes(path)
            req = [StreamRequest("steps/observation/state", (FieldRequest("s", "", indices=(0, 1, 2)),))]
            for r in refs:
                rlds.read(r, req, ReadOptions(control_hz=5.0))
        else:
            refs = ros.episodes(path, fmt)
            req = [StreamRequest("/joint_states", (FieldRequest("q", "position", indices=(0, 1)),))]
            for r in refs:
                ros.read(r, req, ReadOptions(control_hz=25.0))
    except AdapterError:
        pass  # a one-line, structured refusal is the contract's outcome


@pytest.fixture(scope="module")
def small_files(tmp_path_factory, shared_data):
    import shutil

    from adapters.tfrecord import list_records, read_record, write_records
    from dataengine.synth import SynthConfig, write_synthetic

    d = tmp_path_factory.mktemp("fuzz")
    write_synthetic(
        d / "ros1", SynthConfig(fmt="ros1", episodes=1, seed=1, duration_s=2, width=32, height=32)
    )
    write_synthetic(
        d / "mcap", SynthConfig(fmt="ros2-mcap", episodes=1, seed=1, duration_s=2, width=32, height=32)
    )
    bridge = shared_data / "rlds/octo_bridge_debug/bridge_dataset/1.0.0"
    r = d / "rlds" / "bridge_dataset" / "1.0.0"
    r.mkdir(parents=True)
    for f in ("features.json", "dataset_info.json"):
        shutil.copy(bridge / f, r / f)
    src = bridge / "bridge_dataset-train.tfrecord-00000-of-00001"
    spans, _ = list_records(src)
    write_records(
        r / "bridge_dataset-train.tfrecord-00000-of-00001", [read_record(src, s) for s in spans[:2]]
    )
    return {
        "ros1": next((d / "ros1" / "source").glob("*.bag")),
        "ros2-mcap": next((d / "mcap" / "source").glob("episode_*/*.mcap")),
        "rlds": r / "bridge_dataset-train.tfrecord-00000-of-00001",
    }


@pytest.mark.parametrize("fmt", ["ros1", "ros2-mcap", "rlds"])
def test_byte_flips_never_raise_out_of_a_reader_nor_hang(small_files, fmt, tmp_path):
    original = small_files[fmt]
    data = original.read_bytes()
    rng = random.Random(hash(fmt) % 1000)
    for case in range(25):
        if fmt == "rlds":
            d = tmp_path / f"c{case}" / "bridge_dataset" / "1.0.0"
            d.mkdir(parents=True)
            for f in original.parent.iterdir():
                (d / f.name).write_bytes(f.read_bytes())
            (d / original.name).write_bytes(_flips(data, rng))
            target = d
        elif fmt == "ros2-mcap":
            d = tmp_path / f"c{case}"
            d.mkdir()
            for f in original.parent.iterdir():
                (d / f.name).write_bytes(f.read_bytes())
            (d / original.name).write_bytes(_flips(data, rng))
            target = d
        else:
            target = tmp_path / f"c{case}.bag"
            target.write_bytes(_flips(data, rng))
        with _limit(20):
            _read_all("ros2-mcap" if fmt == "ros2-mcap" else fmt, target)
