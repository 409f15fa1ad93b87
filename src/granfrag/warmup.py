"""The first compile of the kernels: seen as its own phase, and shared between two processes.

numba compiles granfrag's kernels the first time they run and keeps them in the kernel cache
(:mod:`granfrag.kernel_cache`), once per installed version of the sources.  Most of that time
goes into the bond pass (``engine.bond_pass``: the lane items, the scalar units and the contact
pairs, three kernels that its parallel loop calls) and the gather (``engine.gather``), which the
step (``engine.integrator.advance``, which also makes a build's first force evaluation) calls
and links in (benchmarks/bench_compile.py measures it).  numba loads a cached kernel's machine code
when it compiles a caller, so the parts (:data:`_PARTS`) can be compiled in separate processes:
:func:`ensure_kernels` finds out whether the kernels are in the cache and, if not, compiles the
parts in two worker processes, each part as soon as those it loads are done; it shows this as
the phase "compiling the kernels", with each part's CPU time as it finishes.

A worker compiles a kernel by calling it once on a tiny system built for the purpose
(:func:`warmup_system`), with the types the step passes it: numba caches one machine code per
argument types, so the step finds it.  The bond pass's kernels are compiled from their
signatures instead, taken from zero-size stand-ins of the step's arguments
(:func:`pass_arguments`): they then start at once, beside the kernels that build a system.
"""
from __future__ import annotations

import multiprocessing
import os
from typing import Optional

#: Seconds the first compile usually takes on 2 cores (benchmarks/bench_compile.py, see
#: docs/speed.md "Compile time"): shown while it runs.  28 and 29 s at 02:00 UTC on 2026-12-25,
#: when the code before the laws were compiled once took 35-37 s
#: (benchmarks/measurements/issue31_compile_laws_once.json); this VM's speed varies over the day.
USUAL_SECONDS = 30
#: Environment variable that turns the warm-up off (``0``): kernels then compile as they run.
ENV = "GRANFRAG_WARMUP"


def warmup_system(first_forces: bool = False):
    """A tiny system with every kind of part the step has: two bonded grains of 13 elements in a
    cylinder on a floor, under a force-driven piston plate; forces left unevaluated unless
    ``first_forces``."""
    import numpy as np

    from .engine.builder import SystemBuilder
    from .geometry.grains import add_grains
    from .physics.bonds import BondLaw
    from .physics.contact import ContactLaw
    from .physics.materials import Material

    b = SystemBuilder(gravity=(0.0, 0.0, -9.81), contact=ContactLaw(restitution=0.5, friction=0.1))
    mat = b.add_material(Material(1e9, 0.2, 2500.0))
    law = BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                  tensile_strength=2.0, compressive_strength=6.0, cohesion=3.0)
    add_grains(b, np.array([[0.0, 0.0, 3.1e-3], [0.0, 0.0, 9.3e-3]]), 3e-3, 1e-3, mat, law, seed=1)
    steel = Material(200e9, 0.3, 7800.0)
    b.add_plane((0, 0, 0), (0, 0, 1), steel)
    b.add_cylinder(5e-3, steel)
    top = b.add_plane((0, 0, 12.5e-3), (0, 0, -1), steel)
    b.set_piston(top, 0.01, [0.0, 1e-4], [0.0, 10.0], mode="force")
    return b.build(dt="auto", first_forces=first_forces)


def pass_arguments():
    """Zero-size arguments of the bond pass's kernels with the numba types the step passes them
    (``Elements``, ``Bonds``, ``Clusters``, ``Simulation._contact_args`` and ``_pair_args``):
    (elements, bonds, layout, contact, pairs).  Made from the state classes alone, so no kernel
    runs and nothing compiles: the bond pass's parts need not wait for the builder's kernels
    (``tests/integration/test_warmup_coverage.py`` checks the types against a built system)."""
    import numpy as np

    from .engine.clusters import LANES
    from .engine.state import Bonds, Elements

    def rows(width=0):
        return np.zeros((0, width)) if width else np.zeros(0)

    def index():
        return np.zeros(0, dtype=np.int64)

    elements = Elements(rows(3), rows(3), rows(3), rows(), rows(), rows(), index(), index())
    layout = (index(), index(), index(), index(), index(), index(), LANES)
    contact = (np.zeros((1, 1)), np.zeros((1, 1)), 0.0, 0.0, 0, 0.0)
    # PairList's (i, j, history, force, nxf, power, incidence_start, incidence_pair, incidence_sign)
    pairs = (index(), index(), rows(3), rows(3), rows(3), rows(), index(), index(), rows())
    return elements.kernel_args(), Bonds.empty().kernel_args(), layout, contact, pairs


