"""The model document is in the repository and every citation of it names a section it has."""
from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CITING = [ROOT / "README.md", *sorted((ROOT / "src").rglob("*.py")), *sorted((ROOT / "tests").rglob("*.py")),
          *sorted((ROOT / "examples").glob("*.toml"))]


def test_citations_name_existing_sections():
    sections = {int(m) for m in re.findall(r"^## (\d+)\. ", (ROOT / "docs/physics.md").read_text(), re.M)}
    assert sections == set(range(1, 9))
    cited = 0
    for path in CITING:
        text = path.read_text()
        assert "PHYSICS" + ".md" not in text, path  # the old name of a file never shipped
        for m in re.finditer(r"docs/physics\.md,? (?:sections? )?((?:\d+(?:-\d+)?(?:, | and )?)+)", text):
            for n in re.findall(r"\d+", m.group(1)):
                assert int(n) in sections, (path, m.group(0))
                cited += 1
    assert cited >= 30


def test_license_is_mit():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the granfrag developers" in text
