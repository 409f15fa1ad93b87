"""The small run every viewer test reads (made once a session): the tiny crushing bed of
tests/scenarios.py (4 grains of 13 elements, piston at 20 m/s, 300 us; bonds break from about
150 us) with a frame every 50 us (7 frames) and the outputs results.h5 and viewer.html."""
from __future__ import annotations

import pytest

import granfrag as gf
from granfrag.io.run import run_with_outputs
from scenarios import crushed_tiny_bed

SCENARIO = crushed_tiny_bed(output='interval = 1e-5\nframe_interval = 5e-5\noutputs = ["hdf5", "viewer"]')


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("viewer")
    (d / "tiny.toml").write_text(SCENARIO)
    result = run_with_outputs(gf.build_simulation(gf.load_scenario(d / "tiny.toml")), d / "run",
                              handle_signals=False)
    assert result.status == "finished"
    return d / "run"
