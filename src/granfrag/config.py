"""The scenario file: a TOML description of a crushing run, validated before any work is done.

A scenario has the tables ``[material]``, ``[bond]``, ``[contact]``, ``[grains]``, ``[packing]``,
``[container]`` (with ``[container.bottom]``, ``[container.cylinder]``, ``[container.piston]``),
``[piston]``, ``[run]`` and ``[output]`` (README.md lists every key).  :func:`load_scenario` parses
the file with :mod:`tomllib`, checks every value with pydantic (unknown keys are errors), then the
rules that join several keys (element radius below grain radius, grains that fit the cylinder, a
load table increasing in time, a readable CSV, a stable dt).  Every problem is reported at once as
one line ``key = value: rule`` in a :class:`ScenarioError`; nothing is built before it passes.

:func:`derived_quantities` gives what ``granfrag validate`` prints: element and bond counts, the
spring stiffnesses, the lattice's effective E and nu, masses, the time step and its stable limit,
the bond strain at each failure limit F / (k_n d0) and the Hertz overlap at each bond strength
relative to r, with warnings where they are physically doubtful.

SI units throughout (m, kg, s, N, Pa); angles in degrees where the key says ``_deg``.
"""
from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator

RIGID = "rigid"

#: Warning thresholds of :func:`derived_quantities`.
MAX_FAILURE_STRAIN = 0.10   # bond strain at a failure limit above this is doubtful for a brittle solid
MAX_OVERLAP_RATIO = 0.30    # Hertz overlap / r above this is beyond the small-strain Hertz theory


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
            lines.append(f"  {key} = {_show(value)}: {rule}" if value is not _MISSING
                         else f"  {key}: {rule}")
        return "\n".join(lines)


_MISSING = object()


def _show(value) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, dict):
        return "{" + ", ".join(sorted(value)) + "}"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --- the schema --------------------------------------------------------------------------------
class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class MaterialConfig(_Table):
    """``[material]``: the grains' solid."""

    young_modulus: float = Field(gt=0, description="E [Pa]")
    poisson_ratio: float = Field(gt=-1.0, lt=0.5, description="nu [-]")
    density: float = Field(gt=0, description="rho [kg/m^3] of the grain")


class BondConfig(_Table):
    """``[bond]``: springs between touching elements of a grain and their strengths."""

    stiffness: Literal["elastic", "ratio", "explicit"] = "elastic"
    shear_ratio: Optional[float] = Field(None, gt=0, description="k_s/k_n (stiffness = 'ratio')")
    normal_stiffness: Optional[float] = Field(None, gt=0, description="k_n [N/m] ('explicit')")
    shear_stiffness: Optional[float] = Field(None, gt=0, description="k_s [N/m] ('explicit')")
    tensile_strength: float = Field(gt=0, description="F_t0 [N]")
    compressive_strength: float = Field(gt=0, description="F_c0 [N]")
    cohesion: float = Field(gt=0, description="F_coh0 [N]")
    friction_angle_deg: Union[float, Literal["derived"]] = "derived"
    rate_dependent: bool = True
    rate_unit: float = Field(1.0e-6, gt=0, description="strain rate at x = 0 [1/s]")
    damping_ratio: float = Field(0.0, ge=0, lt=1)

    @field_validator("friction_angle_deg", mode="before")
    @classmethod
    def _angle(cls, v):
        if v == "derived":
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 90:
            raise ValueError("must be 'derived' or a number of degrees in [0, 90)")
        return float(v)


class ContactConfig(_Table):
    """``[contact]``: Hertz-Mindlin contact between unbonded elements."""

    restitution: float = Field(0.5, gt=0, le=1)
    friction: float = Field(0.1, ge=0)
    tangential: Literal["mindlin", "constant"] = "mindlin"
    tangential_stiffness: Optional[float] = Field(None, gt=0, description="k_t [N/m] ('constant')")


class GrainsConfig(_Table):
    """``[grains]``: spherical grains filled with equal elements."""

    count: int = Field(gt=0)
    radius: float = Field(gt=0, description="R [m]")
    element_radius: float = Field(gt=0, description="r [m]")
    lattice: Literal["hcp", "fcc", "cubic"] = "hcp"
    orientation: Literal["random", "aligned"] = "random"
    element_density: Literal["grain", "material"] = "grain"


