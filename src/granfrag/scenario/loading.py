"""Reading a scenario: TOML file -> pydantic schema -> the rules that join keys -> a :class:`Scenario`.

:func:`load_scenario` parses the file with :mod:`tomllib`, checks every value with the schema
(unknown keys are errors), then the rules that join several keys (element radius below grain radius,
grains that fit the cylinder, a load table increasing in time, a readable CSV, a stable dt).  Every
problem is reported at once as one line ``key = value: rule`` in a :class:`ScenarioError`; nothing
is built before it passes.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from ..geometry.packing import PackingError
from . import records
from .budget import budget_problems, step_problems
from .derived import derived_quantities
from .drive import read_load_table
from .errors import MISSING, ScenarioError, cut
from .packing import grain_centres
from .schema import Scenario


def _dotted(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + cut(str(part), 40)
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
        value = e.get("input", MISSING)
        msg = e["msg"]
        if kind == "extra_forbidden":
            allowed = _allowed_keys(loc)
            msg = "unknown key" + (f" (allowed here: {', '.join(allowed)})" if allowed else "")
        elif kind == "missing":
            msg = "required key is missing"
            value = MISSING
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
        problems.append(("bond.shear_ratio", MISSING, "required with bond.stiffness = 'ratio'"))
    if b.stiffness != "ratio" and b.shear_ratio is not None:
        problems.append(("bond.shear_ratio", b.shear_ratio,
                         f"only used with bond.stiffness = 'ratio' (here {b.stiffness!r})"))
    if b.stiffness == "explicit":
        for k in ("normal_stiffness", "shear_stiffness"):
            if getattr(b, k) is None:
                problems.append((f"bond.{k}", MISSING, "required with bond.stiffness = 'explicit'"))
    else:
        for k in ("normal_stiffness", "shear_stiffness"):
            if getattr(b, k) is not None:
                problems.append((f"bond.{k}", getattr(b, k),
                                 "only used with bond.stiffness = 'explicit'"))
    if scn.contact.tangential == "constant" and scn.contact.tangential_stiffness is None:
        problems.append(("contact.tangential_stiffness", MISSING,
                         "required with contact.tangential = 'constant'"))
    if scn.packing.kind == "lattice" and scn.packing.height is not None:
        problems.append(("packing.height", scn.packing.height,
                         "not used with packing.kind = 'lattice' (layers are stacked as needed)"))
    if scn.run.skin is not None and scn.run.skin > 4.0 * g.element_radius:
        problems.append(("run.skin", scn.run.skin,
                         f"must be <= 4 x grains.element_radius = {4 * g.element_radius:g} m (the "
                         "neighbour list grows as the cube of the skin; 0.1-0.5 r is usual)"))
    if scn.packing.kind == "poured" and not any(scn.run.gravity):
        problems.append(("run.gravity", scn.run.gravity,
                         "packing.kind = 'poured' drops the grains under gravity: it must be non-zero"))
    scn._load = read_load_table(scn, problems)
    o = scn.output
    if o.interval is not None and o.interval > scn.run.duration:
        problems.append(("output.interval", o.interval,
                         f"must not exceed run.duration = {scn.run.duration:g} s"))
    if o.frame_interval is not None and o.frame_interval < scn.series_interval * (1 - 1e-9):
        problems.append(("output.frame_interval", o.frame_interval,
                         f"must be >= output.interval = {scn.series_interval:g} s"))
    if o.checkpoint_interval is not None and o.checkpoint_interval < scn.series_interval * (1 - 1e-9):
        problems.append(("output.checkpoint_interval", o.checkpoint_interval,
                         f"must be >= output.interval = {scn.series_interval:g} s (checkpoints "
                         "are written between samples' chunks)"))
    for k, t in enumerate(o.snapshot_times or []):
        if not 0 <= t <= scn.run.duration:
            problems.append((f"output.snapshot_times[{k}]", t,
                             f"must lie in [0, run.duration = {scn.run.duration:g} s]"))
    for name, law in (("bond", records.bond_law), ("contact", records.contact_law)):
        if not problems:
            try:
                law(scn)
            except ValueError as exc:
                problems.append((name, MISSING, str(exc)))
    return problems


def parse_scenario(data: dict, source: str | Path | None = None, check_geometry: bool = True,
                   max_memory: float | None = None) -> Scenario:
    """Validate the tables ``data`` (as parsed from TOML); raise :class:`ScenarioError` on any problem.

    The counts and memory the run needs are estimated before anything is built and checked against
    the limits of :mod:`granfrag.scenario.budget` (``max_memory`` in bytes, default 16 GiB).
    ``check_geometry`` then fills one grain and tries the packing, so that the dt limit and the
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
    problems = budget_problems(scn, max_memory)
    if problems:
        raise ScenarioError(problems, source)
    if check_geometry:
        problems = _geometry_checks(scn)
        if problems:
            raise ScenarioError(problems, source)
    return scn


def load_scenario(path: str | Path, check_geometry: bool = True,
                  max_memory: float | None = None) -> Scenario:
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
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError([("file", str(path), f"cannot read: {exc.strerror or exc}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError([("file", str(path), f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at "
                                                 f"offset {exc.start}): save it as UTF-8")],
                            path) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([("file", str(path), f"not valid TOML: {cut(str(exc), 200)}")],
                            path) from None
    return parse_scenario(data, path, check_geometry, max_memory)


def _geometry_checks(scn: Scenario) -> list[tuple[str, Any, str]]:
    """The checks that need the geometry: the dt limit and room for the grains."""
    problems = []
    too_far = "the values are too large or too small to compute with"
    try:
        d = derived_quantities(scn)
    except ValueError as exc:
        problems.append(("run.dt", scn.run.dt, str(exc)))
    except (ArithmeticError, MemoryError) as exc:
        problems.append(("grains", MISSING, f"{too_far} ({type(exc).__name__}: {exc})"))
    else:
        problems += step_problems(scn, d.dt)
    try:
        grain_centres(scn, dry=True)
    except PackingError as exc:
        problems.append((exc.key, exc.value, exc.rule))
    except (ArithmeticError, MemoryError) as exc:
        problems.append(("packing", MISSING, f"{too_far} ({type(exc).__name__}: {exc})"))
    return problems
