"""The Simulation: the step loop around the compiled kernels, and read-back of the state.

``Simulation`` only sequences: it owns the state arrays, hands them to the compiled chunk
(:func:`~granfrag.engine.integrator.advance`) and rebuilds the neighbour list when asked;
:meth:`Simulation.run` steps it through the one loop of :mod:`granfrag.engine.loop`, which calls
observers between chunks.  Physics lives in the kernels, output in observers.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, Sequence

import numba
import numpy as np

from ..physics.bonds import MODE_NAMES, BondLaw
from ..physics.contact import ContactLaw
from ..physics.materials import Material, pair_tables
from .energies import energies
from .governor import ThreadGovernor
from .integrator import advance
from .loop import LoopResult, step_until
from .checkpoint import load_checkpoint, save_checkpoint
from .clusters import Clusters, cluster_layout
from .neighbours import PairList, bond_partners, build_pair_list
from .wall_reach import mark_near_walls
from .safety import largest_overlap
from .state import Bonds, Elements, Piston, Walls, undamped_kinds
from .timestep import TimeStepLimits, resolve_time_step, time_step_limits


#: Systems with fewer elements run their steps on one thread (:attr:`Simulation.serial_below`);
#: larger ones on one thread or all, whichever the :class:`~.governor.ThreadGovernor` measures
#: faster.  Each stage of a step is a parallel region whose fork-join costs microseconds on an
#: idle machine and up to a scheduler time slice on a busy one.  1000 until 2026-12-24 (on the
#: loaded machine of 2026-12-14 two threads did not beat one below it); with today's spin wait two
#: threads win idle down to 30 elements, and the paper's pour of 424 spheres took 9.7-10.9 s under
#: the governor against 13.8-14.0 s on one thread, 14.5-15.9 against 13.8-14.2 s busy
#: (benchmarks/measurements/issue31_small_systems_threads.json; docs/speed.md, "Threads on a busy
#: machine").  Smaller systems stay on one thread: the lab's grains of 57 elements run samples of a
#: few thousand steps, as long as the governor's first slices, and were not measured under it.
SERIAL_BELOW = 256


@contextmanager
def _threads_for(elements: int, serial_below: int):
    """Run the block on one thread when ``elements < serial_below``.  With numba's OpenMP or TBB
    layer a region on one thread runs in the calling thread, without waking the others.  The
    results are the same bits for any thread count, so this changes only the speed."""
    if elements >= serial_below:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


class SimulationError(RuntimeError):
    """The run became unphysical (NaN, an element lost, an overlap beyond bounds)."""


class Simulation:
    """A DEM system and its time integration.  Build one with
    :class:`~granfrag.engine.builder.SystemBuilder`, or from a scenario with
    :func:`granfrag.scenario.build_simulation`.

    Attributes
    ----------
    elements, bonds, walls, pairs, piston
        The state arrays (see :mod:`granfrag.engine.state`).
    time : float
        Simulated time [s].
    dt : float
        Time step [s].
    step_count : int
        Steps taken.
    serial_below : int
        Systems with fewer elements step on one thread, larger ones on the thread count measured
        faster (default :data:`SERIAL_BELOW`); 0: always numba's thread count, as set.
    """

    def __init__(self, elements: Elements, bonds: Bonds, walls: Walls, piston: Piston,
                 materials: list[Material], contact_law: ContactLaw, gravity: np.ndarray, dt,
                 skin: float, local_damping: float = 0.0, bond_laws: Sequence[BondLaw] = (),
                 max_overlap: float = 0.5, bounds=None, first_forces: bool = True):
        self.elements = elements
        self.bonds = bonds
        self.walls = walls
        self.piston = piston
        self.materials = materials
        self.contact_law = contact_law
        self.bond_laws = list(bond_laws)
        self.gravity = np.asarray(gravity, dtype=float)
        self.local_damping = float(local_damping)
        self.max_overlap = float(max_overlap)
        self.bounds = None if bounds is None else np.asarray(bounds, dtype=float).reshape(2, 3)
        self.contact_tables = pair_tables(materials)
        self.limits: TimeStepLimits = time_step_limits(
            elements.radius, elements.mass,
            [materials[m].young_modulus for m in elements.material],
            [materials[m].poisson_ratio for m in elements.material],
            bonds.i, bonds.j, bonds.kn, bonds.ks)
        self.dt = resolve_time_step(dt, self.limits)
        self.time = 0.0
        self.step_count = 0
        self.skin = skin
        self.broken_bond_count = 0
        self._counters = np.zeros(1, dtype=np.int64)
        self._piston_io = np.zeros(3)  # reaction [N], net force [N], work of the load [J]
        n = elements.count
        self._bond_lookup = bond_partners(n, bonds.i, bonds.j)
        self.clusters: Clusters = cluster_layout(n, bonds.i, bonds.j, bond_kind=bonds.kind,
                                                 lane_kind=undamped_kinds(bonds.constants))
        self.pairs: PairList = build_pair_list(elements.x, elements.radius, skin, self._bond_lookup)
        self._mark_near_walls()
        self._pending = False  # a step stopped after its drift for a neighbour rebuild
        self.serial_below = SERIAL_BELOW
        self._governor: ThreadGovernor | None = None
        if first_forces:  # (False: a simulation whose kernels are only compiled, granfrag.warmup)
            self._evaluate(dt_spring=0.0)  # forces at t = 0 for the first half-kick

    # --- the loop -------------------------------------------------------------------------------
    def _contact_args(self):
        e_star, g_star = self.contact_tables
        law = self.contact_law
        return (e_star, g_star, law.alpha, law.friction, law.tangential_model,
                float(law.tangential_stiffness))

    def _pair_args(self):
        p = self.pairs
        return (p.i, p.j, p.history, p.force, p.nxf, p.power, p.incidence_start, p.incidence_pair,
                p.incidence_sign)

    def _threads(self):
        return _threads_for(self.elements.count, self.serial_below)

    def _evaluate(self, dt_spring: float) -> None:
        with self._threads():
            broken = self._evaluate_forces(dt_spring)
        self.broken_bond_count += int(broken)
        self.piston.reaction = float(self._piston_io[0])

    def _evaluate_forces(self, dt_spring: float) -> int:
        """One force evaluation without a kick (``advance`` of no step); the bonds it broke
        (counted in the step's own counter, as :meth:`_step` counts them)."""
        self._counters[0] = 0
        advance(0, True, self.time, dt_spring, 0.0, self.skin, self.elements.kernel_args(),
                self.bonds.kernel_args(), self.clusters.kernel_args(), self._pair_args(),
                self.pairs.reference_x, self.walls.kernel_args(), self.piston.kernel_args(),
                self._piston_io, self.gravity, self.local_damping, self._contact_args(),
                self._counters)
        return int(self._counters[0])

    def evaluate(self, dt_spring: float) -> None:
        """Forces and torques at the current state into ``elements.f``, ``t`` (no kick), the
        tangential springs advanced over ``dt_spring`` [s]: one force evaluation of a step, for
        a protocol that moves the elements itself (:mod:`.rigid`)."""
        self._evaluate(dt_spring)

    def rebuild_neighbours(self) -> None:
        """Check the state (as a step does) and rebuild the neighbour list at the current
        positions, carrying the tangential springs over."""
        self._check_sane()
        self._rebuild()

    def exclude_pairs(self, pairs) -> None:
        """Leave the element pairs ``pairs`` ((p, 2) ids) out of the contact list from now on, as
        bonded pairs are: the elements of one rigid cluster (:mod:`.rigid`) never touch."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        b = self.bonds
        self._bond_lookup = bond_partners(self.elements.count, np.concatenate([b.i, pairs[:, 0]]),
                                          np.concatenate([b.j, pairs[:, 1]]))
        self.pairs = build_pair_list(self.elements.x, self.elements.radius, self.skin,
                                     self._bond_lookup)
        self._mark_near_walls()
        self._evaluate(dt_spring=0.0)

    def _rebuild(self) -> None:
        self.pairs = build_pair_list(self.elements.x, self.elements.radius, self.skin,
                                     self._bond_lookup, previous=self.pairs)
        self._mark_near_walls()

    def _mark_near_walls(self) -> None:
        """Mark the elements within reach of each wall (the skin, two for a plane) or touching
        it, at the positions of the neighbour build (:mod:`.wall_reach`)."""
        w = self.walls
        mark_near_walls(self.pairs.reference_x, self.elements.radius, self.skin, w.kind, w.point,
                        w.normal, w.radius, w.touching, w.near, w.near_geometry)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` time steps (compiled chunks between neighbour rebuilds)."""
        threads = numba.get_num_threads()
        if self.serial_below <= 0 or threads == 1 or self.elements.count < self.serial_below:
            with self._threads():
                self._step(int(n))
            return
        if self._governor is None or self._governor.threads != threads:
            self._governor = ThreadGovernor(threads)
        # checked once below, not every slice (0.3 ms)
        self._governor.run(n, lambda k: self._step(k, check=False))
        self._check_sane()

    def _step(self, remaining: int, check: bool = True) -> None:
        while remaining > 0 or self._pending:
            self._counters[0] = 0
            done, self.time, rebuild = advance(
                remaining, self._pending, self.time, self.dt, 0.5 * self.dt, self.skin,
                self.elements.kernel_args(), self.bonds.kernel_args(), self.clusters.kernel_args(),
                self._pair_args(), self.pairs.reference_x, self.walls.kernel_args(),
                self.piston.kernel_args(), self._piston_io, self.gravity, self.local_damping,
                self._contact_args(), self._counters)
            self.broken_bond_count += int(self._counters[0])
            self.step_count += done
            remaining -= done
            self._pending = rebuild
            if rebuild:
                self._check_sane()
                self._rebuild()
        self.piston.reaction = float(self._piston_io[0])
        if check:
            self._check_sane()

    def run(self, steps: int | None = None, until: float | None = None,
            observers: Sequence[Callable[["Simulation"], None]] = (), every: int = 0,
            progress: Callable[["Simulation", float, float], None] | None = None) -> LoopResult:
        """Run ``steps`` steps, or to the step nearest to the time ``until`` [s] (the earlier one
        on a tie); a thin wrapper of :func:`granfrag.engine.loop.step_until`.

        Each observer is called with the simulation every ``every`` steps (and at the end).
        ``progress(sim, done, total)``, if given, is called after every chunk with the simulated
        time done so far in this call and the time asked for, both in seconds (chunks of 1 % of the
        run when ``every`` is 0); :class:`granfrag.io.progress.SimulationProgress` shows it as a bar
        or as log lines.  Returns the loop's :class:`~granfrag.engine.loop.LoopResult`."""
        if (steps is None) == (until is None):
            raise ValueError("give exactly one of steps= or until=")
        return step_until(self, steps=steps, until=until, observers=observers,
                          every=every if every > 0 else None, progress=progress)

    def _check_sane(self) -> None:
        """Stop with a clear message when the state is no longer physical: NaN, an overlap beyond
        ``max_overlap`` x r, or (with ``bounds``) an element outside the domain."""
        el = self.elements
        where = f"at t = {self.time:.6g} s (step {self.step_count})"
        if not np.all(np.isfinite(el.x)) or not np.all(np.isfinite(el.v)):
            raise SimulationError(f"non-finite positions or velocities {where}; the time step may "
                                  "be too large")
        if self.bounds is not None:
            out = np.flatnonzero(np.any((el.x < self.bounds[0]) | (el.x > self.bounds[1]), axis=1))
            if out.size:
                raise SimulationError(f"element {out[0]} at {el.x[out[0]].tolist()} m left the domain "
                                      f"{self.bounds.tolist()} {where}")
        ratio, i, j = self.largest_overlap()
        if ratio > self.max_overlap:
            other = f"wall {-1 - j}" if j < 0 else f"element {j}"
            raise SimulationError(
                f"overlap of {ratio:.3g} r between element {i} and {other} {where} exceeds "
                f"max_overlap = {self.max_overlap:g} r: the Hertz contact is far outside its "
                "validity (elements are passing through each other); the load is too high for "
                "the contact stiffness, or dt too large")

    def largest_overlap(self) -> tuple[float, int, int]:
        """Largest overlap delta / min(r_i, r_j) of any contact: (ratio, i, j), j = -1 - wall index
        for a wall contact, (0, -1, -1) when nothing touches."""
        p, b, w = self.pairs, self.bonds, self.walls
        ratio, i, j = largest_overlap(self.elements.x, self.elements.radius, p.i, p.j, b.i, b.j,
                                      b.intact, w.kind, w.point, w.normal, w.radius)
        return float(ratio), int(i), int(j)

    # --- checkpoints ----------------------------------------------------------------------------
    def save(self, path, extra: dict | None = None):
        """Write the whole state to the HDF5 checkpoint ``path`` (atomically), so that
        :meth:`load` continues bit for bit; ``extra`` holds the caller's own plain data (see
        :mod:`granfrag.engine.checkpoint`).  Returns the path."""
        return save_checkpoint(self, path, extra)

    @classmethod
    def load(cls, path) -> "Simulation":
        """The simulation saved in the checkpoint ``path`` by :meth:`save`, ready to step on.

        Raises :class:`~granfrag.engine.checkpoint.CheckpointError` for a file that is not a
        checkpoint, is of another format version or does not match this version's schema."""
        sim, _ = load_checkpoint(path, cls)
        return sim

    def restore_springs(self, bond_shear, pair_i, pair_j, pair_history, wall_history,
                        wall_touching, walls=None) -> None:
        """Start from stored spring states instead of unstressed ones (a prepared bed).

        ``bond_shear`` (b, 3) [N] are the bonds' shear springs in the order of ``self.bonds``;
        ``pair_i < pair_j`` (p,) with ``pair_history`` (p, 3) [m] the tangential springs of element
        contacts (pairs no longer near each other are ignored); ``wall_history`` (n, k, 3) [m] and
        ``wall_touching`` (n,) the element-wall springs and contact bits of walls ``walls``
        (default: the first k).  The forces are then evaluated anew, as at t = 0."""
        self.bonds.shear[:] = np.asarray(bond_shear, dtype=float).reshape(self.bonds.count, 3)
        pair_i = np.asarray(pair_i, dtype=np.int64)
        pair_j = np.asarray(pair_j, dtype=np.int64)
        n = self.elements.count
        order = np.lexsort((pair_j, pair_i))
        pair_i, pair_j = pair_i[order], pair_j[order]
        history = np.asarray(pair_history, dtype=float).reshape(-1, 3)[order]
        stored = PairList(pair_i, pair_j, np.searchsorted(pair_i, np.arange(n + 1)).astype(np.int64),
                          history, history, history, np.zeros(len(pair_i)), np.zeros(1, np.int64),
                          pair_i, np.zeros(0), self.elements.x, self.skin)
        self.pairs = build_pair_list(self.elements.x, self.elements.radius, self.skin,
                                     self._bond_lookup, previous=stored)
        self.pairs.builds = 1
        wall_history = np.asarray(wall_history, dtype=float)
        walls = range(wall_history.shape[1]) if walls is None else list(walls)
        bits = 0
        for k, w in enumerate(walls):
            self.walls.history[:, w, :] = wall_history[:, k, :]
            bits |= 1 << w
        touching = np.asarray(wall_touching, dtype=np.int64)
        self.walls.touching[:] = (self.walls.touching & ~bits) | (touching & bits)
        self._mark_near_walls()
        self._evaluate(dt_spring=0.0)

    # --- read-back ------------------------------------------------------------------------------
    @property
    def forces(self) -> np.ndarray:
        """(n, 3) total force on each element [N] at the last evaluation, once :meth:`step` has
        returned (a step that an error stopped between its drift and its forces leaves the bond
        forces only: see :func:`~.gather.gather`)."""
        return self.elements.f

    @property
    def torques(self) -> np.ndarray:
        """(n, 3) total torque on each element [N m] at the last evaluation (as :attr:`forces`)."""
        return self.elements.t

    def contact_forces(self):
        """Active element-element contacts, broken bonds included: (i, j, force on j [N]), i < j."""
        p, b = self.pairs, self.bonds
        broken = (b.intact == 0) & np.any(b.force != 0.0, axis=1)
        active = np.any(p.force != 0.0, axis=1)
        return (np.concatenate([p.i[active], b.i[broken]]), np.concatenate([p.j[active], b.j[broken]]),
                np.concatenate([p.force[active], b.force[broken]]))

    def wall_forces(self) -> np.ndarray:
        """(walls, 3) total force of each wall on the elements [N]."""
        return self.walls.force.sum(axis=0)

    def energies(self) -> dict[str, float]:
        """Energy terms [J]; see :func:`granfrag.engine.energies.energies`."""
        return energies(self)

    def broken_bonds(self) -> dict[str, np.ndarray]:
        """Every bond failure so far, ordered by time: bond, i, j, grain, time, mode, fn, fs."""
        b = self.bonds
        idx = np.flatnonzero(b.intact == 0)
        idx = idx[np.argsort(b.break_time[idx], kind="stable")]
        return {"bond": idx, "i": b.i[idx], "j": b.j[idx],
                "grain": self.elements.grain[b.i[idx]], "time": b.break_time[idx],
                "mode": np.array([MODE_NAMES[int(m)] for m in b.break_mode[idx]], dtype=object),
                "fn": b.break_fn[idx], "fs": b.break_fs[idx]}

    @property
    def load_work(self) -> float:
        """Work done on the piston by its load since the start [J] (force-driven piston)."""
        return float(self._piston_io[2])

    @property
    def momentum(self) -> np.ndarray:
        """Total linear momentum sum m v [kg m/s]."""
        return (self.elements.mass[:, None] * self.elements.v).sum(axis=0)

    def angular_momentum(self, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Total angular momentum about ``origin``: sum (x - o) x m v + I w [kg m^2/s]."""
        el = self.elements
        r = el.x - np.asarray(origin, dtype=float)
        return (np.cross(r, el.mass[:, None] * el.v) + el.inertia[:, None] * el.w).sum(axis=0)
