"""The scenario schema: the TOML tables of a crushing run as plain, validated, frozen data.

A scenario has the tables ``[material]``, ``[bond]``, ``[contact]``, ``[grains]``, ``[packing]``,
``[container]`` (with ``[container.bottom]``, ``[container.cylinder]``, ``[container.piston]``),
``[piston]``, ``[run]`` and ``[output]`` (README.md lists every key).  Each table is a pydantic
model that checks its own values (types, ranges, unknown keys); the rules that join several keys
live in :mod:`granfrag.scenario.loading`, the engine records in :mod:`granfrag.scenario.records`.
Nothing here imports the engine.

SI units throughout (m, kg, s, N, Pa); angles in degrees where the key says ``_deg``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import (BaseModel, ConfigDict, Field, PrivateAttr, ValidationInfo,
                      field_validator)

RIGID = "rigid"

# Magnitude bounds (SI), far beyond any granular material or crusher, that keep every product and
# quotient of the run's arithmetic finite: a value outside them is a typo or a unit slip.
MAX_LENGTH = 1.0e3        # m
MIN_LENGTH = 1.0e-9       # m (element and grain radii)
MAX_MODULUS = 1.0e15      # Pa (diamond: 1.2e12)
MAX_DENSITY = 1.0e6       # kg/m^3 (osmium: 2.3e4)
MIN_DENSITY = 1.0e-3      # kg/m^3
MAX_FORCE = 1.0e15        # N (bond strengths, stiffness x length)
MAX_STRENGTH = 1.0e21     # f of any strength basis: N, N/m or Pa (1e15 N on a 1e-6 m element)
MAX_STIFFNESS = 1.0e18    # N/m
MIN_MASS, MAX_MASS = 1.0e-15, 1.0e12   # kg (piston)
MAX_TIME = 1.0e6          # s
MAX_SNAPSHOTS = 100       # snapshot figures
MAX_GRAVITY = 1.0e6       # m/s^2
MAX_WEIBULL_MODULUS = 1.0e3  # bond.disorder_modulus (m = 1000: a scatter of 0.13 %, no disorder)

def _at_least(v: float, bound: float, unit: str) -> float:
    if v < bound:
        raise ValueError(f"must be >= {bound:g} {unit} (a smaller value is a unit slip)")
    return v


# --- the schema --------------------------------------------------------------------------------
class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class MaterialConfig(_Table):
    """``[material]``: the grains' solid."""

    young_modulus: float = Field(gt=0, le=MAX_MODULUS, description="E [Pa]")
    poisson_ratio: float = Field(gt=-1.0, lt=0.5, description="nu [-]")
    density: float = Field(gt=0, le=MAX_DENSITY, description="rho [kg/m^3] of the grain")

    @field_validator("density")
    @classmethod
    def _not_tiny(cls, v):
        return _at_least(v, MIN_DENSITY, "kg/m^3")


class BondConfig(_Table):
    """``[bond]``: springs between touching elements of a grain and their strengths."""

    stiffness: Literal["elastic", "ratio", "explicit"] = "elastic"
    shear_ratio: Optional[float] = Field(None, gt=0, description="k_s/k_n (stiffness = 'ratio')")
    normal_stiffness: Optional[float] = Field(None, gt=0, le=MAX_STIFFNESS,
                                              description="k_n [N/m] ('explicit')")
    shear_stiffness: Optional[float] = Field(None, gt=0, le=MAX_STIFFNESS,
                                             description="k_s [N/m] ('explicit')")
    strength_basis: Literal["force", "per_radius", "per_area"] = "force"
    tensile_strength: float = Field(gt=0, le=MAX_STRENGTH,
                                    description="f_t: F_t0 = f_t r^p [N], p by strength_basis")
    compressive_strength: float = Field(gt=0, le=MAX_STRENGTH, description="f_c: F_c0 = f_c r^p [N]")
    cohesion: float = Field(gt=0, le=MAX_STRENGTH, description="f_coh: F_coh0 = f_coh r^p [N]")
    friction_angle_deg: Union[float, Literal["derived"]] = "derived"
    rate_dependent: bool = True
    rate_unit: float = Field(1.0e-6, gt=0, description="strain rate at x = 0 [1/s]")
    damping_ratio: float = Field(0.0, ge=0, lt=1)
    disorder: Literal["none", "bond", "grain"] = "none"
    disorder_modulus: Optional[float] = Field(
        None, validate_default=True,
        description="Weibull modulus m_b of the mean-1 strength factors (disorder 'bond'/'grain')")

    @field_validator("disorder_modulus")
    @classmethod
    def _modulus(cls, v, info: ValidationInfo):
        disorder = info.data.get("disorder")  # absent when disorder itself was refused
        if v is None:
            if disorder in ("bond", "grain"):
                raise ValueError(f"required with bond.disorder = {disorder!r}: the Weibull modulus "
                                 "m_b > 0 of the strength factors (brittle grains: about 2-10)")
            return v
        if disorder == "none":
            raise ValueError("only used with bond.disorder = 'bond' or 'grain' (here 'none')")
        if not 0 < v <= MAX_WEIBULL_MODULUS:
            raise ValueError(f"must be > 0 and <= {MAX_WEIBULL_MODULUS:g} (the Weibull modulus "
                             "m_b of the strength factors; brittle grains: about 2-10)")
        return v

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
    tangential_stiffness: Optional[float] = Field(None, gt=0, le=MAX_STIFFNESS,
                                                  description="k_t [N/m] ('constant')")


