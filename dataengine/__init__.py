"""The MM-ABC data engine.

It turns heterogeneous robot demonstrations into one masked 80-D canonical corpus. A declarative frame
contract per source says what every field means; the engine syncs streams to the control clock,
canonicalises units, rotations, frames, TCPs and grippers (with pinocchio FK where asked), filters in
Tiers 0-3, records every decision in a manifest (pass 1) and only then writes a LeRobot-v3-compatible
dataset (pass 2). This package also owns the adapter registry, statistics, the CapNorm mixture, the CLI,
the rerun view, the training loader and the synthetic sources with ground truth.
"""

__version__ = "0.1.0"
