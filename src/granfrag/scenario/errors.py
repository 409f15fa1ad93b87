"""The one error a scenario can raise: :class:`ScenarioError`, a list of ``key = value: rule`` lines."""
from __future__ import annotations

from pathlib import Path
from typing import Any

#: Marks a problem that has no value to show (a missing key, a rule between several keys).
MISSING = object()


def show(value) -> str:
    """A short printable form of a scenario value (long values are cut)."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "{" + ", ".join(sorted(value)) + "}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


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
            lines.append(f"  {key} = {show(value)}: {rule}" if value is not MISSING
                         else f"  {key}: {rule}")
        return "\n".join(lines)