class GrainsConfig(_Table):
    """``[grains]``: spherical grains filled with equal elements."""

    count: int = Field(gt=0)
    radius: float = Field(gt=0, le=MAX_LENGTH, description="R [m]")
    element_radius: float = Field(gt=0, le=MAX_LENGTH, description="r [m]")
    lattice: Literal["hcp", "fcc", "cubic"] = "hcp"
    orientation: Literal["random", "aligned"] = "random"
    element_density: Literal["grain", "material"] = "grain"

    @field_validator("radius", "element_radius")
    @classmethod
    def _not_tiny(cls, v):
        return _at_least(v, MIN_LENGTH, "m")


class PackingConfig(_Table):
    """``[packing]``: where the grain centres go."""

    kind: Literal["lattice", "random", "poured"] = "random"
    seed: Optional[int] = Field(None, ge=0, description="default: run.seed")
    height: Optional[float] = Field(None, gt=0, le=MAX_LENGTH,
                                    description="region filled [m]; default from fraction")
    fraction: float = Field(0.3, gt=0, lt=0.55, description="target fraction giving the default height")
    gap: float = Field(0.0, ge=0, le=MAX_LENGTH, description="least clearance between grains [m]")
    settle_time: float = Field(1.0, gt=0, le=MAX_TIME, description="'poured': most settling time [s]")
    settle_damping: float = Field(0.3, ge=0, lt=1, description="'poured': Cundall local damping")
    settle_speed: float = Field(0.02, gt=0, description="'poured': settled once the spheres' "
                                "root-mean-square speed is below this [m/s] (and they stop sinking)")


class BedConfig(_Table):
    """``[bed]``: preparing the bed of bonded clusters, settled in contact, before the load starts."""

    prepare: bool = Field(True, description="settle the clusters (false: clusters float in their "
                                            "packed spheres, as packed)")
    file: Optional[str] = Field(None, description="bed file to reuse, or to write once prepared")
    cache: bool = Field(True, description="keep prepared beds in the user cache folder")
    method: Literal["rigid", "bonded"] = Field(
        "rigid", description="settle the clusters as rigid bodies, then switch their bonds on "
        "unloaded ('rigid'), or settle them bonded throughout ('bonded'; docs/physics.md 5)")
    pack_ratio: float = Field(0.9, gt=0.5, le=1, description="pour spheres of this fraction of "
                              "the cluster's extent, then push the clusters apart (docs/physics.md 5)")
    softening: float = Field(10.0, ge=1, le=1000, description="contact stiffness divided by this "
                             "while the bed compacts (bonds as much as keeps dt stable)")
    compaction_gravity: float = Field(1.0, ge=1, le=10, description="gravity while the bed "
                                      "compacts, in multiples of [run] gravity")
    rigid_step: float = Field(1.0, gt=0, le=1, description="time step of the rigid clusters "
                              "as a fraction of their contact time scale (method 'rigid'; 0.5 at "
                              "R/r = 10, docs/physics.md 5)")
    settle_damping: float = Field(0.3, ge=0, lt=1, description="Cundall local damping while settling")
    settle_speed: float = Field(2.0e-3, gt=0, description="at rest once the elements' root-mean-"
                                "square speed stays below this [m/s] over quiet_time")
    quiet_time: float = Field(2.0e-3, gt=0, description="[s]: see settle_speed")
    settle_time: float = Field(0.5, gt=0, description="most settling time [s]")
    min_time: float = Field(5.0e-3, ge=0, description="least settling time [s]")
    max_broken: float = Field(1.0e-4, ge=0, lt=1, description="refuse a bed whose own weight "
                              "breaks more than this fraction of its bonds while it settles")
    max_bond_load: float = Field(0.5, gt=0, le=1, description="refuse a bed whose weight loads a "
                                 "bond beyond this fraction of its quasi-static strength")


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

    diameter: float = Field(gt=0, le=MAX_LENGTH, description="inner diameter [m]")
    bottom: WallConfig = WallConfig()
    cylinder: WallConfig = WallConfig()
    piston: WallConfig = WallConfig()


