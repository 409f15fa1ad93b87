"""A low-level builder for custom set-ups and tests: elements, bonds, walls, a piston, gravity.

>>> import numpy as np
>>> from granfrag.engine.builder import SystemBuilder
>>> from granfrag.physics.materials import Material
>>> b = SystemBuilder(gravity=(0.0, 0.0, 0.0))
>>> glass = b.add_material(Material(48e9, 0.2, 2800.0))
>>> ids = b.add_elements([[0, 0, 0], [0.021, 0, 0]], radii=0.01, material=glass,
...                      velocities=[[1, 0, 0], [-1, 0, 0]])
>>> sim = b.build(dt=1e-7)
>>> sim.run(steps=10)
>>> sim.elements.count
2
"""
from __future__ import annotations

import math

import numpy as np

from ..physics.bonds import BondLaw, polynomial_minimum
from ..physics.contact import ContactLaw
from ..physics.materials import Material
from ..physics.restitution import alpha_from_restitution
from .clusters import bond_order, lane_storage_order
from .state import (PISTON_FORCE, PISTON_VELOCITY, WALL_CYLINDER, WALL_PLANE, Bonds, Elements,
                    Piston, Walls, undamped_kinds)


def _rows(a, n, width=3, name="array"):
    if a is None:
        return np.zeros((n, width))
    a = np.asarray(a, dtype=float)
    if a.ndim == 1:
        a = np.broadcast_to(a, (n, width))
    if a.shape != (n, width):
        raise ValueError(f"{name}: expected shape ({n}, {width}), got {a.shape}")
    return np.array(a, dtype=float)


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of a 2-D array and, for each row, the index of its distinct row.

    (np.unique(axis=0) sorts rows as opaque bytes, which is slow for ~1e5 rows.)"""
    order = np.lexsort(rows.T[::-1])
    ordered = rows[order]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    group = np.cumsum(new) - 1
    kind = np.empty(len(rows), dtype=np.int64)
    kind[order] = group
    return ordered[new], kind


class SystemBuilder:
    """Collects elements, bonds, walls and a piston, then builds a :class:`Simulation`.

    Parameters
    ----------
    gravity : 3 floats
        Gravitational acceleration [m/s^2] (default (0, 0, -9.81); zeros turn it off).
    contact : ContactLaw
        The element-element contact law.
    """

    def __init__(self, gravity=(0.0, 0.0, -9.81), contact: ContactLaw | None = None):
        self.gravity = np.asarray(gravity, dtype=float)
        self.contact = contact or ContactLaw()
        self.materials: list[Material] = []
        self._x, self._v, self._w, self._r, self._m, self._mat, self._grain = ([] for _ in range(7))
        self._bonds: list[tuple[np.ndarray, BondLaw, np.ndarray | None, np.ndarray | None]] = []
        self._walls: list[dict] = []
        self._piston: dict | None = None

    # --- elements -------------------------------------------------------------------------------
    def add_material(self, material: Material) -> int:
        """Register an element material; returns its id."""
        self.materials.append(material)
        return len(self.materials) - 1

    @property
    def element_count(self) -> int:
        return sum(len(r) for r in self._r)

    def add_elements(self, positions, radii, material: int = 0, velocities=None,
                     angular_velocities=None, masses=None, grain=-1) -> np.ndarray:
        """Add spheres; returns their element ids.

        Parameters
        ----------
        positions : (k, 3) array [m]
        radii : float or (k,) array [m], > 0
        material : int
            Material id from :meth:`add_material`.
        velocities, angular_velocities : (k, 3) arrays [m/s], [rad/s], default 0
        masses : (k,) array [kg], default rho 4/3 pi r^3
        grain : int or (k,) array
            Grain id of each element (-1: none).
        """
        if not 0 <= material < len(self.materials):
            raise ValueError(f"material = {material}: add it with add_material() first")
        x = np.asarray(positions, dtype=float).reshape(-1, 3)
        k = len(x)
        r = np.broadcast_to(np.asarray(radii, dtype=float), (k,)).copy()
        if np.any(~(r > 0)):
            raise ValueError("radii must be > 0 m")
        m = (np.broadcast_to(np.asarray(masses, dtype=float), (k,)).copy() if masses is not None
             else self.materials[material].density * 4.0 / 3.0 * math.pi * r**3)
        if np.any(~(m > 0)):
            raise ValueError("masses must be > 0 kg")
        first = self.element_count
        self._x.append(x.copy())
        self._v.append(_rows(velocities, k, name="velocities"))
        self._w.append(_rows(angular_velocities, k, name="angular_velocities"))
        self._r.append(r)
        self._m.append(m)
        self._mat.append(np.full(k, material, dtype=np.int64))
        self._grain.append(np.broadcast_to(np.asarray(grain, dtype=np.int64), (k,)).copy())
        return np.arange(first, first + k)

    def add_bonds(self, pairs, law: BondLaw, rest_length=None, strength_factor=None) -> None:
        """Bond element pairs ((b, 2) ids) with ``law``; rest length defaults to the current distance.

        ``strength_factor`` ((b,) array, default None: 1) multiplies each bond's tensile and
        compressive strengths and cohesion, and their rate-independent floors, not its stiffnesses
        (strength disorder, docs/physics.md section 3); bonds of other factors become other kinds."""
        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        factor = None
        if strength_factor is not None:
            factor = np.array(strength_factor, dtype=float).reshape(-1)
            if factor.shape != (len(pairs),):
                raise ValueError(f"strength_factor: expected shape ({len(pairs)},), "
                                 f"got {factor.shape}")
            if not np.all(np.isfinite(factor) & (factor >= 0)):
                raise ValueError("strength_factor must be finite and >= 0")
        self._bonds.append((pairs, law, None if rest_length is None else np.asarray(rest_length, float),
                            factor))

    # --- walls ----------------------------------------------------------------------------------
    def _add_wall(self, kind, point, normal, radius, velocity, material, friction, restitution) -> int:
        if not isinstance(material, Material):
            raise TypeError(f"wall material = {material!r}: walls take a Material record "
                            "(elements take the id returned by add_material)")
        if not friction >= 0:
            raise ValueError(f"wall friction = {friction!r}: must be >= 0")
        normal = np.asarray(normal, dtype=float)
        norm = np.linalg.norm(normal)
        if not norm > 0:
            raise ValueError("wall normal must be a non-zero vector")
        self._walls.append(dict(kind=kind, point=np.asarray(point, float), normal=normal / norm,
                                radius=float(radius), velocity=np.asarray(velocity, float),
                                material=material, friction=float(friction),
                                alpha=alpha_from_restitution(restitution)))
        return len(self._walls) - 1

    def add_plane(self, point, normal, material: Material, friction=0.0, restitution=0.5,
                  velocity=(0.0, 0.0, 0.0)) -> int:
        """A plane through ``point`` [m] whose ``normal`` points into the domain; returns its id.

        The plane moves with ``velocity`` [m/s]; ``material`` may be rigid (E = inf)."""
        return self._add_wall(WALL_PLANE, point, normal, 0.0, velocity, material, friction, restitution)

    def add_cylinder(self, radius, material: Material, center=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0),
                     friction=0.0, restitution=0.5) -> int:
        """The inner surface of a cylinder of ``radius`` [m] about ``axis`` through ``center``."""
        if not radius > 0:
            raise ValueError(f"cylinder radius = {radius!r}: must be > 0 m")
        return self._add_wall(WALL_CYLINDER, center, axis, radius, (0.0, 0.0, 0.0), material,
                              friction, restitution)

    def set_piston(self, wall: int, mass: float, times, values, mode: str = "force") -> None:
        """Make plane ``wall`` a piston of ``mass`` [kg] moving along its normal.

        ``mode = "force"``: ``values`` is the load [N] pushing the plate along its normal;
        ``mode = "velocity"``: ``values`` is its prescribed speed along the normal [m/s].
        """
        if not 0 <= wall < len(self._walls) or self._walls[wall]["kind"] != WALL_PLANE:
            raise ValueError(f"piston wall = {wall}: must be a plane added with add_plane()")
        if not mass > 0:
            raise ValueError(f"piston mass = {mass!r}: must be > 0 kg")
        times = np.asarray(times, dtype=float)
        values = np.asarray(values, dtype=float)
        if times.ndim != 1 or times.shape != values.shape or len(times) < 1:
            raise ValueError("piston table: times and values must be 1-D of equal length >= 1")
        if np.any(np.diff(times) <= 0):
            raise ValueError("piston table: times must increase strictly")
        if mode not in ("force", "velocity"):
            raise ValueError(f"piston mode = {mode!r}: must be 'force' or 'velocity'")
        self._piston = dict(wall=wall, mass=float(mass),
                            mode=PISTON_FORCE if mode == "force" else PISTON_VELOCITY,
                            times=times, values=values)

    # --- assembly -------------------------------------------------------------------------------
    def _elements(self) -> Elements:
        if not self._r:
            raise ValueError("no elements: add some with add_elements()")
        r = np.concatenate(self._r)
        m = np.concatenate(self._m)
        return Elements(x=np.concatenate(self._x), v=np.concatenate(self._v),
                        w=np.concatenate(self._w), radius=r, mass=m, inertia=0.4 * m * r**2,
                        grain=np.concatenate(self._grain), material=np.concatenate(self._mat))

    def _bond_arrays(self, el: Elements, lanes: bool = True) -> tuple[Bonds, list[BondLaw]]:
        if not self._bonds:
            return Bonds.empty(), []
        laws: list[BondLaw] = []
        ends_i, ends_j, rests, rows = [], [], [], []
        for pairs, law, rest, factor in self._bonds:
            if law not in laws:
                laws.append(law)
            i = np.minimum(pairs[:, 0], pairs[:, 1])
            j = np.maximum(pairs[:, 0], pairs[:, 1])
            if np.any(i == j) or np.any(i < 0) or np.any(j >= el.count):
                raise ValueError("bond pairs must join two distinct existing elements")
            d = np.linalg.norm(el.x[j] - el.x[i], axis=1) if rest is None else rest
            r_mean = 0.5 * (el.radius[i] + el.radius[j])
            radii, which = np.unique(r_mean, return_inverse=True)
            kn_ks = np.array([law.stiffnesses(float(rm)) for rm in radii]).reshape(-1, 2)[which.reshape(-1)]
            m_star = el.mass[i] * el.mass[j] / (el.mass[i] + el.mass[j])
            k = len(i)
            f = np.ones(k) if factor is None else factor  # x 1.0 is exact: no factor, same bits
            rows.append(np.column_stack([
                kn_ks[:, 0], kn_ks[:, 1],
                2.0 * law.damping_ratio * np.sqrt(m_star * kn_ks[:, 0]),
                2.0 * law.damping_ratio * np.sqrt(m_star * kn_ks[:, 1]),
                law.tensile_strength * f, law.compressive_strength * f,
                law.cohesion * f, np.full(k, law.tan_friction_angle),
                np.full(k, float(laws.index(law))),
                *(floor * f for floor in law.strength_floors())]))
            ends_i.append(i)
            ends_j.append(j)
            rests.append(np.broadcast_to(d, i.shape).astype(float))
        i, j, rest, rows = (np.concatenate(v) for v in (ends_i, ends_j, rests, rows))
        key = np.sort(i * el.count + j)
        if np.any(np.diff(key) == 0):
            raise ValueError("a pair of elements is bonded twice")
        order = bond_order(el.count, i, j)  # by bonded cluster, then (i, j)
        i, j, rest, rows = i[order], j[order], rest[order], rows[order]
        constants, kind = _unique_rows(rows)
        kind = kind.reshape(-1).astype(np.int64)
        if lanes:  # the bonds of copies of one grain template stored as the bond pass reads them
            order = lane_storage_order(el.count, i, j, kind, undamped_kinds(constants))
            i, j, rest, kind = i[order], j[order], rest[order], kind[order]
        rate_table = np.array([[float(l.rate_dependent), l.rate_unit, *l.phi_tension,
                                *l.phi_compression, polynomial_minimum(l.phi_tension),
                                polynomial_minimum(l.phi_compression)] for l in laws])
        return Bonds(i, j, rest, kind, constants, rate_table), laws

    def _wall_arrays(self, n: int) -> Walls:
        k = len(self._walls)
        m = len(self.materials)
        e_star = np.zeros((k, m))
        g_star = np.zeros((k, m))
        for a, wall in enumerate(self._walls):
            for b, mat in enumerate(self.materials):
                ce = wall["material"].hertz_compliance() + mat.hertz_compliance()
                cg = wall["material"].mindlin_compliance() + mat.mindlin_compliance()
                e_star[a, b] = 1.0 / ce
                g_star[a, b] = 1.0 / cg
        get = lambda key, shape, dtype=float: np.array([w[key] for w in self._walls], dtype=dtype).reshape(shape)
        return Walls(kind=get("kind", (k,), np.int64), point=get("point", (k, 3)),
                     normal=get("normal", (k, 3)), radius=get("radius", (k,)),
                     velocity=get("velocity", (k, 3)), e_star=e_star, g_star=g_star,
                     friction=get("friction", (k,)), alpha=get("alpha", (k,)),
                     history=np.zeros((n, k, 3)), force=np.zeros((n, k, 3)))

    def build(self, dt="auto", skin: float | None = None, local_damping: float = 0.0,
              max_overlap: float = 0.5, bounds=None, lanes: bool = True,
              first_forces: bool = True):
        """Assemble the arrays and return a ready :class:`~granfrag.engine.simulation.Simulation`.

        Parameters
        ----------
        dt : float or "auto"
            Time step [s], checked against the critical time step.
        skin : float, optional
            Verlet skin [m]; default 0.3 x the largest radius.
        local_damping : float
            Cundall local damping coefficient in [0, 1) (default 0: none).
        max_overlap : float
            The run stops (SimulationError) when a contact's overlap exceeds this fraction of the
            smaller radius (default 0.5: far outside Hertz theory).
        bounds : ((3,), (3,)) arrays, optional
            Lower and upper corner of the domain [m]; an element outside stops the run.
        lanes : bool
            Store the bonds of runs of eight copies of one grain template so that the bond pass
            computes them in vector lanes (engine/clusters.py; default).  False keeps every bond
            in cluster order and the pass scalar: the same bits, more slowly.
        first_forces : bool
            Evaluate the forces at t = 0 (default); False leaves them zero, for a simulation
            whose kernels are only to be compiled (:mod:`granfrag.warmup`).
        """
        from .simulation import Simulation

        if not self.materials:
            raise ValueError("no material: add one with add_material()")
        if not max_overlap > 0:
            raise ValueError(f"max_overlap = {max_overlap!r}: must be > 0 (a fraction of r)")
        if not 0.0 <= local_damping < 1.0:
            raise ValueError(f"local_damping = {local_damping!r}: must lie in [0, 1)")
        el = self._elements()
        bonds, laws = self._bond_arrays(el, lanes)
        walls = self._wall_arrays(el.count)
        piston = Piston(wall=-1, mass=1.0, mode=PISTON_FORCE, times=np.zeros(1), values=np.zeros(1))
        if self._piston is not None:
            piston = Piston(**self._piston)
        skin = 0.3 * float(el.radius.max()) if skin is None else float(skin)
        if not skin > 0:
            raise ValueError(f"skin = {skin!r}: must be > 0 m")
        return Simulation(elements=el, bonds=bonds, walls=walls, piston=piston,
                          materials=list(self.materials), contact_law=self.contact,
                          gravity=self.gravity.copy(), dt=dt, skin=skin,
                          local_damping=local_damping, bond_laws=laws, max_overlap=max_overlap,
                          bounds=bounds, first_forces=first_forces)
