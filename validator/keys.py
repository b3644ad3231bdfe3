"""Which features of a LeRobot dataset someone else wrote are its state and its action, for the motion
checks (frozen, spike, constant, action frozen). LeRobot's own names are `observation.state` and `action`;
other writers choose theirs (`state`, `actions`, `observation.joint_positions`). The user names them
(`--state-key`, `--action-key`), or they are proposed from the features' names and shapes, and the report
says which were used and why."""

from __future__ import annotations

import re
from dataclasses import dataclass

INDEX = ("timestamp", "frame_index", "episode_index", "index", "task_index")

# (what the name looks like, the rule as the report states it), best first: the first rule any float
# vector feature matches gives the keys, every feature it matches (two `*.state` halves concatenated)
STATE_RULES = (
    (re.compile(r"observation\.state"), "LeRobot's name"),
    (re.compile(r"state"), "no observation.state; the float vector named state"),
    (re.compile(r".+\.state|observation\.state\..+"), "no observation.state; float vectors named *.state"),
    (re.compile(r"observation\..*joint.*pos.*"), "no observation.state; joint positions"),
    (re.compile(r"observation\..*joint.*"), "no observation.state; float vectors named observation.*joint*"),
)
ACTION_RULES = (
    (re.compile(r"action"), "LeRobot's name"),
    (re.compile(r"actions"), "no action; the float vector named actions"),
    (re.compile(r".+\.actions?|actions?\..+"), "no action; float vectors named *.action"),
)


@dataclass(frozen=True)
class MotionKeys:
    state: tuple[str, ...]
    action: tuple[str, ...]
    why: str = ""  # a report note where the keys are not LeRobot's own names

    @staticmethod
    def missing(role: str) -> str:
        """The skip reason of a check that needs the state or the action, where neither rule nor user gave it."""
        names = "observation.state, state, *.state or observation.*joint*"
        if role == "action":
            names = "action, actions or *.action"
        return f"no {role} feature: no float vector named {names} (--{role}-key names one)"


def vectors(features: dict) -> list[str]:
    """Float features of one axis: the candidates (not the index columns, images or strings)."""
    return sorted(
        k
        for k, f in features.items()
        if isinstance(f, dict)
        and k not in INDEX
        and str(f.get("dtype", "")).startswith("float")
        and isinstance(f.get("shape"), list)
        and len(f["shape"]) == 1
    )


def _propose(candidates: list[str], rules) -> tuple[tuple[str, ...], str]:
    for pattern, rule in rules:
        hit = tuple(k for k in candidates if pattern.fullmatch(k))
        if hit:
            return hit, rule
    return (), ""


def choose(features: dict, state: list[str] | None = None, action: list[str] | None = None) -> MotionKeys:
    """The keys the user gave (each must be a float vector feature, else ValueError naming the choices),
    or those proposed by the first rule their names match."""
    floats = vectors(features)
    for role, given in (("state", state), ("action", action)):
        for k in given or []:
            if k not in floats:
                raise ValueError(
                    f"--{role}-key {k}: not a float vector feature of meta/info.json "
                    f"(those are: {', '.join(floats) or 'none'})"
                )
    s, s_rule = (tuple(state), "as --state-key says") if state else _propose(floats, STATE_RULES)
    a, a_rule = (tuple(action), "as --action-key says") if action else _propose(floats, ACTION_RULES)
    parts = []
    if s and s != ("observation.state",):
        parts.append(f"the state from {' + '.join(s)} ({s_rule})")
    if a and a != ("action",):
        parts.append(f"the action from {' + '.join(a)} ({a_rule})")
    why = (
        f"the motion checks read {' and '.join(parts)}; --state-key, --action-key name others"
        if parts
        else ""
    )
    return MotionKeys(s, a, why)
