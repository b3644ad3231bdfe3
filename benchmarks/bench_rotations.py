"""Rotation canonicalisation: the vectorised path vs a per-frame Python loop over scipy, same data.

The engine's hot paths must have no per-frame loops; this measures what that buys in this run.
"""

import time

import numpy as np
from scipy.spatial.transform import Rotation

from dataengine.core import rotations as R

N = 50_000


def main() -> None:
    q = Rotation.random(N, random_state=0).as_quat()
    conv = R.RotationConvention("quat", quat_order="xyzw")
    t = time.perf_counter()
    fast = R.to_canonical6d(R.quat_continuity(q), conv)
    t_vec = time.perf_counter() - t
    n_loop = N // 10
    t = time.perf_counter()
    slow = np.empty((n_loop, 6))
    for k in range(n_loop):
        m = Rotation.from_quat(q[k]).as_matrix()
        slow[k] = np.r_[m[:, 0], m[:, 1]]
    t_loop = (time.perf_counter() - t) * (N / n_loop)
    assert np.abs(fast[:n_loop] - slow).max() < 1e-12
    print(
        f"quat -> 6-D, {N} frames: vectorised {t_vec * 1e3:.1f} ms, per-frame loop {t_loop * 1e3:.0f} ms "
        f"(extrapolated from {n_loop}); ratio {t_loop / t_vec:.0f}x"
    )


if __name__ == "__main__":
    main()
