"""Temporal semantics of actions on the control grid.

Canonical meaning: `action[t]` is the command that acts on the transition from state t to state t+1.
A source whose command takes effect `d` steps after it was recorded (a delayed controller) therefore
maps to `action[t] = recorded[t - d]`. Frames the shift leaves without a value are reported as invalid;
they are never filled.
"""

from __future__ import annotations

import numpy as np


def delay_to_steps(
    control_hz: float, steps: int | None = None, seconds: float | None = None, tolerance: float = 1e-6
) -> int:
    """A delay given in steps or seconds, as whole control steps.

    A seconds value that is not a whole number of steps is refused: rounding it would silently shift the
    action by up to half a step; such delays belong in sync, as a timestamp offset (see `delay_ns`).
    """
    if steps is not None and seconds is not None:
        raise ValueError("give the delay in steps or in seconds, not both")
    if seconds is None:
        return int(steps or 0)
    k = seconds * control_hz
    if abs(k - round(k)) > tolerance:
        raise ValueError(
            f"delay {seconds} s is {k:.4f} steps at {control_hz} Hz, not a whole number of steps"
        )
    return int(round(k))


def delay_ns(seconds: float) -> int:
    """A delay in seconds as an integer nanosecond timestamp offset."""
    return int(round(seconds * 1e9))


def apply_delay(recorded: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """`action[t] = recorded[t - steps]`; returns (shifted values, valid per frame).

    Positive steps: the command acted later than it was logged. Negative: it was logged after it acted.
    """
    x = np.asarray(recorded, dtype=np.float64)
    n = len(x)
    out = np.full_like(x, np.nan)
    valid = np.zeros(n, dtype=bool)
    if steps >= 0:
        if steps < n:
            out[steps:] = x[: n - steps]
            valid[steps:] = True
    else:
        k = -steps
        if k < n:
            out[: n - k] = x[k:]
            valid[: n - k] = True
    return out, valid


def action_from_next_state(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For sources with no action stream: `action[t] = state[t + 1]`; the last frame has no action."""
    return apply_delay(state, -1)