class PackingConfig(_Table):
    """``[packing]``: where the grain centres go."""

    kind: Literal["lattice", "random", "poured"] = "random"
    seed: Optional[int] = Field(None, ge=0, description="default: run.seed")
    height: Optional[float] = Field(None, gt=0, description="region filled [m]; default from fraction")
    fraction: float = Field(0.3, gt=0, lt=0.55, description="target fraction giving the default height")
    gap: float = Field(0.0, ge=0, description="least clearance between grains [m]")
    settle_time: float = Field(1.0, gt=0, description="'poured': most settling time [s]")
    settle_damping: float = Field(0.3, ge=0, lt=1, description="'poured': Cundall local damping")
    settle_speed: float = Field(0.02, gt=0, description="'poured': settled below this speed [m/s]")


class WallConfig(_Table):
    """One wall's material and contact coefficients (default: steel, frictionless)."""

    young_modulus: Union[float, Literal["rigid"]] = 210e9
    poisson_ratio: float = Field(0.3, gt=-1.0, lt=0.5)
    friction: float = Field(0.0, ge=0)
    restitution: float = Field(0.5, gt=0, le=1)

    @field_validator("young_modulus", mode="before")
    @classmethod
    def _modulus(cls, v):
        if v == RIGID:
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ValueError("must be 'rigid' or a finite number > 0 Pa")
        return float(v)


class ContainerConfig(_Table):
    """``[container]``: a vertical cylinder on a bottom plane, closed by the piston."""

    diameter: float = Field(gt=0, description="inner diameter [m]")
    bottom: WallConfig = WallConfig()
    cylinder: WallConfig = WallConfig()
    piston: WallConfig = WallConfig()


class PistonConfig(_Table):
    """``[piston]``: a rigid plate of mass m_p driven by a load table or a prescribed velocity."""

    mass: float = Field(gt=0, description="m_p [kg]")
    drive: Literal["force", "pressure", "velocity"] = "force"
    table: Optional[list[list[float]]] = None
    file: Optional[str] = None
    gap: float = Field(0.0, ge=0, description="initial gap above the highest grain [m]")


class RunConfig(_Table):
    """``[run]``: time integration."""

    dt: Union[float, Literal["auto"]] = "auto"
    duration: float = Field(gt=0, description="simulated time [s]")
    threads: int = Field(0, ge=0, description="numba threads (0: all)")
    seed: int = Field(0, ge=0)
    gravity: list[float] = Field(default_factory=lambda: [0.0, 0.0, -9.81], min_length=3,
                                 max_length=3)
    local_damping: float = Field(0.0, ge=0, lt=1)
    skin: Optional[float] = Field(None, gt=0, description="Verlet skin [m]")
    max_overlap: float = Field(0.5, gt=0, le=2,
                               description="stop when a contact overlaps more than this x r")

    @field_validator("dt", mode="before")
    @classmethod
    def _dt(cls, v):
        if v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ValueError("must be 'auto' or a number of seconds > 0")
        return float(v)


OUTPUT_KINDS = ("hdf5", "csv", "vtk", "figures")


class OutputConfig(_Table):
    """``[output]``: what is written and how often."""

    interval: Optional[float] = Field(None, gt=0, description="time series [s]; default duration/200")
    frame_interval: Optional[float] = Field(None, gt=0, description="frames [s]; default duration/10")
    outputs: list[Literal["hdf5", "csv", "vtk", "figures"]] = Field(
        default_factory=lambda: list(OUTPUT_KINDS))
    snapshot_times: Optional[list[float]] = None


