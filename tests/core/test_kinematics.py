"""Pinocchio FK (by joint name) against yourdfpy on real URDFs, and against the synthetic robot's own FK."""

import numpy as np
import pytest

from dataengine.base.errors import KinematicsError
from dataengine.core.kinematics import KinematicModel, inspect_urdf, resolve_urdf
from dataengine.synth import robot


def _yourdfpy(path):
    import yourdfpy

    return yourdfpy.URDF.load(
        str(path), load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False
    )


def _random_cfg(info, names, rng):
    vals = []
    for n in names:
        j = info.joints[n]
        lo = j.lower if j.lower is not None and j.type != "continuous" else -np.pi
        hi = j.upper if j.upper is not None and j.type != "continuous" else np.pi
        vals.append(rng.uniform(lo, hi))
    return np.array(vals)


def _cross_check(path, frames, n=25):
    km = KinematicModel(path)
    yd = _yourdfpy(path)
    names = list(yd.actuated_joint_names)  # yourdfpy excludes mimic joints; pinocchio derives them from ours
    rng = np.random.default_rng(7)
    qs = np.stack([_random_cfg(km.info, names, rng) for _ in range(n)])
    fk = km.fk(names, qs, frames)
    worst = 0.0
    for k in range(n):
        yd.update_cfg(qs[k])
        for f in frames:
            ref = yd.get_transform(frame_to=f, frame_from=yd.base_link)
            worst = max(worst, np.abs(fk[f][k] - ref).max())
    assert worst < 1e-9, f"pinocchio vs yourdfpy: {worst:.2e}"
    return km


def test_fk_matches_yourdfpy_piper(shared_data):
    _cross_check(shared_data / "urdf/piper/piper_description.urdf", ["link6", "link7", "link8"])


def test_fk_matches_yourdfpy_panda_with_mimic_finger(shared_data):
    km = _cross_check(
        shared_data / "urdf/panda/urdf/panda.urdf", ["panda_hand", "panda_leftfinger", "panda_rightfinger"]
    )
    assert km.nq == 9 and len(km.info.actuated) == 8  # the mimic finger is a joint in pinocchio


def test_fk_matches_yourdfpy_galaxea_r1(shared_data):
    _cross_check(shared_data / "urdf/galaxea_r1/r1_robot.urdf", ["left_arm_link6", "right_arm_link6"])


def test_fk_matches_yourdfpy_galaxea_r1pro_continuous_wheels(shared_data):
    path = shared_data / "urdf/galaxea_r1/r1pro.urdf"
    km = KinematicModel(path)
    assert km.nq == len(km.joint_names) + 3  # three continuous wheels take (cos, sin)
    info = inspect_urdf(path)
    wheels = [j.child for j in info.joints.values() if j.type == "continuous"]
    _cross_check(path, ["left_arm_link7", "right_arm_link7", *wheels])


def test_fk_on_example_robot_data_panda():
    path = resolve_urdf("example-robot-data://panda_description/urdf/panda.urdf")
    _cross_check(path, ["panda_hand"], n=10)


def test_fk_matches_synthetic_robot_ground_truth(tmp_path):
    p = tmp_path / "robot.urdf"
    p.write_text(robot.urdf_text())
    km = KinematicModel(p)
    q = np.random.default_rng(1).uniform(-1, 1, (50, 6))
    for arm in robot.ARMS:
        got = km.fk_frame(robot.joint_names(arm), q, f"{arm}_flange")
        want = robot.mount_transform(arm) @ robot.flange_in_arm_base(q)
        np.testing.assert_allclose(got, want, atol=1e-12)
    # the mimic finger follows its master with multiplier -1
    fk = km.fk(["left_finger_a_joint"], np.array([[0.03]]), ["left_finger_a", "left_finger_b"])
    a = np.linalg.inv(km.fk_frame([], np.zeros((1, 0)), "left_flange")[0]) @ fk["left_finger_a"][0]
    b = np.linalg.inv(km.fk_frame([], np.zeros((1, 0)), "left_flange")[0]) @ fk["left_finger_b"][0]
    np.testing.assert_allclose(a[:3, 3], [0.02, 0.03, 0], atol=1e-12)
    np.testing.assert_allclose(b[:3, 3], [0.02, -0.03, 0], atol=1e-12)


def test_unknown_names_and_missing_files_are_clear_errors(tmp_path):
    p = tmp_path / "robot.urdf"
    p.write_text(robot.urdf_text())
    km = KinematicModel(p)
    with pytest.raises(KinematicsError, match="joint 'left_joint9' is not in robot.urdf; did you mean"):
        km.q_batch(["left_joint9"], np.zeros((1, 1)))
    with pytest.raises(KinematicsError, match="frame 'left_flang' is not in robot.urdf; did you mean"):
        km.frame_id("left_flang")
    with pytest.raises(KinematicsError, match="URDF not found"):
        resolve_urdf("nope/robot.urdf", tmp_path)
    with pytest.raises(KinematicsError, match="URDF not found"):
        KinematicModel(tmp_path / "missing.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link></robot>")
    with pytest.raises(KinematicsError, match="cannot parse URDF .*bad.urdf: mismatched tag: line 1"):
        inspect_urdf(bad)
    bad.write_text('<robot name="x"><link/></robot>')  # well-formed, but a link without a name
    with pytest.raises(KinematicsError, match="cannot parse URDF .*bad.urdf: missing attribute 'name'"):
        inspect_urdf(bad)


@pytest.mark.slow
def test_urdf_inspection_is_cached_and_a_bad_entry_is_read_again(tmp_path):
    """A URDF read once is not read by yourdfpy again (its import is ~0.7 s of a small plan): a fresh
    process finds the same joints, links and limits without importing it; a corrupt entry is ignored."""
    import json
    import os
    import subprocess
    import sys

    urdf = tmp_path / "r.urdf"
    urdf.write_text(robot.urdf_text())
    env = dict(os.environ, DATAENGINE_CACHE_DIR=str(tmp_path / "cache"))
    probe = (
        "import sys, json; from dataengine.core.kinematics import inspect_urdf; i = inspect_urdf(sys.argv[1]); "
        "print(json.dumps([i.robot_name, i.base_link, sorted(i.joints), list(i.actuated), "
        "[(j.lower, j.upper, j.mimic_of) for j in i.joints.values()], 'yourdfpy' in sys.modules]))"
    )
    runs = [
        json.loads(
            subprocess.run(
                [sys.executable, "-c", probe, str(urdf)], env=env, capture_output=True, text=True, check=True
            ).stdout
        )
        for _ in range(2)
    ]
    assert runs[0][-1] is True and runs[1][-1] is False
    assert runs[0][:-1] == runs[1][:-1]
    (entry,) = (tmp_path / "cache" / "urdf_info").iterdir()
    entry.write_text("{ not json")
    again = json.loads(
        subprocess.run(
            [sys.executable, "-c", probe, str(urdf)], env=env, capture_output=True, text=True, check=True
        ).stdout
    )
    assert again[-1] is True and again[:-1] == runs[0][:-1]
