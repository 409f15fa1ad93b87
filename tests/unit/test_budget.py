"""The estimate made before building bounds what the built bed really holds.

For beds of R/r = 3 (13 hcp elements per grain) and R/r = 5 (57), the estimated element and bond
counts are at least the real ones (at most 2x the elements, 4x the bonds: the estimate ignores
the grain surface), and the estimated memory at least the
bytes of every array the built simulation holds (walked like a checkpoint walks it).
"""
from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

import granfrag as gf
from granfrag.scenario import parse_scenario
from granfrag.scenario.budget import DEFAULT_MAX_MEMORY, budget_problems, estimate
from scenarios import TINY_BED

RUN = """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 1.0]]
[run]
duration = 1e-4
"""


def _nbytes(obj, seen=None) -> int:
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes
    if dataclasses.is_dataclass(obj):
        return sum(_nbytes(getattr(obj, f.name), seen) for f in dataclasses.fields(obj))
    if isinstance(obj, (list, tuple)):
        return sum(_nbytes(v, seen) for v in obj)
    if hasattr(obj, "__dict__"):
        return sum(_nbytes(v, seen) for v in vars(obj).values())
    return 0


@pytest.mark.parametrize("element_radius, per_grain", [(1e-3, 13), (0.6e-3, 57)])
def test_estimate_bounds_the_built_bed(element_radius, per_grain):
    text = TINY_BED.replace("element_radius = 1e-3", f"element_radius = {element_radius}") + RUN
    scn = parse_scenario(tomllib.loads(text))
    sim = gf.build_simulation(scn).simulation
    est = estimate(scn)
    assert sim.elements.count == 4 * per_grain
    assert sim.elements.count <= est.elements <= 2 * sim.elements.count
    assert sim.bonds.count <= est.bonds <= 4 * sim.bonds.count  # surface grains have fewer
    assert _nbytes(sim) <= est.memory
    assert budget_problems(scn) == []
    assert budget_problems(scn, max_memory=_nbytes(sim) / 2)[0][0] in ("grains.count",
                                                                      "grains.element_radius")
    assert DEFAULT_MAX_MEMORY == 16 * 2 ** 30