def _compile_by_signature(kernel, *args) -> None:
    from numba import typeof

    kernel.compile(tuple(typeof(a) for a in args))


def _compile_bond_lanes() -> None:
    import numpy as np

    from .engine.bond_pass import lane_item

    elements, bonds, layout, contact, _pairs = pass_arguments()
    block = np.empty(1)  # the item's blocks
    _compile_by_signature(lane_item, elements, bonds, layout, contact, 0.0, 0.0, np.int64(0),
                          np.int64(2), block, block, block)


def _compile_bond_units() -> None:
    import numpy as np

    from .engine.bond_pass import pair_share, scalar_units

    elements, bonds, layout, contact, pairs = pass_arguments()
    unit = np.int64(0)
    _compile_by_signature(scalar_units, elements, bonds, layout, contact, 0.0, 0.0, unit, unit)
    _compile_by_signature(pair_share, elements, contact, pairs, 0.0, unit, unit)


def _compile_bond_pass() -> None:
    from .engine.bond_pass import bond_forces

    _compile_by_signature(bond_forces, *pass_arguments(), 0.0, 0.0)


def _compile_builder() -> None:
    """The kernels that build a system (neighbour lists, clusters, walls within reach)."""
    warmup_system()


def _compile_gather() -> None:
    import numpy as np

    from .engine.gather import gather

    sim = warmup_system()
    el, w = sim.elements, sim.walls
    no_drift = el.x.shape[0] < 0  # a run-time bool, as the step passes it
    gather(el.kernel_args(), sim._pair_args(), w.kernel_args(), np.int64(0), sim.gravity,
           sim.local_damping, sim._contact_args(), sim.dt, 0.5 * sim.dt, no_drift,
           sim.pairs.reference_x)


def _compile_step_kernels() -> None:
    """The step's small kernels (``integrator.advance``'s and ``_evaluate_forces``'s, which call
    no pass, with the types ``advance`` passes them; h = dt = 0: nothing moves) and its sanity
    check's: the step's part waits for them, or it would compile them again itself."""
    import numpy as np

    from .engine.integrator import (_move_walls, _piston_half_kick, _wall_work, interpolate,
                                    kick_drift, two_largest_displacements)
    from .engine.wall_reach import moved_walls

    sim = warmup_system()
    el = sim.elements
    sim.largest_overlap()  # the step's sanity check
    walls, piston, io = sim.walls.kernel_args(), sim.piston.kernel_args(), sim._piston_io
    kick_drift(el.x, el.v, el.w, el.f, el.t, el.mass, el.inertia, 0.0, 0.0,
               sim.pairs.reference_x, el.v_pred, el.w_pred)
    two_largest_displacements(el.x, sim.pairs.reference_x)
    _move_walls(walls, piston, io, 0.0, 0.0)
    _piston_half_kick(walls, piston, io, 0.0)
    moved_walls(walls[0], walls[1], walls[2], walls[3], walls[14], float(sim.skin))
    _wall_work(el.x.shape[0], walls[0], walls[4], walls[10], walls[11], walls[12].copy(),
               np.int64(-1), 0.0)
    interpolate(piston[3], piston[4], 0.0)


def _compile_output_kernels() -> None:
    """The kernels that outputs, figures and the rigid settling of a bed call (nothing the step
    calls): compiled beside the gather and the step."""
    import numpy as np

    from .analysis.fragments import analyse_fragments
    from .engine.rigid import grain_momenta, rigid_update
    from .viz.render import downsample, render_spheres, view_basis

    sim = warmup_system()
    el = sim.elements
    sim.energies()
    analyse_fragments(sim)
    g = 2
    first, count = np.array([0, 13]), np.array([13, 13])
    eye = np.broadcast_to(np.eye(3), (g, 3, 3)).copy()
    zeros = np.zeros((g, 3))
    grain_momenta(el.x, el.v, el.w, el.mass, el.inertia, first, count, zeros.copy(),
                  zeros.copy(), zeros.copy())
    rigid_update(el.x, el.v, el.w, el.v_pred, el.w_pred, el.f, el.t, first, count, el.x.copy(),
                 zeros.copy(), zeros.copy(), zeros.copy(), eye, eye.copy(), np.ones(g), sim.dt,
                 0.1, sim.pairs.reference_x)
    # the figures' raster (viz/render.py), as a snapshot calls it
    image = render_spheres(el.x, el.radius, np.full((el.x.shape[0], 3), 0.5), view_basis(-60, 20),
                           (-6e-3, 6e-3, -1e-3, 13e-3), 2e-4)
    downsample(image, 2)


