"""The CLI's rich consoles. On a terminal: styled and wrapped to its width. Anywhere else (a pipe, a log
file, CI): one line per message and tables at their natural width, so a path, a number or a topic name is
never split, whatever COLUMNS says."""

from __future__ import annotations

import sys

from rich.console import Console
from rich.rule import Rule

# Wide enough for any table row we print; plain messages are never wrapped at all (soft_wrap).
LOG_WIDTH = 100_000
RULE_WIDTH = 100  # a section rule in a log: a line, not LOG_WIDTH characters


class LogConsole(Console):
    """A console for logs: no wrapping, and rules of a fixed width."""

    def rule(self, title="", *, characters="─", style="rule.line", align="center") -> None:
        self.print(Rule(title, characters=characters, style=style, align=align), width=RULE_WIDTH)


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # a closed or replaced stream
        return False


def console(stderr: bool = False) -> Console:
    if _isatty(sys.stderr if stderr else sys.stdout):
        return Console(stderr=stderr)
    return LogConsole(stderr=stderr, width=LOG_WIDTH, soft_wrap=True)


def markup_mode():
    """typer's rich help and usage-error panels on a terminal; off one, click's plain text, whose error is
    one line (a rich panel wraps it to COLUMNS)."""
    return "rich" if _isatty(sys.stderr) else None
