import copy
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from dataengine.base.errors import LayoutError
from dataengine.base.paths import canonical_layout_path
from dataengine.core.layout import canonical_layout, parse_layout

# DESIGN.md's table, written out independently of contracts/canonical80.yaml
EXPECTED = [
    ("left.joints", 0, 7),
    ("left.eef_pos", 7, 10),
    ("left.eef_rot6d", 10, 16),
    ("left.gripper", 16, 17),
    ("left.hand", 17, 29),
    ("right.joints", 29, 36),
    ("right.eef_pos", 36, 39),
    ("right.eef_rot6d", 39, 45),
    ("right.gripper", 45, 46),
    ("right.hand", 46, 58),
    ("body.base_vel", 58, 61),
    ("body.base_pose", 61, 64),
    ("body.torso", 64, 68),
    ("body.lift", 68, 69),
    ("body.head", 69, 72),
    ("body.aux", 72, 80),
]


def test_layout_matches_design_table():
    lay = canonical_layout()
    assert lay.dims == 80
    assert [(s.name, s.start, s.stop) for s in lay.segments] == EXPECTED
    assert lay.blocks == {"left": 29, "right": 29, "body": 22}


def test_slices_and_masks():
    lay = canonical_layout()
    x = np.arange(80)
    assert x[lay.slice("right.eef_rot6d")].tolist() == list(range(39, 45))
    m = lay.mask("left.gripper", "body.base_vel")
    assert np.flatnonzero(m).tolist() == [16, 58, 59, 60]
    assert lay.group_slice("right") == slice(29, 58)
    assert lay.group_mask("left", "body").sum() == 51
    assert (lay.group_mask("left") ^ lay.group_mask("right") ^ lay.group_mask("body")).all()
    names = lay.slot_names()
    assert len(names) == 80 and names[58:61] == ["body.base_vel.vx", "body.base_vel.vy", "body.base_vel.wz"]
    assert lay.slot_units()[61:64] == ["m", "m", "rad"]
    with pytest.raises(KeyError, match="unknown canonical segment"):
        lay.segment("left.elbow")


def _doc():
    return yaml.safe_load(canonical_layout_path().read_text())


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d["segments"][4].update(start=16), "overlapping segments at dims \\[16\\]"),
        (lambda d: d["segments"].pop(), "dims not covered by any segment"),
        (lambda d: d["blocks"].update(left=30), "group left spans 29 dims, `blocks` says 30"),
        (lambda d: d["segments"][0].update(kind="elbow"), "unknown kind 'elbow'"),
        (lambda d: d["segments"][0].update(group="body"), "name must start with its group"),
        (lambda d: d["segments"][10].update(unit=["m/s", "m/s"]), "one entry per slot"),
    ],
)
def test_layout_validation_rejects_broken_files(mutate, message):
    d = copy.deepcopy(_doc())
    mutate(d)
    with pytest.raises(LayoutError, match=message):
        parse_layout(d, "broken.yaml")


def test_layout_group_must_be_contiguous():
    d = copy.deepcopy(_doc())
    # swap the right gripper with body.lift's group position: right block no longer contiguous
    seg = {s["name"]: s for s in d["segments"]}
    seg["right.hand"].update(stop=57)
    seg["right.gripper"].update(start=57, stop=58)
    seg["right.hand"].update(start=45, stop=57)
    seg["right.gripper"].update(start=45, stop=46)
    seg["right.hand"].update(start=46, stop=58)
    parse_layout(d)  # restored: valid
    seg["body.base_vel"].update(group="right", name="right.base_vel")
    with pytest.raises(LayoutError, match="group right spans"):
        parse_layout(d)


def test_cli_layout_json():
    r = subprocess.run(
        [sys.executable, "-m", "dataengine.cli", "layout", "--json"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["dims"] == 80
    assert [(s["name"], s["start"], s["stop"]) for s in doc["segments"]] == EXPECTED
    assert sum(s["size"] for s in doc["segments"]) == 80