def _compile_step() -> None:
    sim = warmup_system()
    sim._step(2)  # integrator.advance, both passes from the cache


#: What the workers compile: each part with the parts whose kernels it loads from the cache
#: (they must be compiled first, or it would compile them again), in the order that finishes
#: soonest on two workers for the parts' measured CPU times (docs/speed.md, "Compile time";
#: benchmarks/measurements/issue31_compile_laws_once.json): the bond lanes (6-7 CPU s) then the
#: scalar units (3-4 s) on one worker, the builder's kernels (11-12 s) on the other, then the
#: bond pass's loop (4-5 s), the step's small kernels (5-6 s), the gather (4-5 s), and the
#: output kernels (7-9 s) beside the step (5 s), which waits for the passes and the small
#: kernels it links.  A build's first force evaluation is a call
#: of the step's kernel (``advance`` of no step), so the passes are linked into one kernel only.
_PARTS = {
    "bond lanes": (_compile_bond_lanes, ()),
    "builder": (_compile_builder, ()),
    "bond units": (_compile_bond_units, ()),
    "bond pass": (_compile_bond_pass, ("bond lanes", "bond units")),
    "step kernels": (_compile_step_kernels, ("builder",)),
    "gather": (_compile_gather, ("builder",)),
    "output kernels": (_compile_output_kernels, ("step kernels",)),
    "step": (_compile_step, ("bond pass", "gather", "step kernels")),
}


def _compile_part(name: str) -> tuple[str, float]:
    """Compile one part; returns its name and the CPU seconds it took in this worker."""
    import time

    start = time.process_time()
    _PARTS[name][0]()
    return name, time.process_time() - start


def _schedule(pool, workers: int, report) -> None:
    """Run every part of :data:`_PARTS` on ``pool``, at most ``workers`` at once, each as soon as
    the parts it depends on are done, the first listed first; ``report(name, cpu_seconds)``
    after each."""
    import time

    waiting = list(_PARTS)
    running = {}
    done = set()
    while waiting or running:
        for name in list(waiting):
            if len(running) >= workers:
                break
            if all(d in done for d in _PARTS[name][1]):
                waiting.remove(name)
                running[name] = pool.apply_async(_compile_part, (name,))
        if not running:
            raise RuntimeError(f"warm-up parts wait on parts that never run: {waiting}")
        finished = [n for n, r in running.items() if r.ready()]
        if not finished:
            time.sleep(0.05)
            continue
        for name in finished:
            _, cpu = running.pop(name).get()  # re-raises a worker's error
            done.add(name)
            report(name, cpu)


def kernels_cached() -> bool:
    """True when the step's kernels and the figures' raster are in the kernel cache for these
    sources (their numba index files exist and match the source files)."""
    from .engine.bond_pass import bond_forces, lane_item, pair_share, scalar_units
    from .engine.gather import gather, gather_range
    from .engine.integrator import advance
    from .viz.render import _block_means, _rasterise

    try:
        for kernel in (lane_item, scalar_units, pair_share, bond_forces, gather_range, gather,
                       advance, _rasterise, _block_means):
            if not kernel._cache._cache_file._load_index():  # {} when absent or stale
                return False
    except Exception:  # a numba without this layout: say nothing, compile as the kernels run
        return True
    return True


def ensure_kernels(progress=None, workers: int = 2) -> Optional[float]:
    """Compile the step's kernels into the cache if they are not there (module docstring), shown
    as the phase "compiling the kernels" of ``progress`` (a ProgressDisplay); returns the seconds
    it took, or None when the kernels were cached (or ``GRANFRAG_WARMUP=0``)."""
    import time

    if os.environ.get(ENV, "1") == "0" or kernels_cached():
        return None
    name = (f"compiling the kernels (once per installed version; usually about {USUAL_SECONDS} s "
            "on 2 cores)")
    start = time.perf_counter()
    phase = progress.phase(name) if progress is not None else None
    if phase is not None:
        phase.__enter__()
    try:
        context = multiprocessing.get_context("spawn")
        workers = max(1, min(workers, 2))
        finished = []

        def report(done: str, cpu: float) -> None:
            finished.append(f"{done} {cpu:.0f} s")
            if phase is not None:
                phase.update(fields={"compiled (CPU time)": ", ".join(finished)})

        with context.Pool(workers) as pool:
            _schedule(pool, workers, report)
    finally:
        if phase is not None:
            phase.__exit__(None, None, None)
    return time.perf_counter() - start


__all__ = ["ENV", "USUAL_SECONDS", "ensure_kernels", "kernels_cached", "warmup_system"]
