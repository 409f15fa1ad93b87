"""What a scenario will cost, estimated before anything is built, and the limits it must respect.

:func:`estimate` gives the element, bond and sample counts and the memory of a run from the keys
alone, in floating point (so an absurd value gives an absurd estimate, never an overflow or a
huge allocation).  The elements of a grain are counted as the lattice's packing fraction times
(R/r)^3 (hcp and fcc 0.7405, cubic 0.5236; the lattice filling is exact in the limit of large
R/r), each element with 6 bonds in a close-packed lattice and 3 in a cubic one, shared by two
(half of 12 and 6 neighbours).  The memory per element and bond covers the state arrays, the
neighbour list, the builder's temporaries and the output buffers; the recorder also keeps each
grain's history at every sample and a copy of the bed at every snapshot.

:func:`budget_problems` refuses a scenario, naming the figures, when

* its estimated memory exceeds ``max_memory`` (default :data:`DEFAULT_MAX_MEMORY`, 16 GiB;
  ``granfrag run/validate --max-memory GIB`` raises it);
* a random or poured packing asks for more than :data:`MAX_RSA_GRAINS` grains (random sequential
  addition costs O(N^2) trials: use ``packing.kind = "lattice"``);
* the run (or the settling of a poured packing) needs more than :data:`MAX_STEPS` time steps,
  or the recorder more than :data:`MAX_SAMPLES` samples; an output interval is shorter than dt.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .schema import Scenario

DEFAULT_MAX_MEMORY = 16 * 2 ** 30   # bytes
BYTES_PER_ELEMENT = 2000            # state, walls' histories, neighbour list, builder, outputs
BYTES_PER_BOND = 400                # state, bond lookup, builder
BYTES_PER_GRAIN = 400               # packing, grain records, fragment analysis
MAX_RSA_GRAINS = 50_000
MAX_STEPS = 1.0e12
MAX_SAMPLES = 1.0e7

LATTICE_FRACTION = {"hcp": math.pi / (3.0 * math.sqrt(2.0)), "fcc": math.pi / (3.0 * math.sqrt(2.0)),
                    "cubic": math.pi / 6.0}
BONDS_PER_ELEMENT = {"hcp": 6.0, "fcc": 6.0, "cubic": 3.0}


@dataclass(frozen=True)
class Estimate:
    """Counts and memory of a run, estimated from its keys (floats: they may be huge or inf)."""

    elements_per_grain: float
    elements: float
    bonds: float
    samples: float
    bed_memory: float       # bytes: state, neighbour list, builder, frames
    history_memory: float   # bytes: the recorder's per-sample grain histories and snapshots

    @property
    def memory(self) -> float:
        return self.bed_memory + self.history_memory

    def describe(self) -> str:
        return (f"about {self.elements:.3g} elements ({self.elements_per_grain:.3g} per grain) and "
                f"{self.bonds:.3g} bonds, {self.memory / 2 ** 30:.3g} GiB of memory")


def estimate(scn: Scenario) -> Estimate:
    """The :class:`Estimate` of ``scn`` (module docstring)."""
    g = scn.grains
    ratio = g.radius / g.element_radius
    per_grain = max(1.0, LATTICE_FRACTION[g.lattice] * ratio ** 3)
    count = float(g.count)
    elements = count * per_grain
    bonds = elements * BONDS_PER_ELEMENT[g.lattice]
    samples = scn.run.duration / scn.series_interval + 2.0
    snapshots = len(scn.snapshot_times) if "figures" in scn.output.outputs else 0
    bed = elements * BYTES_PER_ELEMENT + bonds * BYTES_PER_BOND + count * BYTES_PER_GRAIN
    history = samples * (count * 16.0 + 200.0) + snapshots * elements * 32.0
    return Estimate(per_grain, elements, bonds, samples, bed, history)


def budget_problems(scn: Scenario, max_memory: float | None = None) -> list[tuple]:
    """(key, value, rule) problems of ``scn`` against the limits (module docstring)."""
    limit = DEFAULT_MAX_MEMORY if max_memory is None else float(max_memory)
    est = estimate(scn)
    g, o = scn.grains, scn.output
    gib = f"above the limit of {limit / 2 ** 30:.3g} GiB (--max-memory raises it)"
    if not est.samples <= MAX_SAMPLES:
        return [("output.interval", o.interval,
                 f"{est.samples:.3g} samples over run.duration = {scn.run.duration:g} s: at most "
                 f"{MAX_SAMPLES:.3g}")]
    problems = []
    if not est.memory <= limit:
        if not est.bed_memory <= limit / 2 or not est.history_memory > est.bed_memory:
            if est.elements_per_grain * BYTES_PER_ELEMENT > limit / 4:
                key, value = "grains.element_radius", g.element_radius
                why = (f"a grain of R/r = {g.radius / g.element_radius:.3g} needs about "
                       f"{est.elements_per_grain:.3g} elements")
            else:
                key, value = "grains.count", g.count
                why = f"{g.count:.3g} grains"
            problems.append((key, value, f"{why}: the bed needs {est.describe()}, {gib}"))
        else:
            problems.append(("output.interval", o.interval,
                             f"{est.samples:.3g} samples of {g.count:.3g} grains' histories "
                             f"(and the snapshots) need {est.history_memory / 2 ** 30:.3g} GiB, "
                             f"{gib}"))
    if scn.packing.kind in ("random", "poured") and g.count > MAX_RSA_GRAINS:
        problems.append(("grains.count", g.count,
                         f"packing.kind = {scn.packing.kind!r} places grains by random sequential "
                         f"addition, whose trials grow as N^2: at most {MAX_RSA_GRAINS} grains; use "
                         "packing.kind = 'lattice'"))
    return problems


def step_problems(scn: Scenario, dt: float) -> list[tuple]:
    """Problems of the time step ``dt`` [s] (resolved from run.dt) against the run's keys."""
    problems = []
    if not (math.isfinite(dt) and dt > 0):
        return [("run.dt", scn.run.dt, f"the time step works out as {dt!r} s: the material and "
                                       "grain values are too large or too small to compute with")]
    steps = scn.run.duration / dt
    if not steps <= MAX_STEPS:
        problems.append(("run.duration", scn.run.duration,
                         f"needs {steps:.3g} time steps of run.dt = {dt:.3g} s, above the limit "
                         f"of {MAX_STEPS:.3g}"))
    if scn.packing.kind == "poured":  # the settling steps single spheres of the grain radius
        settle = scn.packing.settle_time / (dt * scn.grains.radius / scn.grains.element_radius)
        if not settle <= MAX_STEPS:
            problems.append(("packing.settle_time", scn.packing.settle_time,
                             f"needs about {settle:.3g} time steps to settle the grains, above "
                             f"the limit of {MAX_STEPS:.3g}"))
    o = scn.output
    for key, value in (("output.interval", o.interval), ("output.frame_interval", o.frame_interval),
                       ("output.checkpoint_interval", getattr(o, "checkpoint_interval", None))):
        if value is not None and value < dt * (1 - 1e-9):
            problems.append((key, value, f"must be >= the time step run.dt = {dt:.3g} s"))
    return problems
