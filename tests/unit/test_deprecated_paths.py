"""Names moved by the scenario-layer split stay importable from their old places for one release,
with a DeprecationWarning that names the new place."""
import importlib
import sys

import pytest


@pytest.mark.parametrize("module, name, new", [
    ("granfrag.config", "load_scenario", "granfrag.scenario"),
    ("granfrag.config", "derived_quantities", "granfrag.scenario"),
    ("granfrag.analysis.energies", "energies", "granfrag.engine.energies"),
])
def test_old_module_warns_and_reexports(module, name, new):
    sys.modules.pop(module, None)
    with pytest.warns(DeprecationWarning, match=new):
        old = importlib.import_module(module)
    assert getattr(old, name) is getattr(importlib.import_module(new), name)


def test_old_packing_name_warns():
    from granfrag.geometry import packing
    from granfrag.scenario.packing import grain_centres

    with pytest.warns(DeprecationWarning, match="granfrag.scenario.packing"):
        assert packing.grain_centres is grain_centres


def test_scenario_record_methods_warn():
    import tomllib

    from scenarios import TINY_BED

    from granfrag.scenario import bond_law, parse_scenario

    text = TINY_BED + "[piston]\nmass = 0.01\ntable = [[0.0, 0.0]]\n[run]\nduration = 1e-4\n"
    scn = parse_scenario(tomllib.loads(text), check_geometry=False)
    with pytest.warns(DeprecationWarning, match="records.bond_law"):
        assert scn.bond_law() == bond_law(scn)
