"""The study file: a base scenario, axes over scenario keys, seeds per point (TOML).

::

    title = "resolution"
    scenario = "quick.toml"            # the base scenario, relative to this file
    seeds = 3                          # seeds first_seed, first_seed + 1, ... (or a list [1, 5, 9])
    first_seed = 1
    seed_keys = ["run.seed", "packing.seed"]   # the keys each seed sets (default both)
    threads = 1                        # numba threads per run (default: cores / workers)
    compare = ["packing.kind"]         # axes whose levels are tested against each other

    [set]                              # overrides applied to every run
    "run.duration" = 1e-3

    [axes]                             # the product of the axes is the set of points
    "grains.R_over_r" = [3, 4, 5, 6]   # element size: grains.element_radius = grains.radius / value
    "piston.mass" = {start = 0.01, stop = 0.03, num = 3}       # linspace, both ends included
    "packing.gap" = {start = 0, stop = 2e-4, step = 1e-4}      # stepped, stop included
    "run.local_damping" = {start = 1e-3, stop = 1e-1, num = 3, log = true}

    [[axes.basis]]                     # a linked axis (an array of tables, or a list of inline tables)
    label = "per_radius"
    "bond.strength_basis" = "per_radius"
    "bond.cohesion" = 3.75e4
    [[axes.basis]]
    label = "per_area"
    "bond.strength_basis" = "per_area"
    "bond.cohesion" = 4.7e7

Keys are dotted scenario keys, quoted or not (``packing.kind = [...]`` in ``[axes]`` is the same
as ``"packing.kind" = [...]``).  ``grains.R_over_r`` is the one key of the study, not of the
scenario: it keeps the grain radius (and the material) and sets the element radius
r = R / (R/r); the bond strengths then follow the scenario's strength basis
(``bond.strength_basis``, an axis or a ``[set]`` value like any other key).

An axis whose values are tables is a *linked* axis: each value sets several keys together (a
strength basis with the strengths in its units, say); its name is free (not a scenario key), and
each table's ``label`` (default: its values joined) names the level in the table and the folders.

Errors are :class:`StudyError` with one line ``key = value: rule`` per problem, like a scenario's.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: The study's own key: the element-size ratio R/r (sets grains.element_radius = R / value).
SIZE_RATIO = "grains.R_over_r"
RANGE_KEYS = {"start", "stop", "num", "step", "log"}
TOP_KEYS = {"title", "scenario", "seeds", "first_seed", "seed_keys", "threads", "compare", "set",
            "axes"}


class StudyError(ValueError):
    """A study file that cannot be run; ``problems`` holds (key, value, rule) triples."""

    def __init__(self, problems: list[tuple[str, Any, str]], source=None):
        self.problems = list(problems)
        self.source = None if source is None else str(source)
        head = f"invalid study {self.source}" if self.source else "invalid study"
        n = len(self.problems)
        lines = [f"{head}: {n} problem{'s' if n != 1 else ''}"]
        lines += [f"  {k} = {v!r}: {rule}" for k, v, rule in self.problems]
        super().__init__("\n".join(lines))


@dataclass(frozen=True)
class Study:
    """A validated study.

    Attributes
    ----------
    source : Path
        The study file.
    scenario_path : Path
        The base scenario file.
    base : dict
        The base scenario's tables as parsed from TOML.
    axes : dict
        Dotted key (or a linked axis's name) -> list of values (labels), in the file's order.
    fixed : dict
        Dotted key -> value, applied to every run (``[set]``).
    groups : dict
        Linked axis name -> {label: {dotted key: value}}.
    seeds : list of int
    seed_keys : list of str
    threads : int or None
        numba threads per run (None: chosen from the cores and workers).
    compare : list of str
        Axes whose levels are compared with significance tests.
    """

    source: Path
    title: str
    scenario_path: Path
    base: dict
    axes: dict
    fixed: dict
    groups: dict
    seeds: list
    seed_keys: list
    threads: int | None
    compare: list = field(default_factory=list)

    @property
    def point_count(self) -> int:
        return math.prod(len(v) for v in self.axes.values()) if self.axes else 1

    @property
    def run_count(self) -> int:
        return self.point_count * len(self.seeds)


def _flatten(d: dict, prefix: str, is_leaf) -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not is_leaf(v):
            out.update(_flatten(v, key, is_leaf))
        else:
            out[key] = v
    return out


def _is_range(v) -> bool:
    return isinstance(v, dict) and bool(v) and set(v) <= RANGE_KEYS


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def expand_range(key: str, spec: dict, problems: list) -> list:
    """Values of a range table: ``{start, stop, num[, log]}`` (linspace or geomspace, ends
    included) or ``{start, stop, step}`` (start, start + step, ... up to stop within 1e-9 step)."""
    start, stop = spec.get("start"), spec.get("stop")
    if not (_number(start) and _number(stop)):
        problems.append((key, spec, "a range needs numeric start and stop"))
        return []
    has_num, has_step = "num" in spec, "step" in spec
    if has_num == has_step:
        problems.append((key, spec, "a range needs exactly one of num (count) or step"))
        return []
    log = spec.get("log", False)
    if not isinstance(log, bool):
        problems.append((f"{key}.log", log, "must be true or false"))
        return []
    if has_num:
        num = spec["num"]
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            problems.append((f"{key}.num", num, "must be an integer >= 1"))
            return []
        if log:
            if start <= 0 or stop <= 0:
                problems.append((key, spec, "a log range needs start > 0 and stop > 0"))
                return []
            a, b = math.log(start), math.log(stop)
            vals = [math.exp(a + (b - a) * k / (num - 1)) if num > 1 else float(start)
                    for k in range(num)]
            if num > 1:
                vals[0], vals[-1] = float(start), float(stop)
            return vals
        if num == 1:
            return [start]
        return [start + (stop - start) * k / (num - 1) for k in range(num - 1)] + [stop]
    step = spec["step"]
    if log:
        problems.append((key, spec, "log = true needs num, not step"))
        return []
    if not _number(step) or step == 0 or (stop - start) * step < 0:
        problems.append((f"{key}.step", step, f"must be non-zero and lead from {start} to {stop}"))
        return []
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 10000:
        problems.append((key, spec, f"{n} values: more than 10000"))
        return []
    ints = all(isinstance(x, int) for x in (start, stop, step))
    return [start + k * step if ints else float(start + k * step) for k in range(n)]


def _linked(key: str, spec: list, levels: dict, problems: list) -> list:
    """Labels of a linked axis; fills ``levels`` with label -> {dotted key: value}."""
    labels = []
    for k, table in enumerate(spec):
        table = dict(table)
        label = table.pop("label", None)
        values = _flatten(table, "", lambda v: False)
        if not values:
            problems.append((f"{key}[{k}]", table, "a linked level needs at least one key = value"))
            continue
        if label is None:
            label = ",".join(f"{d.split('.')[-1]}={v}" for d, v in values.items())
        elif not isinstance(label, str) or not label:
            problems.append((f"{key}[{k}].label", label, "must be a non-empty string"))
            continue
        if label in levels:
            problems.append((f"{key}[{k}].label", label, "labels must be distinct"))
            continue
        levels[label] = values
        labels.append(label)
    return labels


def load_study(path) -> Study:
    """Read and check a study file (and read its base scenario's TOML); raise :class:`StudyError`.

    Each run's scenario is validated by the scenario loader when it is made (a bad point is a
    run recorded as invalid, not a study error)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise StudyError([("file", str(path), f"cannot read: {exc.strerror or exc}")]) from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError([("file", str(path), f"not valid TOML: {exc}")]) from None
    problems: list[tuple[str, Any, str]] = []
    for k in sorted(set(data) - TOP_KEYS):
        problems.append((k, data[k], f"unknown key (allowed: {', '.join(sorted(TOP_KEYS))})"))

    title = data.get("title", "")
    if not isinstance(title, str):
        problems.append(("title", title, "must be a string"))
    base, scenario_path = {}, None
    scn = data.get("scenario")
    if not isinstance(scn, str):
        problems.append(("scenario", scn, "required: the base scenario file, relative to the study"))
    else:
        scenario_path = (path.parent / scn).resolve()
        try:
            base = tomllib.loads(scenario_path.read_text())
        except OSError as exc:
            problems.append(("scenario", scn, f"cannot read {scenario_path}: {exc.strerror or exc}"))
        except tomllib.TOMLDecodeError as exc:
            problems.append(("scenario", scn, f"not valid TOML: {exc}"))

    seeds = data.get("seeds", 1)
    first = data.get("first_seed", 0)
    if not isinstance(first, int) or isinstance(first, bool) or first < 0:
        problems.append(("first_seed", first, "must be an integer >= 0"))
        first = 0
    if isinstance(seeds, int) and not isinstance(seeds, bool) and seeds >= 1:
        seed_list = list(range(first, first + seeds))
    elif (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool)
                                                   and s >= 0 for s in seeds)):
        seed_list = list(seeds)
        if len(set(seed_list)) != len(seed_list):
            problems.append(("seeds", seeds, "seeds must be distinct"))
    else:
        problems.append(("seeds", seeds, "must be a count >= 1 or a list of distinct integers >= 0"))
        seed_list = []
    seed_keys = data.get("seed_keys", ["run.seed", "packing.seed"])
    if not (isinstance(seed_keys, list) and all(isinstance(k, str) for k in seed_keys)):
        problems.append(("seed_keys", seed_keys, "must be a list of dotted scenario keys"))
        seed_keys = []

    threads = data.get("threads")
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool)
                                or threads < 1):
        problems.append(("threads", threads, "must be an integer >= 1 (numba threads per run)"))

    fixed_raw = data.get("set", {})
    axes_raw = data.get("axes", {})
    fixed, axes, groups = {}, {}, {}
    if not isinstance(fixed_raw, dict):
        problems.append(("set", fixed_raw, "must be a table of dotted scenario keys = values"))
    else:
        fixed = _flatten(fixed_raw, "", lambda v: False)
    if not isinstance(axes_raw, dict):
        problems.append(("axes", axes_raw, "must be a table of dotted scenario keys = value lists"))
    else:
        for key, spec in _flatten(axes_raw, "", _is_range).items():
            if _is_range(spec):
                vals = expand_range(f"axes.{key}", spec, problems)
            elif isinstance(spec, list) and spec and all(isinstance(v, dict) for v in spec):
                vals = _linked(f"axes.{key}", spec, groups.setdefault(key, {}), problems)
            elif isinstance(spec, list) and spec:
                vals = list(spec)
            else:
                problems.append((f"axes.{key}", spec, "must be a non-empty list of values or a range "
                                                      "{start, stop, num | step[, log]}"))
                continue
            if len({repr(v) for v in vals}) != len(vals):
                problems.append((f"axes.{key}", spec, "values must be distinct"))
            axes[key] = vals
    plain = set(axes) - set(groups)
    linked: dict[str, str] = {}
    for name, levels in groups.items():
        for k in {k for keys in levels.values() for k in keys}:
            if k in plain or k in linked:
                problems.append((f"axes.{name}", k, f"{k} is set by another axis too"))
            linked[k] = name
    for key in sorted(set(fixed) & (plain | set(linked))):
        problems.append((f"set.{key}", fixed[key], f"{key} is also an axis"))
    for key in sorted(set(seed_keys) & (plain | set(fixed) | set(linked))):
        problems.append((key, fixed.get(key, axes.get(key)),
                         "is a seed key (seed_keys): the seeds set it"))
    both = {SIZE_RATIO, "grains.element_radius"}
    if both <= plain | set(fixed) | set(linked):
        problems.append((SIZE_RATIO, None, "give grains.R_over_r or grains.element_radius, not both"))
    for where, table in (("axes", axes), ("set", fixed)):
        if SIZE_RATIO in table:
            vals = table[SIZE_RATIO] if where == "axes" else [table[SIZE_RATIO]]
            bad = [v for v in vals if not (_number(v) and v > 1)]
            if bad:
                problems.append((f"{where}.{SIZE_RATIO}", bad, "R/r values must be numbers > 1"))

    compare = data.get("compare")
    if compare is None:
        compare = [k for k in ("packing.kind",) if k in axes]
    elif not (isinstance(compare, list) and all(isinstance(k, str) for k in compare)):
        problems.append(("compare", compare, "must be a list of axis keys"))
        compare = []
    else:
        for k in compare:
            if k not in axes:
                problems.append(("compare", k, "is not an axis"))
            elif len(axes[k]) < 2:
                problems.append(("compare", k, "needs an axis with at least two levels"))
    if problems:
        raise StudyError(problems, path)
    return Study(source=path.resolve(), title=title, scenario_path=scenario_path, base=base,
                 axes=axes, fixed=fixed, groups=groups, seeds=seed_list, seed_keys=list(seed_keys),
                 threads=threads, compare=list(compare))
