"""A LeRobot feature named by `field_descriptions` (AgiBot World 2026: named blocks whose positions change
from archive to archive) is read by block names, and the contract language around it: velocities by
name, a differential base's one forward speed, corpus sources given as globs."""

import pytest
import yaml

from adapters.lerobot import described_names, feature_names
from dataengine.base.errors import ContractError
from dataengine.base.paths import contracts_dir
from dataengine.contract import check_contract_file

AGIBOT_2026 = contracts_dir() / "corpus" / "agibot_world_2026_v21.yaml"


def test_blocks_name_their_values_by_list_or_half_open_pair():
    blocks = {
        "state/left_effector/position": {"dimensions": 1, "indices": [0]},
        "state/end/position": {"dimensions": 6, "indices": [2, 8]},  # a [start, end) pair
        "state/end/wrench": {"dimensions": 0, "indices": []},  # zero-width: names nothing
        "state/head/position": {"dimensions": 2, "indices": "8:10"},
        "state/right_effector/position": {"dimensions": 1, "indices": [1]},
    }
    names = described_names(blocks, 11)
    assert names[:3] == [
        "state/left_effector/position[0]",
        "state/right_effector/position[0]",
        "state/end/position[0]",
    ]
    assert names[7] == "state/end/position[5]" and names[8:10] == [
        "state/head/position[0]",
        "state/head/position[1]",
    ]
    assert names[10] == "[10]"  # a value no block describes keeps its position only
    # a two-value block listed by its two positions is a list, not a pair
    assert described_names({"b": {"dimensions": 2, "indices": [3, 4]}}, 5)[3:] == ["b[0]", "b[1]"]
    assert described_names({"b": {"dimensions": 2, "indices": [1, 3]}}, 5)[1:3] == ["b[0]", "b[1]"]


@pytest.mark.parametrize(
    "blocks, width, message",
    [
        (
            {"a": {"dimensions": 3, "indices": [0, 3]}, "b": {"dimensions": 1, "indices": [2]}},
            4,
            "'b' and 'a' both claim value 2",
        ),
        ({"a": {"dimensions": 2, "indices": [4, 6]}}, 5, "index 5 is outside the feature's 5 values"),
        ({"a": {"dimensions": 3, "indices": [0, 1]}}, 5, "do not give its 3 dimensions"),
        ({"a": {"dimensions": 1, "indices": "x"}}, 5, "not a list of integers"),
    ],
)
def test_a_map_that_does_not_fit_its_feature_is_refused(blocks, width, message):
    with pytest.raises(ValueError, match=message):
        described_names(blocks, width)


def test_field_descriptions_take_precedence_over_null_names():
    feat = {"shape": [2], "names": None, "field_descriptions": {"g": {"dimensions": 2, "indices": [0, 1]}}}
    assert feature_names(feat) == ["g[0]", "g[1]"]
    assert feature_names({"shape": [2], "names": ["a", "b"]}) == ["a", "b"]


def test_the_shipped_agibot_2026_contract_checks(tmp_path):
    assert check_contract_file(AGIBOT_2026) == []
    doc = yaml.safe_load(AGIBOT_2026.read_text())
    doc["source"]["robot"]["base"] = "omni"  # one forward speed would invent the sideways one
    bad = tmp_path / "omni.yaml"
    bad.write_text(yaml.safe_dump(doc, sort_keys=False))
    (issue,) = check_contract_file(bad)
    assert issue.field.endswith(".linear") and "differential base's forward speed" in issue.message
    doc["source"]["robot"]["base"] = "differential"
    f = next(f for f in doc["fields"] if f["name"] == "left_q")
    f["velocity"]["indices"] = [58, 59, 60, 61, 62, 63, 64]  # both kinds of selection at once
    bad.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert any("by `names` or by `indices`" in i.message for i in check_contract_file(bad))
    del f["velocity"]["indices"]
    f["velocity"]["names"] = f["velocity"]["names"][:6]
    bad.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert any("velocity.names has 6 entries for 7 joints" in i.message for i in check_contract_file(bad))


def test_corpus_sources_may_be_globs(tmp_path):
    from dataengine.corpus.spec import load_corpus

    for shard in ("0_1", "2_3"):
        (tmp_path / "data" / "task_1" / shard).mkdir(parents=True)
    spec = tmp_path / "c.yaml"
    spec.write_text(
        f"name: c\noutput: out\nprofiles:\n  - {{contract: {AGIBOT_2026}, sources: [data/task_*/*_*]}}\n"
    )
    lc = load_corpus(spec)
    assert [p.name for p in lc.sources(lc.spec.profiles[0])] == ["0_1", "2_3"]
    spec.write_text(spec.read_text().replace("data/task_*", "data/nothing_*"))
    with pytest.raises(ContractError, match=r"no such source: .*nothing_\*"):
        load_corpus(spec)


def test_sidecars_are_for_hdf5_and_mcap_and_name_only_their_fields(tmp_path, shared_data):
    """`shared_data`: the contract's URDF is the AgiBot G1's in ../shared/data (skipped without it)."""
    doc = yaml.safe_load((contracts_dir() / "corpus" / "agibot_world_beta_h5.yaml").read_text())
    assert check_contract_file(contracts_dir() / "corpus" / "agibot_world_beta_h5.yaml") == []
    cases = [
        ({"videos": "../{task}/{episode}/{camera}.mp4"}, "unknown field(s) camera"),
        ({"videos": "../{task}/{episode}/head.mp4"}, "needs {video_key}"),
    ]
    for sidecars, message in cases:
        doc["source"]["sidecars"] = sidecars
        p = tmp_path / "c.yaml"
        p.write_text(yaml.safe_dump(doc, sort_keys=False))
        assert any(message in i.message for i in check_contract_file(p)), (sidecars, check_contract_file(p))
    lerobot = yaml.safe_load(AGIBOT_2026.read_text())
    lerobot["source"]["sidecars"] = {"metadata": "x.json"}
    p.write_text(yaml.safe_dump(lerobot, sort_keys=False))
    assert any("sidecars are for HDF5 and MCAP sources" in i.message for i in check_contract_file(p))
    doc["source"]["sidecars"] = {"topics": "annotation.mcap"}  # another MCAP file: for MCAP sources only
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    assert any("sidecars.topics is for MCAP sources" in i.message for i in check_contract_file(p))
    raw = yaml.safe_load((contracts_dir() / "corpus" / "abc130k_raw_mcap.yaml").read_text())
    raw["source"]["sidecars"] = {"topics": "annotation.mcap", "metadata": "task.json"}
    p.write_text(yaml.safe_dump(raw, sort_keys=False))
    assert any("an MCAP source's sidecars are `topics`" in i.message for i in check_contract_file(p))
