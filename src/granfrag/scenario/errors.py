"""The errors of a scenario: :class:`ScenarioError`, a list of ``key = value: rule`` lines, raised
before any work, and :class:`BedPreparationError`, a bed that could not be prepared as asked."""
from __future__ import annotations

from pathlib import Path
from typing import Any

#: Marks a problem that has no value to show (a missing key, a rule between several keys).
MISSING = object()


#: Longest excerpt of a value or key shown in a message (characters).
SHOW_CHARS = 60


def cut(text: str, limit: int = SHOW_CHARS) -> str:
    """``text`` cut to ``limit`` characters, saying how long it was."""
    return text if len(text) <= limit else f"{text[:limit - 3]}... ({len(text)} characters)"


def show(value) -> str:
    """A short printable form of a scenario value (long values are cut to an excerpt)."""
    if isinstance(value, dict):
        return cut("{" + ", ".join(sorted(map(str, value))) + "}")
    return cut(repr(value))


class ScenarioError(ValueError):
    """A scenario file that cannot be run; ``problems`` holds (key, value, rule) triples."""

    def __init__(self, problems: list[tuple[str, Any, str]], source: str | Path | None = None):
        self.problems = list(problems)
        self.source = None if source is None else str(source)
        super().__init__(self._text())

    def _text(self) -> str:
        head = f"invalid scenario {self.source}" if self.source else "invalid scenario"
        lines = [f"{head}: {len(self.problems)} problem{'s' if len(self.problems) != 1 else ''}"]
        for key, value, rule in self.problems:
            key, rule = cut(str(key), 2 * SHOW_CHARS), cut(str(rule), 8 * SHOW_CHARS)
            lines.append(f"  {key} = {show(value)}: {rule}" if value is not MISSING
                         else f"  {key}: {rule}")
        return "\n".join(lines)


class BedPreparationError(ValueError):
    """The bed could not be prepared as asked; ``key``, ``value``, ``rule`` say which setting to change."""

    def __init__(self, key: str, value, rule: str):
        self.key, self.value, self.rule = key, value, rule
        super().__init__(f"{key} = {value!r}: {rule}")
