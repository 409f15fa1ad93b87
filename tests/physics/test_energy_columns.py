"""The energy balance that `granfrag run` writes into timeseries.csv closes on a breaking bed with
bond damping, with local damping and with both (issue 32, 4.3; docs/outputs.md, docs/physics.md 7).

The columns: work_J (the work of the piston's load on the bed), dissipated_J, released_J and
energy_error_J (the change since the first row of kinetic + elastic + gravitational + piston +
dissipated + released - work).  tests/physics/test_energy_balance.py checks the engine's
``energies`` on a bed built in Python; this checks what a user reads, through the scenario keys
``[bond] damping_ratio`` and ``[run] local_damping``, the CLI and the CSV writer.

The bed: eight weak grains of 57 elements (tests/beds.py's breaking bed as a scenario file) under
a force-driven piston whose load rises to 200 N over 0.1 ms and then holds, 0.9 ms (5,100 steps):
about two thirds of the 1,824 bonds break.  Checks, at each of the three damping settings:

* |energy_error_J| < 0.01 work_J at every row once the work is 1 % of its final value (before
  that the balance is compared with almost nothing) and at the end (measured: below 0.35 %);
* the dissipation is real: dissipated_J never decreases and ends above 10 % of the work
  (measured 66-71 %), so the balance could not close by leaving it out;
* work_J is the work of the load: the trapezoid rule over the rows, sum (F_k + F_k+1)/2
  (d_k+1 - d_k) with F = load_N and d = piston_displacement_m, agrees with it within the rule's
  own error at the sampling interval h = 10 us.  While the load is constant the rule is exact
  (F (d_k+1 - d_k)); on the ramp it misses O(h^2), and its leading error is (T_2h - T_h)/3
  (Richardson), T_2h the same rule over every other row.  The tolerance is |T_2h - T_h|, three
  times that estimate, plus 1e-7 of the work for the CSV's nine significant digits (measured:
  |T_h - work_J| = 1.7e-5 J, |T_2h - T_h| = 5.0e-5 J, of 1.05 J).
"""
from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from outputs import csv_columns
from scenarios import breaking_bed


def _columns(tmp_path, damping_ratio: float, local_damping: float) -> dict:
    path = tmp_path / "bed.toml"
    path.write_text(breaking_bed("energy columns", damping_ratio=damping_ratio,
                                 local_damping=local_damping))
    res = CliRunner().invoke(app, ["run", str(path), "-o", str(tmp_path / "out"), "-q"])
    assert res.exit_code == 0, res.output
    return csv_columns(tmp_path / "out" / "timeseries.csv")


def _trapezoid(load: np.ndarray, displacement: np.ndarray) -> np.ndarray:
    """Cumulative trapezoid rule of the load over the piston's displacement [J], from row 0."""
    steps = 0.5 * (load[1:] + load[:-1]) * np.diff(displacement)
    return np.concatenate([[0.0], np.cumsum(steps)])


@pytest.mark.parametrize("damping_ratio, local_damping", [(0.2, 0.0), (0.0, 0.1), (0.2, 0.1)],
                         ids=["bond damping", "local damping", "both"])
def test_energy_columns_close_on_a_damped_breaking_bed(tmp_path, damping_ratio, local_damping):
    c = _columns(tmp_path, damping_ratio, local_damping)
    work, error = c["work_J"], c["energy_error_J"]
    dissipated, released = c["dissipated_J"], c["released_J"]
    assert len(work) == 91 and c["time_s"][-1] == pytest.approx(9e-4, abs=2e-7)
    assert c["broken_bonds"][-1] > 900  # of 1,824: a breaking bed
    assert released[-1] > 0.05 * work[-1]  # the broken bonds' energy is in the balance

    # the balance closes within 1 % of the work
    assert work[0] == 0.0 and error[0] == 0.0 and np.all(np.diff(work) > 0.0)
    appreciable = work >= 0.01 * work[-1]
    assert appreciable.sum() >= 75  # from 130 us on
    assert np.all(np.abs(error[appreciable]) < 0.01 * work[appreciable]), \
        np.max(np.abs(error[appreciable]) / work[appreciable])
    assert abs(error[-1]) < 0.01 * work[-1]

    # the dissipation is real (dashpots, sliding, and the damping asked for)
    assert np.all(np.diff(dissipated) >= 0.0)
    assert dissipated[-1] > 0.1 * work[-1]

    # work_J is the integral of the load over the piston's travel
    load, travel = c["load_N"], c["piston_displacement_m"]
    assert load[-1] == 200.0 and np.all(np.diff(travel[1:]) > 0.0)  # the plate goes down
    fine = _trapezoid(load, travel)
    coarse = _trapezoid(load[::2], travel[::2])  # rows 0, 2, ..., 90: the last row is in both
    tolerance = abs(coarse[-1] - fine[-1]) + 1e-7 * work[-1]
    assert tolerance < 1e-4 * work[-1]  # the rule is sharp here: a sharp test of the column
    assert abs(fine[-1] - work[-1]) <= tolerance, (fine[-1], work[-1], tolerance)
    assert np.all(np.abs(fine - work) <= tolerance)  # at every row (the ramp's error stays)