class Scenario(_Table):
    """A validated scenario (see the module docstring); build it with :func:`load_scenario`."""

    title: str = ""
    material: MaterialConfig
    bond: BondConfig
    contact: ContactConfig = ContactConfig()
    grains: GrainsConfig
    packing: PackingConfig = PackingConfig()
    container: ContainerConfig
    piston: PistonConfig
    run: RunConfig
    output: OutputConfig = OutputConfig()

    _source: Optional[Path] = PrivateAttr(None)
    _raw: dict = PrivateAttr(default_factory=dict)
    _load: tuple = PrivateAttr(None)

    # --- resolved values ---------------------------------------------------------------------
    @property
    def source(self) -> Optional[Path]:
        """The scenario file, if it came from one."""
        return self._source

    @property
    def raw(self) -> dict:
        """The parsed TOML tables, as written."""
        return self._raw

    @property
    def piston_area(self) -> float:
        """pi D^2 / 4 [m^2]."""
        return math.pi * self.container.diameter ** 2 / 4.0

    def load_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], values) of the piston drive: force [N] (pressure x area) or velocity [m/s]."""
        if self._load is None:
            self._load = _read_load(self, None)
        t, v = self._load
        scale = self.piston_area if self.piston.drive == "pressure" else 1.0
        return t.copy(), v * scale

    @property
    def packing_seed(self) -> int:
        return self.run.seed if self.packing.seed is None else self.packing.seed

    @property
    def series_interval(self) -> float:
        return self.output.interval or self.run.duration / 200.0

    @property
    def frame_interval(self) -> float:
        return self.output.frame_interval or self.run.duration / 10.0

    @property
    def snapshot_times(self) -> list[float]:
        if self.output.snapshot_times is not None:
            return list(self.output.snapshot_times)
        d = self.run.duration
        return [0.0, d / 3.0, 2.0 * d / 3.0, d]

    def material_record(self):
        from .physics.materials import Material

        m = self.material
        return Material(m.young_modulus, m.poisson_ratio, m.density)

    def wall_material(self, name: str):
        from .physics.materials import Material

        w = getattr(self.container, name)
        e = math.inf if w.young_modulus == RIGID else w.young_modulus
        return Material(e, w.poisson_ratio, 1.0)

    def bond_law(self):
        from .physics.bonds import BondLaw

        b = self.bond
        return BondLaw(stiffness=b.stiffness, young_modulus=self.material.young_modulus,
                       poisson_ratio=self.material.poisson_ratio,
                       shear_ratio=b.shear_ratio if b.shear_ratio is not None else 0.1,
                       normal_stiffness=b.normal_stiffness or 0.0,
                       shear_stiffness=b.shear_stiffness or 0.0,
                       tensile_strength=b.tensile_strength,
                       compressive_strength=b.compressive_strength, cohesion=b.cohesion,
                       friction_angle=(None if b.friction_angle_deg == "derived"
                                       else math.radians(b.friction_angle_deg)),
                       rate_dependent=b.rate_dependent, rate_unit=b.rate_unit,
                       damping_ratio=b.damping_ratio)

    def contact_law(self):
        from .physics.contact import ContactLaw

        c = self.contact
        return ContactLaw(restitution=c.restitution, friction=c.friction, tangential=c.tangential,
                          tangential_stiffness=c.tangential_stiffness or 0.0)


# --- loading ---------------------------------------------------------------------------------
def _dotted(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _allowed_keys(loc) -> list[str]:
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        fld = getattr(model, "model_fields", {}).get(part)
        if fld is None:
            return []
        model = fld.annotation
    return sorted(getattr(model, "model_fields", {}))


def _problems_from_pydantic(err: ValidationError) -> list[tuple[str, Any, str]]:
    problems = []
    for e in err.errors(include_url=False):
        loc = tuple(e["loc"])
        kind = e["type"]
        value = e.get("input", _MISSING)
        msg = e["msg"]
        if kind == "extra_forbidden":
            allowed = _allowed_keys(loc)
            msg = "unknown key" + (f" (allowed here: {', '.join(allowed)})" if allowed else "")
        elif kind == "missing":
            msg = "required key is missing"
            value = _MISSING
        else:
            msg = msg.replace("Value error, ", "").replace("Input should be", "must be")
        problems.append((_dotted(loc), value, msg))
    # one line per key (a union field reports each branch)
    seen, unique = set(), []
    for p in problems:
        if p[0] not in seen:
            seen.add(p[0])
            unique.append(p)
    return unique


def _read_load(scn: Scenario, problems: list | None) -> tuple[np.ndarray, np.ndarray]:
    """The piston table from ``piston.table`` or the CSV ``piston.file`` (relative to the file)."""

    def fail(key, value, rule):
        if problems is None:
            raise ScenarioError([(key, value, rule)], scn.source)
        problems.append((key, value, rule))
        return np.zeros(1), np.zeros(1)

    p = scn.piston
    if (p.table is None) == (p.file is None):
        return fail("piston", {k for k in ("table", "file") if getattr(p, k) is not None},
                    "give exactly one of piston.table ([[t, value], ...]) or piston.file (CSV)")
    if p.table is not None:
        key = "piston.table"
        rows = p.table
        for k, row in enumerate(rows):
            if len(row) != 2:
                return fail(f"{key}[{k}]", row, "each row must be [time s, value]")
    else:
        key = "piston.file"
        base = scn.source.parent if scn.source is not None else Path.cwd()
        path = (base / p.file) if not Path(p.file).is_absolute() else Path(p.file)
        try:
            with open(path, newline="") as fh:
                lines = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            return fail(key, p.file, f"cannot read {path}: {exc.strerror or exc}")
        rows = []
        for k, r in enumerate(lines):
            try:
                if len(r) != 2:
                    raise ValueError
                rows.append([float(r[0]), float(r[1])])
            except ValueError:
                if k == 0 and not rows:  # a header line
                    continue
                return fail(key, p.file, f"line {k + 1} ({','.join(r)!r}) is not two numeric "
                                         "columns: time [s], value")
    if len(rows) < 1:
        return fail(key, p.file if p.file else rows, "needs at least one row [time s, value]")
    a = np.array(rows, dtype=float)
    if not np.all(np.isfinite(a)):
        return fail(key, p.file or rows, "all entries must be finite numbers")
    if np.any(np.diff(a[:, 0]) <= 0):
        k = int(np.flatnonzero(np.diff(a[:, 0]) <= 0)[0]) + 1
        return fail(key, p.file or rows, f"times must increase strictly (row {k}: t = {a[k, 0]:g} s "
                                         f"after {a[k - 1, 0]:g} s)")
    if a[0, 0] < 0:
        return fail(key, p.file or rows, "times must be >= 0 s")
    if p.drive != "velocity" and np.any(a[:, 1] < 0):
        return fail(key, p.file or rows, f"a {p.drive} must be >= 0 (it pushes the piston down)")
    return a[:, 0].copy(), a[:, 1].copy()


def _cross_checks(scn: Scenario) -> list[tuple[str, Any, str]]:
    problems: list[tuple[str, Any, str]] = []
    g, b, m = scn.grains, scn.bond, scn.material
    if not g.element_radius < g.radius:
        problems.append(("grains.element_radius", g.element_radius,
                         f"must be smaller than grains.radius = {g.radius:g} m"))
    if not scn.container.diameter > 2.0 * g.radius:
        problems.append(("container.diameter", scn.container.diameter,
                         f"must exceed a grain's diameter 2 x grains.radius = {2 * g.radius:g} m"))
    if b.stiffness == "elastic" and m.poisson_ratio > 0.25:
        problems.append(("material.poisson_ratio", m.poisson_ratio,
                         "with bond.stiffness = 'elastic' must be <= 0.25: a lattice of normal and "
                         "shear springs cannot exceed nu = 1/4 (k_s = k_n (1 - 4 nu)/(1 + nu) < 0); "
                         "use bond.stiffness = 'ratio' with a bond.shear_ratio"))
    if b.stiffness == "ratio" and b.shear_ratio is None:
        problems.append(("bond.shear_ratio", _MISSING, "required with bond.stiffness = 'ratio'"))
    if b.stiffness != "ratio" and b.shear_ratio is not None:
        problems.append(("bond.shear_ratio", b.shear_ratio,
                         f"only used with bond.stiffness = 'ratio' (here {b.stiffness!r})"))
    if b.stiffness == "explicit":
        for k in ("normal_stiffness", "shear_stiffness"):
            if getattr(b, k) is None:
                problems.append((f"bond.{k}", _MISSING, "required with bond.stiffness = 'explicit'"))
    else:
        for k in ("normal_stiffness", "shear_stiffness"):
            if getattr(b, k) is not None:
                problems.append((f"bond.{k}", getattr(b, k),
                                 "only used with bond.stiffness = 'explicit'"))
    if scn.contact.tangential == "constant" and scn.contact.tangential_stiffness is None:
        problems.append(("contact.tangential_stiffness", _MISSING,
                         "required with contact.tangential = 'constant'"))
    if scn.packing.kind == "lattice" and scn.packing.height is not None:
        problems.append(("packing.height", scn.packing.height,
                         "not used with packing.kind = 'lattice' (layers are stacked as needed)"))
    if scn.packing.kind == "poured" and not any(scn.run.gravity):
        problems.append(("run.gravity", scn.run.gravity,
                         "packing.kind = 'poured' drops the grains under gravity: it must be non-zero"))
    scn._load = _read_load(scn, problems)
    o = scn.output
    if o.interval is not None and o.interval > scn.run.duration:
        problems.append(("output.interval", o.interval,
                         f"must not exceed run.duration = {scn.run.duration:g} s"))
    if o.frame_interval is not None and o.frame_interval < scn.series_interval * (1 - 1e-9):
        problems.append(("output.frame_interval", o.frame_interval,
                         f"must be >= output.interval = {scn.series_interval:g} s"))
    for k, t in enumerate(o.snapshot_times or []):
        if not 0 <= t <= scn.run.duration:
            problems.append((f"output.snapshot_times[{k}]", t,
                             f"must lie in [0, run.duration = {scn.run.duration:g} s]"))
    for name, law in (("bond", scn.bond_law), ("contact", scn.contact_law)):
        if not problems:
            try:
                law()
            except ValueError as exc:
                problems.append((name, _MISSING, str(exc)))
    return problems


def parse_scenario(data: dict, source: str | Path | None = None, check_geometry: bool = True) -> Scenario:
    """Validate the tables ``data`` (as parsed from TOML); raise :class:`ScenarioError` on any problem.

    ``check_geometry`` also fills one grain and tries the packing, so that the dt limit and the
    room in the cylinder are checked before any run (it needs the geometry package)."""
    try:
        scn = Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(_problems_from_pydantic(err), source) from None
    scn._source = Path(source).resolve() if source is not None else None
    scn._raw = data
    problems = _cross_checks(scn)
    if problems:
        raise ScenarioError(problems, source)
    if check_geometry:
        problems = _geometry_checks(scn)
        if problems:
            raise ScenarioError(problems, source)
    return scn


def load_scenario(path: str | Path, check_geometry: bool = True) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    ScenarioError
        With one line ``key = value: rule`` per problem, before anything is built.

    Examples
    --------
    >>> scn = load_scenario("examples/quick.toml")          # doctest: +SKIP
    >>> scn.grains.count                                    # doctest: +SKIP
    32
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError([("file", str(path), f"cannot read: {exc.strerror or exc}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([("file", str(path), f"not valid TOML: {exc}")], path) from None
    return parse_scenario(data, path, check_geometry)


# --- derived quantities ---------------------------------------------------------------------
@dataclass
class Derived:
    """What a scenario implies, before any run (all SI)."""

    elements_per_grain: int
    bonds_per_grain: int
    elements: int
    bonds: int
    k_n: float
    k_s: float
    e_eff: float
    nu_eff: float
    grain_mass: float
    element_mass: float
    dt: float
    dt_stable_limit: float
    dt_rayleigh: float
    dt_bond: float
    steps: int
    failure_strain: dict[str, float]
    overlap_ratio: dict[str, float]
    load_peak: float
    load_unit: str
    warnings: list[str] = field(default_factory=list)

    def lines(self) -> list[tuple[str, str]]:
        """(label, formatted value) pairs for printing."""
        f = self.failure_strain
        o = self.overlap_ratio
        return [
            ("elements", f"{self.elements} ({self.elements_per_grain} per grain)"),
            ("bonds", f"{self.bonds} ({self.bonds_per_grain} per grain)"),
            ("k_n, k_s", f"{self.k_n:.4g} N/m, {self.k_s:.4g} N/m (k_s/k_n = {self.k_s / self.k_n:.3g})"),
            ("E_eff, nu_eff", f"{self.e_eff:.4g} Pa, {self.nu_eff:.4g} (close-packed lattice)"),
            ("grain mass, element mass", f"{self.grain_mass:.4g} kg, {self.element_mass:.4g} kg"),
            ("dt", f"{self.dt:.4g} s (stable limit {self.dt_stable_limit:.4g} s; Rayleigh "
                   f"{self.dt_rayleigh:.4g} s, bond min(sqrt(m/k_n), sqrt(0.4 m/k_s)) "
                   f"{self.dt_bond:.4g} s)"),
            ("steps", f"{self.steps}"),
            ("bond strain at failure F/(k_n d0)",
             ", ".join(f"{k} {v:.3g}" for k, v in f.items())),
            ("Hertz overlap at bond strength / r",
             ", ".join(f"{k} {v:.3g}" for k, v in o.items())),
            ("peak piston drive", f"{self.load_peak:.4g} {self.load_unit}"),
        ]


def hertz_overlap(force: float, e_star: float, r_star: float) -> float:
    """Overlap delta [m] at which a Hertz contact carries ``force`` [N]:
    F = 4/3 E* sqrt(R*) delta^1.5  (Johnson 1985, eq. 4.22)."""
    return (force / (4.0 / 3.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)


def one_grain(scn: Scenario):
    """A scratch builder holding one grain of the scenario at the origin, and its GrainSet."""
    from .engine.builder import SystemBuilder
    from .geometry.grains import add_grains

    b = SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=scn.contact_law())
    mat = b.add_material(scn.material_record())
    g = scn.grains
    gs = add_grains(b, np.zeros((1, 3)), g.radius, g.element_radius, mat, scn.bond_law(),
                    lattice=g.lattice, orientation="aligned", seed=0,
                    element_density=g.element_density)
    return b, gs


def derived_quantities(scn: Scenario) -> Derived:
    """Counts, stiffnesses, masses, time step and failure measures implied by ``scn``."""
    from .engine.timestep import resolve_time_step, time_step_limits
    from .physics.materials import effective_moduli

    b, _ = one_grain(scn)
    el = b._elements()
    bonds = b._bonds[0][0] if b._bonds else np.zeros((0, 2), dtype=int)
    n_e, n_b = el.count, len(bonds)
    law = scn.bond_law()
    r = scn.grains.element_radius
    kn, ks = law.stiffnesses(r)
    e_eff, nu_eff = law.effective_elasticity(r)
    limits = time_step_limits(el.radius, el.mass, [scn.material.young_modulus] * n_e,
                              [scn.material.poisson_ratio] * n_e, bonds[:, 0], bonds[:, 1],
                              np.full(n_b, kn), np.full(n_b, ks))
    dt = resolve_time_step(scn.run.dt, limits)
    mat = scn.material_record()
    e_star, _ = effective_moduli(mat, mat)
    d0 = 2.0 * r
    strengths = {"tension": law.tensile_strength, "compression": law.compressive_strength,
                 "shear": law.cohesion}
    strain = {k: v / (kn * d0) for k, v in strengths.items()}
    strain["shear"] = law.cohesion / (ks * d0)
    overlap = {k: hertz_overlap(v, e_star, r / 2.0) / r for k, v in strengths.items()}
    gm = float(el.mass.sum()) if scn.grains.element_density == "material" else (
        scn.material.density * 4.0 / 3.0 * math.pi * scn.grains.radius ** 3)
    _, values = scn.load_table()
    d = Derived(n_e, n_b, n_e * scn.grains.count, n_b * scn.grains.count, kn, ks, e_eff, nu_eff,
                gm, float(el.mass.mean()), dt, limits.stable_limit, limits.rayleigh, limits.bond,
                int(math.ceil(scn.run.duration / dt - 1e-9)), strain, overlap,
                float(np.max(np.abs(values))), "m/s" if scn.piston.drive == "velocity" else "N")
    for k, v in strain.items():
        if v > MAX_FAILURE_STRAIN:
            d.warnings.append(
                f"bond {k} limit reached at a strain of {v:.3g} (> {MAX_FAILURE_STRAIN:g}): far "
                "beyond the few 0.1 % at which brittle solids fail, and beyond small-strain springs")
    for k, v in overlap.items():
        if v > MAX_OVERLAP_RATIO:
            d.warnings.append(
                f"an element contact carries the bond {k} strength only at a Hertz overlap of "
                f"{v:.3g} r (> {MAX_OVERLAP_RATIO:g} r): beyond Hertz theory; contacts will "
                "interpenetrate before bonds break")
    if abs(nu_eff - scn.material.poisson_ratio) > 0.01:
        d.warnings.append(f"the bond lattice's Poisson ratio is nu_eff = {nu_eff:.3g}, not "
                          f"material.poisson_ratio = {scn.material.poisson_ratio:g} "
                          f"(bond.stiffness = {scn.bond.stiffness!r})")
    return d


def _geometry_checks(scn: Scenario) -> list[tuple[str, Any, str]]:
    """The checks that need the geometry: the dt limit and room for the grains."""
    problems = []
    try:
        derived_quantities(scn)
    except ImportError:
        return problems  # geometry package not available yet
    except ValueError as exc:
        problems.append(("run.dt", scn.run.dt, str(exc)))
    try:
        from .geometry.packing import PackingError, grain_centres
    except ImportError:
        return problems
    try:
        grain_centres(scn, dry=True)
    except PackingError as exc:
        problems.append((exc.key, exc.value, exc.rule))
    return problems
