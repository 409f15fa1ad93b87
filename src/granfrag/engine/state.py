"""The live state of a simulation: plain numpy arrays, struct-of-arrays, SI units, no physics.

Each dataclass has a ``kernel_args()`` giving the tuple the compiled kernels unpack, in the order
documented there; that is the only place the order is written.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.walls import WALL_CYLINDER, WALL_PLANE

#: Piston.mode: force-driven, or a prescribed velocity.
PISTON_FORCE = 0
PISTON_VELOCITY = 1

# Positions, in the kernel_args() tuples below, of the 1-D arrays that the parallel kernels write.
# numba 0.68.1 drops the writes, inside a prange loop, to a 1-D array unpacked from a tuple
# (``x, d = arrays``), not to one taken by index (``d = arrays[1]``) nor to a 2-D one: the
# kernels take these by index (tests/unit/test_kernel_tuples.py shows both).
ELEMENTS_DISSIPATED = 9
(BONDS_INTACT, BONDS_BREAK_TIME, BONDS_BREAK_MODE, BONDS_BREAK_FN, BONDS_BREAK_FS) = range(7, 12)
BONDS_BREAK_ENERGY = 13
PAIRS_POWER = 5
WALLS_TOUCHING = 11


@dataclass
class Elements:
    """Rigid sphere elements.

    Attributes
    ----------
    x, v, w : (n, 3) float64
        Centre [m], velocity [m/s], angular velocity [rad/s].
    f, t : (n, 3) float64
        Total force [N] and torque [N m] of the last force evaluation.
    radius, mass, inertia : (n,) float64
        r [m], m [kg], I = 2/5 m r^2 [kg m^2].
    grain, material : (n,) int64
        Grain id (-1 for a free element) and material id.
    dissipated : (n,) float64
        Energy dissipated in this element's contacts and bonds since the start [J] (half of each pair's).
    v_pred, w_pred : (n, 3) float64
        Scratch of the integrator, not part of the state: during a force evaluation the velocity
        [m/s] and angular velocity [rad/s] predicted at its time, v(t - dt/2) + dt/2 a(t - dt),
        for the dashpots (see :mod:`granfrag.physics.contact`); between evaluations the
        accelerations a [m/s^2], alpha [rad/s^2] without local damping, from which the next
        prediction is made.
    """

    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    grain: np.ndarray
    material: np.ndarray
    f: np.ndarray = field(default=None)
    t: np.ndarray = field(default=None)
    dissipated: np.ndarray = field(default=None)
    v_pred: np.ndarray = field(default=None)
    w_pred: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        n = len(self.radius)
        if self.v_pred is None:
            self.v_pred = np.zeros((n, 3))
        if self.w_pred is None:
            self.w_pred = np.zeros((n, 3))
        if self.f is None:
            self.f = np.zeros((n, 3))
        if self.t is None:
            self.t = np.zeros((n, 3))
        if self.dissipated is None:
            self.dissipated = np.zeros(n)

    @property
    def count(self) -> int:
        return len(self.radius)

    def kernel_args(self):
        """(x, v, w, f, t, radius, mass, inertia, material, dissipated, v_pred, w_pred)."""
        return (self.x, self.v, self.w, self.f, self.t, self.radius, self.mass, self.inertia,
                self.material, self.dissipated, self.v_pred, self.w_pred)


#: Columns of Bonds.constants.
(BOND_KN, BOND_KS, BOND_CN, BOND_CS, BOND_TENSILE, BOND_COMPRESSIVE, BOND_COHESION, BOND_TAN_PHI,
 BOND_LAW, BOND_TENSILE_FLOOR, BOND_COMPRESSIVE_FLOOR, BOND_COHESION_FLOOR) = range(12)
#: Columns of Bonds.rate_table.
(RATE_DEPENDENT, RATE_UNIT, RATE_TENSION_C0, RATE_TENSION_C1, RATE_TENSION_C2, RATE_COMPRESSION_C0,
 RATE_COMPRESSION_C1, RATE_COMPRESSION_C2, RATE_TENSION_X_MIN, RATE_COMPRESSION_X_MIN) = range(10)


def undamped_kinds(constants: np.ndarray) -> np.ndarray:
    """For each row of Bonds.constants, whether its bonds have no dashpot (c_n = c_s = 0): the
    bonds the bond pass may compute in vector lanes (engine/clusters.py)."""
    return (constants[:, BOND_CN] == 0.0) & (constants[:, BOND_CS] == 0.0)


@dataclass
class Bonds:
    """Spring bonds: topology (i, j), constants, history (shear spring) and failure records.

    Bonds with equal constants share a row of ``constants`` (a homogeneous bed has one row), which
    keeps the memory traffic of the bond kernel low.

    Attributes
    ----------
    i, j : (b,) int64
        Bonded elements, i < j.
    rest_length : (b,) float64
        d0 [m].
    kind : (b,) int64
        Row of ``constants`` holding this bond's constants.
    constants : (c, 12) float64
        [k_n, k_s [N/m], c_n, c_s [N s/m], F_t0, F_c0, F_coh0 [N], tan(phi_b), rate-law row,
        and the floors F_t, F_c, F_coh [N] below which no strain rate can bring the strengths].
    rate_table : (l, 10) float64
        [rate_dependent, rate_unit, ct0, ct1, ct2, cc0, cc1, cc2, x_min_t, x_min_c] per rate law.
    shear : (b, 3) float64, column-major
        Intact: shear spring force F_s [N], the force j feels, normal to n.  Broken: the tangential
        spring displacement [m] of the contact that the pair has become.
    intact : (b,) uint8
        1 while the bond holds.
    break_time, break_fn, break_fs : (b,) float64
        Time [s], normal force [N, tension > 0] and shear force magnitude [N] at failure (nan if intact).
    break_mode : (b,) int8
        bonds.MODE_* code of the failure.
    force : (b, 3) float64, column-major
        Force on j [N] (bond, or contact once broken) at the last evaluation.
    break_energy : (b,) float64
        Elastic energy released at failure [J]: the springs' 1/2 k_n (d - d0)^2 + 1/2 |F_s|^2 / k_s
        less the Hertz energy of the contact that takes over (0 while intact).
    """

    i: np.ndarray
    j: np.ndarray
    rest_length: np.ndarray
    kind: np.ndarray
    constants: np.ndarray
    rate_table: np.ndarray
    shear: np.ndarray = field(default=None)
    intact: np.ndarray = field(default=None)
    break_time: np.ndarray = field(default=None)
    break_mode: np.ndarray = field(default=None)
    break_fn: np.ndarray = field(default=None)
    break_fs: np.ndarray = field(default=None)
    force: np.ndarray = field(default=None)
    break_energy: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        b = len(self.i)
        for name, shape, dtype, fill in (
                ("shear", (b, 3), np.float64, 0.0), ("intact", (b,), np.uint8, 1),
                ("break_time", (b,), np.float64, np.nan), ("break_mode", (b,), np.int8, 0),
                ("break_fn", (b,), np.float64, np.nan), ("break_fs", (b,), np.float64, np.nan),
                ("force", (b, 3), np.float64, 0.0), ("break_energy", (b,), np.float64, 0.0)):
            if getattr(self, name) is None:
                setattr(self, name, np.full(shape, fill, dtype=dtype))
        self._column_major()

    def _column_major(self) -> None:
        """``shear`` and ``force`` in column-major (Fortran) order: each component of all bonds
        side by side, so that the bond pass's lanes load and store the eight bonds of a template
        bond as one run (:meth:`kernel_args`).  Numpy reads them as (b, 3) arrays as ever."""
        for name in ("shear", "force"):
            a = getattr(self, name)
            if not a.flags.f_contiguous:
                setattr(self, name, np.asfortranarray(a))

    @classmethod
    def empty(cls) -> "Bonds":
        zi = np.zeros(0, dtype=np.int64)
        return cls(zi, zi.copy(), np.zeros(0), zi.copy(), np.zeros((1, 12)), np.zeros((1, 10)))

    @property
    def count(self) -> int:
        return len(self.i)

    def _column(self, c: int) -> np.ndarray:
        return self.constants[self.kind, c]

    kn = property(lambda self: self._column(BOND_KN), doc="(b,) normal stiffness k_n [N/m]")
    ks = property(lambda self: self._column(BOND_KS), doc="(b,) shear stiffness k_s [N/m]")
    cn = property(lambda self: self._column(BOND_CN), doc="(b,) normal dashpot [N s/m]")
    cs = property(lambda self: self._column(BOND_CS), doc="(b,) shear dashpot [N s/m]")
    tensile = property(lambda self: self._column(BOND_TENSILE), doc="(b,) F_t0 [N]")
    compressive = property(lambda self: self._column(BOND_COMPRESSIVE), doc="(b,) F_c0 [N]")
    cohesion = property(lambda self: self._column(BOND_COHESION), doc="(b,) F_coh0 [N]")
    tan_phi = property(lambda self: self._column(BOND_TAN_PHI), doc="(b,) tan(phi_b)")

    def kernel_args(self):
        """(i, j, rest_length, kind, constants, rate_table, shear.T, intact, break_time,
        break_mode, break_fn, break_fs, force.T, break_energy): ``shear`` and ``force`` as their
        (3, b) transposes, C-contiguous (:meth:`_column_major`; numba types a column-major
        (b, 3) array of one or no bond as row-major, a transpose always alike), which the
        kernels index as ``[component, bond]`` or view as (b, 3) again (``.T``)."""
        self._column_major()  # should an assignment have replaced one
        return (self.i, self.j, self.rest_length, self.kind, self.constants, self.rate_table,
                self.shear.T, self.intact, self.break_time, self.break_mode, self.break_fn,
                self.break_fs, self.force.T, self.break_energy)


@dataclass
class Walls:
    """Rigid walls: planes (point, inward normal) and inner surfaces of vertical cylinders.

    Attributes
    ----------
    kind : (k,) int64
        WALL_PLANE or WALL_CYLINDER.
    point : (k, 3) float64
        A point of the plane, or a point of the cylinder's axis [m].
    normal : (k, 3) float64
        Unit normal pointing into the domain (plane), or the axis direction (cylinder).
    radius : (k,) float64
        Inner radius of a cylinder [m] (unused for planes).
    velocity : (k, 3) float64
        Velocity of a plane [m/s]; its point moves with it.
    e_star, g_star : (k, m) float64
        E* and G* [Pa] between the wall and each element material.
    friction, alpha : (k,) float64
        Coulomb coefficient and Tsuji dashpot coefficient alpha(e) of each wall.
    history : (n, k, 3) float64
        Tangential spring of each element-wall contact [m].
    force : (n, k, 3) float64
        Force of each wall on each element [N] at the last evaluation.
    touching : (n,) int64
        Bit w set while the element touches wall w: the kernels read one word per element and
        touch ``history`` and ``force`` only where it is set (at most 63 walls).
    work : (k, 4) float64
        Per wall: its total force on the elements at the last evaluation [N] (3) and the work it
        has done on them by moving at a prescribed velocity since the start [J] (a force-driven
        piston is a body of its own: its plane does no such work, see Piston).
    near : (n,) int64
        Bit w set where the element was within reach of wall w (the skin, 2 skin for a plane)
        or touched it at the last neighbour build (:mod:`.wall_reach`): a wall that has not
        moved since (a plane: not towards the elements by more than the skin) is evaluated for
        these elements only.
    near_geometry : (k, 8) float64
        Each wall's point (3), normal (3), radius and kind when ``near`` was marked; NaN before
        (every wall then counts as moved, and is evaluated for every element).
    """

    kind: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    radius: np.ndarray
    velocity: np.ndarray
    e_star: np.ndarray
    g_star: np.ndarray
    friction: np.ndarray
    alpha: np.ndarray
    history: np.ndarray
    force: np.ndarray
    touching: np.ndarray = field(default=None)
    work: np.ndarray = field(default=None)
    near: np.ndarray = field(default=None)
    near_geometry: np.ndarray = field(default=None)

    def __post_init__(self) -> None:
        if len(self.kind) > 63:
            raise ValueError(f"{len(self.kind)} walls: at most 63 are supported")
        if self.touching is None:
            self.touching = np.zeros(self.history.shape[0], dtype=np.int64)
        if self.work is None:
            self.work = np.zeros((len(self.kind), 4))
        if self.near is None:
            self.near = np.zeros(self.history.shape[0], dtype=np.int64)
        if self.near_geometry is None:
            self.near_geometry = np.full((len(self.kind), 8), np.nan)

    @property
    def count(self) -> int:
        return len(self.kind)

    def kernel_args(self):
        """(kind, point, normal, radius, velocity, e_star, g_star, friction, alpha, history, force,
        touching, work, near, near_geometry)."""
        return (self.kind, self.point, self.normal, self.radius, self.velocity, self.e_star,
                self.g_star, self.friction, self.alpha, self.history, self.force, self.touching,
                self.work, self.near, self.near_geometry)


@dataclass
class Piston:
    """A rigid plate with one degree of freedom (vertical), acting as wall ``wall``.

    m_p z'' = -F_load(t) + R_z + m_p g_z, R_z the bed's reaction on the plate (docs/physics.md
    section 5).
    In velocity mode the plate's vertical velocity follows ``values`` instead.

    Attributes
    ----------
    wall : int
        Index of the plane wall that the piston is.
    mass : float
        m_p [kg].
    mode : int
        PISTON_FORCE: force-driven (``values`` are the downward load [N]); PISTON_VELOCITY:
        prescribed velocity [m/s].
    times, values : (p,) float64
        Piecewise-linear table of the load or velocity, held constant outside.
    reaction : float
        R_z of the last evaluation [N].
    """

    wall: int
    mass: float
    mode: int
    times: np.ndarray
    values: np.ndarray
    reaction: float = 0.0

    def kernel_args(self):
        return (self.wall, self.mass, self.mode, self.times, self.values)