class PistonConfig(_Table):
    """``[piston]``: a rigid plate of mass m_p driven by a load table or a prescribed velocity."""

    mass: float = Field(gt=0, le=MAX_MASS, description="m_p [kg]")
    drive: Literal["force", "pressure", "velocity"] = "force"
    table: Optional[list[list[float]]] = None
    file: Optional[str] = None
    gap: float = Field(0.0, ge=0, le=MAX_LENGTH, description="initial gap above the highest element, or above the plate's resting place on a prepared bed [m]")

    @field_validator("mass")
    @classmethod
    def _not_tiny(cls, v):
        return _at_least(v, MIN_MASS, "kg")


class RunConfig(_Table):
    """``[run]``: time integration."""

    dt: Union[float, Literal["auto"]] = "auto"
    duration: float = Field(gt=0, le=MAX_TIME, description="simulated time [s]")
    threads: int = Field(0, ge=0, description="numba threads (0: all)")
    seed: int = Field(0, ge=0)
    gravity: list[float] = Field(default_factory=lambda: [0.0, 0.0, -9.81], min_length=3,
                                 max_length=3)
    local_damping: float = Field(0.0, ge=0, lt=1)
    skin: Optional[float] = Field(None, gt=0, le=MAX_LENGTH, description="Verlet skin [m]")
    max_overlap: float = Field(0.5, gt=0, le=2,
                               description="stop when a contact overlaps more than this x r")

    @field_validator("gravity")
    @classmethod
    def _gravity(cls, v):
        if not all(abs(c) <= MAX_GRAVITY for c in v):
            raise ValueError(f"each component must lie in [-{MAX_GRAVITY:g}, {MAX_GRAVITY:g}] m/s^2")
        return v

    @field_validator("dt", mode="before")
    @classmethod
    def _dt(cls, v):
        if v == "auto":
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ValueError("must be 'auto' or a number of seconds > 0")
        return float(v)


OUTPUT_KINDS = ("hdf5", "csv", "vtk", "figures", "viewer")


class OutputConfig(_Table):
    """``[output]``: what is written and how often."""

    interval: Optional[float] = Field(None, gt=0, description="time series [s]; default duration/200")
    frame_interval: Optional[float] = Field(None, gt=0, description="frames [s]; default duration/10")
    outputs: list[Literal["hdf5", "csv", "vtk", "figures", "viewer"]] = Field(
        default_factory=lambda: list(OUTPUT_KINDS))
    snapshot_times: Optional[list[float]] = Field(None, max_length=MAX_SNAPSHOTS)
    checkpoint_interval: Optional[float] = Field(
        None, gt=0, description="checkpoint.h5 every this much simulated time [s]; default: only "
                                "when a run is stopped by SIGINT or SIGTERM")


    @field_validator("outputs")
    @classmethod
    def _viewer_reads_results(cls, v):
        if "viewer" in v and "hdf5" not in v:
            raise ValueError('"viewer" is written from results.h5: add "hdf5" or leave "viewer" out')
        return v


class Scenario(_Table):
    """A validated scenario (see the module docstring); build it with :func:`load_scenario`."""

    title: str = ""
    material: MaterialConfig
    bond: BondConfig
    contact: ContactConfig = ContactConfig()
    grains: GrainsConfig
    packing: PackingConfig = PackingConfig()
    bed: BedConfig = BedConfig()
    container: ContainerConfig
    piston: PistonConfig
    run: RunConfig
    output: OutputConfig = OutputConfig()

    _source: Optional[Path] = PrivateAttr(None)
    _raw: dict = PrivateAttr(default_factory=dict)
    _load: tuple = PrivateAttr(None)  # (times [s], values) read once by the loader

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
