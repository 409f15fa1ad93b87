"""The planted physics errors of ``make mutants`` (tests/mutants.py, docs/mutants.md) still apply.

Each mutant replaces a text that must occur exactly once in its file; a refactoring that moves
or rewrites that text leaves the mutant unable to plant its error, and ``make mutants`` stops
before running any.  Checked here on every ``make test``, so that the list follows the code."""
from __future__ import annotations

import mutants


def test_every_mutant_finds_its_text_exactly_once():
    assert mutants.check_list(mutants.REPO, mutants.MUTANTS) == []
    assert len(mutants.MUTANTS) >= 32  # docs/mutants.md lists 32
