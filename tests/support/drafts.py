"""Filling a contract draft's TODOs the way its hints say: given answers first (what only the dataset's
docs know: a name, a rate), then each remaining TODO's first alternative, the draft's suggestion."""

from __future__ import annotations

import re

TODO = re.compile(r"'TODO: ((?:[^']|'')*)'")  # '' is a quote inside YAML's single quotes


def first_alternative(hint: str) -> str:
    """`rad (the values fit ...) | deg` -> rad; `20 (the joint states rate ...)` -> 20."""
    head = hint.split(" | ")[0].strip()
    return head.split(" (")[0].split(" ")[0]


def fill(text: str, answers: list[tuple[str, str]] = ()) -> str:
    """answers: (regex matched against the hint, value or a callable giving it); the first match wins."""
    body = text.split("\n", 2)[2] if text.startswith("#") else text  # the header explains TODOs

    def answer(m: re.Match) -> str:
        hint = m.group(1)
        for pat, val in answers:
            if re.search(pat, hint):
                return val() if callable(val) else val
        return first_alternative(hint)

    return text[: len(text) - len(body)] + TODO.sub(answer, body)
