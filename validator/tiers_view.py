"""The quality thresholds a dataset was written with, read as data from meta/canonical.json (the profile's
`thresholds`, i.e. the contract's `tiers:` over the engine's defaults), so that the motion checks here judge
what the engine judged with the same numbers: a contract that retunes or switches off a detector does not
make its own output fail validation. Datasets that carry no thresholds get the engine's defaults.

Each engine detector that has a counterpart here is listed in COUNTERPARTS: `tiers.disable: [t1_spike]` skips
`values.spike`, and the report says why."""

from __future__ import annotations

from dataclasses import dataclass, field

COUNTERPARTS = {
    "t1_frozen": "values.state_frozen",
    "t1_spike": "values.spike",
    "t1_action_frozen": "values.action_frozen",
    "t1_action_lag": "values.action_lag",
    "t1_joint_target_swap": "values.action_swap",
    "t1_action_scale": "values.action_scale",
    "t1_joint_limits": "contract.joint_limits",
    "t0_camera_black": "video.black",
    "t0_camera_frozen": "video.frozen",
}


@dataclass(frozen=True)
class Thresholds:
    frozen_max_s: float = 2.0
    spike_factor: float = 20.0
    spike_min: float = 0.05
    spike_range_fraction: float = 0.05
    action_lag_frames: int = 3
    joint_limit_tol_rad: float = 1e-3
    stationary_joint_eps_rad: float = 0.005
    stationary_eef_eps_m: float = 0.002
    action_scale_ratio_max: float = 20.0
    action_scale_min_span: float = 0.1
    disable: frozenset[str] = field(default_factory=frozenset)

    def skipped(self) -> dict[str, str]:
        """Validator check -> why it is skipped, for the detectors the contract switched off."""
        return {
            COUNTERPARTS[d]: f"the contract switches off its engine detector {d} (tiers.disable)"
            for d in sorted(self.disable)
            if d in COUNTERPARTS
        }


def thresholds_of(profile: dict | None) -> Thresholds:
    got = (profile or {}).get("thresholds") or {}
    known = {k: got[k] for k in Thresholds.__dataclass_fields__ if k in got and k != "disable"}
    return Thresholds(**known, disable=frozenset(got.get("disable") or ()))
