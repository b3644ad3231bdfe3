"""FK throughput: pinocchio (the engine's path) vs yourdfpy per configuration, same URDF, same configs.

Prints the ratio measured in this run; no absolute claim is made.
"""

import time

import numpy as np
import yourdfpy

from dataengine.core.kinematics import KinematicModel, resolve_urdf

N = 2000


def main() -> None:
    path = resolve_urdf("example-robot-data://panda_description/urdf/panda.urdf")
    km = KinematicModel(path)
    yd = yourdfpy.URDF.load(
        str(path), load_meshes=False, build_collision_scene_graph=False, load_collision_meshes=False
    )
    names = list(yd.actuated_joint_names)
    qs = np.random.default_rng(0).uniform(-1, 1, (N, len(names))) * 0.5
    t = time.perf_counter()
    pin_out = km.fk_frame(names, qs, "panda_hand")
    t_pin = time.perf_counter() - t
    n_ref = N // 10  # yourdfpy is slow; time a tenth and scale
    t = time.perf_counter()
    for k in range(n_ref):
        yd.update_cfg(qs[k])
        ref = yd.get_transform(frame_to="panda_hand", frame_from=yd.base_link)
    t_yd = (time.perf_counter() - t) * (N / n_ref)
    assert np.abs(pin_out[n_ref - 1] - ref).max() < 1e-9
    print(
        f"FK panda_hand, {N} configs: pinocchio {t_pin * 1e3:.1f} ms, yourdfpy {t_yd * 1e3:.0f} ms "
        f"(extrapolated from {n_ref}); ratio {t_yd / t_pin:.0f}x"
    )


if __name__ == "__main__":
    main()
