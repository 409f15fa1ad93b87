"""From a :class:`~granfrag.studies.schema.Study` to its runs: the product of the axes times the seeds.

Each run has a stable name made of its axis values and seed (``kind=random__seed=3``), so that
a rerun of the same study finds the same folders and table rows.  Its scenario is the base
scenario's tables with, in this order, the ``[set]`` values, the point's axis values and the seed
keys written into them (dotted keys; a missing table is created); the element-size ratio
``grains.R_over_r`` becomes ``grains.element_radius = grains.radius / (R/r)``; a linked axis
writes every key of its level.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import re
from dataclasses import dataclass
from pathlib import Path

from .schema import SIZE_RATIO, Study

MAX_NAME = 120


@dataclass(frozen=True)
class RunSpec:
    """One run of a study.

    Attributes
    ----------
    index : int
        Position in the study (points in axis order, seeds innermost).
    name : str
        Folder name under ``runs/`` and the table's ``run`` column.
    point : dict
        Axis key -> value of this run's point.
    seed : int
    scenario : dict
        The run's scenario tables, ready to be written as TOML.
    """

    index: int
    name: str
    point: dict
    seed: int
    scenario: dict

    @property
    def point_key(self) -> tuple:
        return tuple(self.point.items())


def set_key(tables: dict, dotted: str, value) -> None:
    """``tables[a][b][c] = value`` for ``dotted = "a.b.c"``, creating missing tables."""
    parts = dotted.split(".")
    d = tables
    for p in parts[:-1]:
        nxt = d.get(p)
        if not isinstance(nxt, dict):
            nxt = d[p] = {}
        d = nxt
    d[parts[-1]] = value


def get_key(tables: dict, dotted: str, default=None):
    d = tables
    for p in dotted.split("."):
        if not isinstance(d, dict) or p not in d:
            return default
        d = d[p]
    return d


def _text(v) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def _short_names(keys: list[str]) -> dict:
    """The last part of each dotted key, or more parts where two would clash."""
    out = {}
    for k in keys:
        parts = k.split(".")
        for n in range(1, len(parts) + 1):
            short = ".".join(parts[-n:])
            if sum(1 for j in keys if j.split(".")[-n:] == parts[-n:]) == 1:
                break
        out[k] = short
    return out


def run_name(point: dict, seed: int, short: dict) -> str:
    """``kind=random__R_over_r=3__seed=2`` (characters outside ``[A-Za-z0-9._=+-]`` become ``-``;
    a name over 120 characters is cut and ends with a hash of the whole)."""
    text = "__".join([f"{short[k]}={_text(v)}" for k, v in point.items()] + [f"seed={seed}"])
    name = re.sub(r"[^A-Za-z0-9._=+-]", "-", text)
    if len(name) > MAX_NAME:
        digest = hashlib.sha1(text.encode()).hexdigest()[:10]
        name = name[:MAX_NAME - 12] + "__" + digest
    return name


def scenario_for(study: Study, point: dict, seed: int) -> dict:
    """The scenario tables of one run (see the module docstring)."""
    tables = copy.deepcopy(study.base)
    piston_file = get_key(tables, "piston.file")
    if isinstance(piston_file, str) and not Path(piston_file).is_absolute():
        set_key(tables, "piston.file", str((study.scenario_path.parent / piston_file).resolve()))
    values = dict(study.fixed)
    for k, v in point.items():
        if k in study.groups:
            values.update(study.groups[k][v])
        else:
            values[k] = v
    ratio = values.pop(SIZE_RATIO, None)
    for k, v in values.items():
        set_key(tables, k, v)
    for k in study.seed_keys:
        set_key(tables, k, seed)
    if ratio is not None:
        radius = get_key(tables, "grains.radius")
        if isinstance(radius, (int, float)) and not isinstance(radius, bool):
            set_key(tables, "grains.element_radius", radius / ratio)
        # else: left to the scenario loader, which names the missing or wrong grains.radius
    return tables


def expand(study: Study) -> list[RunSpec]:
    """Every run of ``study``: the product of its axes (first axis outermost), seeds innermost."""
    keys = list(study.axes)
    short = _short_names(keys)
    runs = []
    for values in itertools.product(*(study.axes[k] for k in keys)):
        point = dict(zip(keys, values))
        for seed in study.seeds:
            runs.append(RunSpec(len(runs), run_name(point, seed, short), point, seed,
                                scenario_for(study, point, seed)))
    names = [r.name for r in runs]
    if len(set(names)) != len(names):  # two values with the same text: make the names unique
        runs = [RunSpec(r.index, f"{r.index:05d}__{r.name}", r.point, r.seed, r.scenario)
                for r in runs]
    return runs
