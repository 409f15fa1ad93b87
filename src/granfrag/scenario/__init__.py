"""The scenario layer: from a TOML file to a ready :class:`~granfrag.engine.simulation.Simulation`.

One module per job:

* :mod:`~granfrag.scenario.schema`: the tables as plain validated data (no engine imports);
* :mod:`~granfrag.scenario.loading`: reading the file and the rules that join keys;
* :mod:`~granfrag.scenario.records`: the physics records (materials, laws, drive) a scenario means;
* :mod:`~granfrag.scenario.derived`: counts, stiffnesses, time step, failure measures and warnings;
* :mod:`~granfrag.scenario.packing`: the grain centres ``[packing]`` asks for;
* :mod:`~granfrag.scenario.build`: the bed, walls and piston assembled into a Simulation.

>>> import granfrag as gf                                    # doctest: +SKIP
>>> setup = gf.build_simulation(gf.load_scenario("examples/quick.toml"))   # doctest: +SKIP
"""
from .build import WALL_BOTTOM, WALL_CYLINDER, WALL_PISTON, Setup, build_simulation
from .derived import Derived, derived_quantities, hertz_overlap, one_grain
from .errors import ScenarioError
from .drive import read_load_table
from .loading import load_scenario, parse_scenario
from .packing import grain_centres
from .records import (bond_law, contact_law, load_table, material_record, piston_load,
                      wall_material)
from .schema import OUTPUT_KINDS, RIGID, Scenario

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "read_load_table",
           "Derived", "derived_quantities", "hertz_overlap", "one_grain", "grain_centres",
           "bond_law", "contact_law", "load_table", "material_record", "piston_load",
           "wall_material", "Setup", "build_simulation", "WALL_BOTTOM", "WALL_CYLINDER",
           "WALL_PISTON", "OUTPUT_KINDS", "RIGID"]
