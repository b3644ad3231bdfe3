"""The math core and the canonical layout: rotations (every convention, 6-D), SE(3), units, grippers, action
timing, FK by joint name (pinocchio), exact quantiles, and the 80-D layout as data. Knows no contract."""
