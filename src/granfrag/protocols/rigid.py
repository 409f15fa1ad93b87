"""Settling rigid clusters: a bed of grains stepped as rigid bodies on the one loop.

:class:`RigidClusters` wraps a :class:`~granfrag.engine.simulation.Simulation` of the bed's
elements without bonds, whose pair list leaves out each grain's own elements, and steps each grain
as one rigid body (:mod:`granfrag.engine.rigid`) with the forces of the engine's contact and wall
passes.  It offers what the protocols read and change of a simulation (``step``, ``time``, ``dt``,
``step_count``, ``elements``, ``walls``, ``bonds``, ``piston``, ``gravity``, ``contact_tables``,
``local_damping``, ``limits``), so that the softened compaction
(:func:`~granfrag.protocols.compact.compact_softened`), the settle until at rest
(:func:`~granfrag.protocols.settle.settle_until_at_rest`), kinetic damping and
:func:`~granfrag.engine.overrides.engine_overrides` run on it unchanged.  Its ``limits`` are those of
rigid clusters (:func:`~granfrag.engine.rigid.rigid_time_scale`), without bonds; its
``local_damping`` is Cundall's, applied to each grain's force and torque.

The grains' velocities live in their elements' ``v`` and ``w``: each :meth:`RigidClusters.step`
starts from the grain velocity and angular momentum they give (exact for a rigid motion), so an
observer that zeroes the element velocities (kinetic damping) stops the grains.
"""
from __future__ import annotations


import numba
import numpy as np

from ..engine.clusters import cluster_layout
from ..engine.governor import ThreadGovernor
from ..engine.rigid import grain_momenta, rigid_bodies, rigid_time_scale, rigid_update
from ..engine.timestep import TimeStepLimits


def cluster_pairs(first: np.ndarray, count: np.ndarray, x: np.ndarray, reach: float) -> np.ndarray:
    """(p, 2) element pairs of one grain closer than ``reach`` [m] (grain-major ``x``; every grain
    is a copy of the first one's template, so the pairs are found once)."""
    k = int(count[0])
    if np.any(count != k):
        raise ValueError("cluster_pairs: the grains must all have the same number of elements")
    t = x[first[0]:first[0] + k]
    d = np.linalg.norm(t[:, None, :] - t[None, :, :], axis=2)
    a, b = np.nonzero(np.triu(d < reach, 1))
    local = np.column_stack([a, b]).astype(np.int64)
    return (local[None, :, :] + np.asarray(first, dtype=np.int64)[:, None, None]).reshape(-1, 2)


class RigidClusters:
    """The grains of ``sim`` (elements ``first[q] : first[q] + count[q]``, no bonds) as rigid
    bodies (module docstring); ``damping`` is Cundall's local damping of each grain; their time
    step is ``step`` times the contact time scale of rigid clusters
    (:func:`~granfrag.engine.rigid.rigid_time_scale`)."""

    def __init__(self, sim, first, count, damping: float = 0.0, step: float = 1.0):
        if not 0.0 < step <= 1.0:
            raise ValueError(f"step = {step!r}: the rigid time step is a fraction in (0, 1] of "
                             "the contact time scale")
        self.sim = sim
        el = sim.elements
        self.first = np.asarray(first, dtype=np.int64)
        self.count = np.asarray(count, dtype=np.int64)
        self.total, self.centre, self.offsets, self.inverse_inertia = rigid_bodies(
            el.x, el.mass, el.inertia, self.first, self.count)
        g = len(self.first)
        self.rotation = np.broadcast_to(np.eye(3), (g, 3, 3)).copy()
        self.velocity = np.zeros((g, 3))
        self.momentum = np.zeros((g, 3))
        # the layout of free elements (no bonds: lane items would only cost), merged into
        # units of a few hundred (engine/work_items.py)
        sim.clusters = cluster_layout(el.count, sim.bonds.i, sim.bonds.j)
        sim.exclude_pairs(cluster_pairs(self.first, self.count, el.x,
                                        2.0 * float(el.radius.max()) + sim.skin))
        self.limits = TimeStepLimits(
            step * rigid_time_scale(sim.limits.rayleigh, el.mass, self.offsets, self.total,
                                    self.inverse_inertia, self.first, self.count), np.inf)
        self.dt = self.limits.stable_limit
        self.local_damping = float(damping)
        self._governor: ThreadGovernor | None = None

    # --- what the protocols read and set, the wrapped simulation's ------------------------------
    elements = property(lambda self: self.sim.elements)
    walls = property(lambda self: self.sim.walls)
    bonds = property(lambda self: self.sim.bonds)
    piston = property(lambda self: self.sim.piston)
    pairs = property(lambda self: self.sim.pairs)
    contact_tables = property(lambda self: self.sim.contact_tables)
    time = property(lambda self: self.sim.time)
    step_count = property(lambda self: self.sim.step_count)
    broken_bond_count = property(lambda self: self.sim.broken_bond_count)

    @property
    def gravity(self) -> np.ndarray:
        return self.sim.gravity

    @gravity.setter
    def gravity(self, value) -> None:
        self.sim.gravity = np.asarray(value, dtype=float)

    def largest_overlap(self):
        return self.sim.largest_overlap()

    def step(self, n: int = 1) -> None:
        """``n`` leapfrog steps of dt of every grain, and of the piston plate (if any) under its
        weight and the bed's push; the neighbour list is rebuilt once an element has moved half
        the skin since the last build.  On one thread or all, whichever a
        :class:`~granfrag.engine.governor.ThreadGovernor` measures faster, as a simulation's
        steps (the results are the same bits with any thread count)."""
        sim = self.sim
        el = sim.elements
        grain_momenta(el.x, el.v, el.w, el.mass, el.inertia, self.first, self.count, self.centre,
                      self.velocity, self.momentum)
        threads = numba.get_num_threads()
        if threads == 1 or el.count < sim.serial_below:  # small: one thread (engine.simulation)
            numba.set_num_threads(1)
            try:
                self._steps(int(n))
            finally:
                numba.set_num_threads(threads)
            return
        if self._governor is None or self._governor.threads != threads:
            self._governor = ThreadGovernor(threads)
        self._governor.run(n, self._steps)

    def _steps(self, n: int) -> None:
        sim = self.sim
        el = sim.elements
        piston, walls = sim.piston, sim.walls
        plate = piston.wall
        half_skin2 = (0.5 * sim.skin) ** 2
        for _ in range(n):
            dt = self.dt
            sim.evaluate(dt)
            moved2 = rigid_update(el.x, el.v, el.w, el.v_pred, el.w_pred, el.f, el.t, self.first,
                                  self.count, self.offsets, self.centre, self.velocity,
                                  self.momentum, self.rotation, self.inverse_inertia, self.total,
                                  dt, self.local_damping, sim.pairs.reference_x)
            if plate >= 0:  # the plate: its weight and the bed's push along its normal
                normal = walls.normal[plate]
                net = piston.reaction + piston.mass * float(sim.gravity @ normal)
                walls.velocity[plate] += (dt * net / piston.mass) * normal
                walls.point[plate] += dt * walls.velocity[plate]
            sim.time += dt
            sim.step_count += 1
            if moved2 > half_skin2:
                sim.rebuild_neighbours()


__all__ = ["RigidClusters", "cluster_pairs"]
