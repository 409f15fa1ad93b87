"""The targets of ``granfrag calibrate``: a material's measured properties, read from a TOML file
and checked before any work (every problem at once, ``key = value: rule``).

    [crush]                 # granfrag lab crush
    strength = 0.6e6        # mean sigma_c [Pa]
    weibull_modulus = 6     # optional: the scatter of sigma_c (sets bond.disorder)
    tolerance = 0.05        # relative
    samples = 16
    speed = 0.05            # platen speed [m/s]
    [compression]           # granfrag lab compression
    young_modulus = 1.0e9   # [Pa]
    poisson_ratio = 0.2
    strength = 5.0e6        # UCS [Pa], optional
    [tension]               # granfrag lab tension (Brazilian)
    strength = 0.8e6        # [Pa]

Targets that a lattice of normal and shear springs cannot meet are refused with the reason
(:func:`feasibility`): a Poisson ratio of 1/4 or more (docs/physics.md section 9), a compressive
strength not above the tensile strength.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError

#: The Poisson ratio a lattice of normal and shear springs (k_s > 0) stays below.
NU_BOUND = 0.25


class _Test(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    tolerance: float = Field(0.05, gt=0, lt=1, description="relative tolerance of each target")
    samples: int = Field(16, ge=1, le=10000)
    speed: float = Field(0.05, gt=0, lt=1e3, description="platen speed [m/s]")
    platen_friction: float = Field(0.3, ge=0, le=10)
    time_step: float = Field(1.0, gt=0, le=1, description="fraction of the largest stable step")


class CrushTargets(_Test):
    strength: Optional[float] = Field(None, gt=0, lt=1e12, description="mean sigma_c [Pa]")
    weibull_modulus: Optional[float] = Field(None, gt=0.1, lt=1e3)


class CompressionTargets(_Test):
    samples: int = Field(1, ge=1, le=1000)
    young_modulus: Optional[float] = Field(None, gt=0, lt=1e15, description="E [Pa]")
    poisson_ratio: Optional[float] = Field(None, gt=-1, lt=0.5)
    strength: Optional[float] = Field(None, gt=0, lt=1e12, description="UCS [Pa]")
    across: int = Field(12, ge=4, le=60)


class TensionTargets(_Test):
    samples: int = Field(1, ge=1, le=1000)
    strength: Optional[float] = Field(None, gt=0, lt=1e12, description="sigma_t [Pa]")
    across: int = Field(12, ge=4, le=60)


class Targets(BaseModel):
    """The three tables of a targets file; a table may be left out."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    crush: Optional[CrushTargets] = None
    compression: Optional[CompressionTargets] = None
    tension: Optional[TensionTargets] = None

    def strengths(self) -> dict[str, float]:
        """{test: target strength [Pa]} of the tests that have one."""
        out = {}
        for name in ("crush", "compression", "tension"):
            t = getattr(self, name)
            if t is not None and t.strength is not None:
                out[name] = t.strength
        return out


class TargetsError(ValueError):
    """Targets that are malformed or cannot be met together (the message lists every problem)."""


def feasibility(t: Targets) -> list[str]:
    """Why these targets cannot be met together (empty when they can)."""
    problems = []
    c = t.compression
    if c is not None and c.poisson_ratio is not None and c.poisson_ratio >= NU_BOUND:
        problems.append(f"compression.poisson_ratio = {c.poisson_ratio:g}: a lattice of normal and "
                        f"shear springs (k_s > 0) cannot exceed nu = 1/4 (docs/physics.md section "
                        "9); leave it out or lower it")
    if (c is not None and c.strength is not None and t.tension is not None
            and t.tension.strength is not None and c.strength <= t.tension.strength):
        problems.append(f"compression.strength = {c.strength:g} Pa is not above tension.strength "
                        f"= {t.tension.strength:g} Pa: no brittle solid is weaker in compression")
    if not t.strengths() and (c is None or (c.young_modulus is None and c.poisson_ratio is None)):
        problems.append("no target: give at least one of crush.strength, compression.strength, "
                        "young_modulus or poisson_ratio, tension.strength")
    if t.crush is not None and t.crush.weibull_modulus is not None and t.crush.samples < 8:
        problems.append(f"crush.samples = {t.crush.samples}: a Weibull modulus needs at least 8 "
                        "samples per evaluation")
    return problems


def load_targets(path) -> Targets:
    """Read and check a targets file; raise :class:`TargetsError` listing every problem."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise TargetsError(f"{path}: cannot read the targets ({exc})") from None
    try:
        targets = Targets(**data)
    except ValidationError as exc:
        lines = []
        for e in exc.errors():
            key = ".".join(str(p) for p in e["loc"])
            lines.append(f"{key} = {e.get('input')!r}: {e['msg']}")
        raise TargetsError(f"{path}:\n" + "\n".join(lines)) from None
    problems = feasibility(targets)
    if problems:
        raise TargetsError(f"{path}: these targets cannot be met:\n" + "\n".join(problems))
    return targets
