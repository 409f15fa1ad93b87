"""The capacity crush's seating phase (protocols/crush.py): the plate first driven faster until the
bed's reaction, averaged over the last 0.1 mm of travel, reaches a small seating load, then at the
test speed.

On the reduced bed of the capacity test (one grain of 13 elements on the floor under the plate,
first bond broken at 136 N at 0.01 m/s), seated at 10 times the speed up to 20 N and 50 N (15 and
37 % of the first break): the plate moves at the seating speed up to the sample where the average
first reaches the load and at the test speed after it; no bond breaks while it seats; the steps
are the seating travel at the seating speed plus the rest at the test speed; and the first break
is where the unseated crush finds it, within 2 % (measured 0.4 % and 0.6 %), since a grain
squeezed 10 times faster below its strength is still squeezed elastically.
"""
from __future__ import annotations

import numpy as np
import pytest
from test_bed_preparation import REDUCED, scenario

from granfrag.protocols.crush import SEAT_WINDOW
from granfrag.scenario.bed import prepare_bed
from granfrag.scenario.capacity import crush, seat

SPEED, SEAT_SPEED = 0.01, 0.1  # m/s
SAMPLES_PER_MM = 200.0


@pytest.fixture(scope="module")
def grain():
    scn = scenario(REDUCED.replace("count = 10", "count = 1").replace("diameter = 20e-3",
                                                                          "diameter = 14e-3"))
    bed = prepare_bed(scn)

    def crushed(**seat):
        return crush(scn, bed, SPEED, until_broken=0.005, max_travel=0.6 * bed.top,
                     samples_per_mm=SAMPLES_PER_MM, **seat)
    return crushed(), crushed, scn, bed


@pytest.mark.parametrize("seat_load", [20.0, 50.0])
def test_seating_saves_steps_and_keeps_the_first_break(grain, seat_load):
    plain, crushed, _, _ = grain
    seated = crushed(seat_load=seat_load, seat_speed=SEAT_SPEED)
    assert plain.seat_steps == 0 and plain.seat_travel == 0.0 and not plain.seating.any()
    assert seated.seat_load == seat_load and seated.seat_speed == SEAT_SPEED

    # where it ends: the first sample whose last 20 samples (0.1 mm) average the seating load
    window = int(round(SEAT_WINDOW * 1e3 * SAMPLES_PER_MM))
    mean = np.convolve(seated.reaction, np.ones(window) / window, mode="valid")
    end = window - 1 + int(np.flatnonzero(mean >= seat_load)[0])
    assert end >= window  # the first sample (at rest) is not an average of 20
    assert seated.travel[end] == seated.seat_travel
    assert seated.seating[:end + 1].all() and not seated.seating[end + 1:].any()
    assert np.all(seated.broken_fraction[:end + 1] == 0.0)

    # the plate's speed between samples: the seating speed, then the test speed
    speed = np.diff(seated.travel) / np.diff(seated.time)
    np.testing.assert_allclose(speed[:end], SEAT_SPEED, rtol=1e-9)
    np.testing.assert_allclose(speed[end:], SPEED, rtol=1e-9)

    # the steps: the seating travel at its speed and the rest at the test speed
    dt = plain.time[-1] / plain.steps  # the crush's step [s], the same for both
    expected = (seated.seat_travel / SEAT_SPEED
                + (seated.travel[-1] - seated.seat_travel) / SPEED) / dt
    assert seated.steps == pytest.approx(expected, rel=0.01)
    # 0.9 of the seating travel's steps saved, less the few the two crushes end apart
    assert seated.steps < plain.steps * (1.0 - 0.8 * seated.seat_travel / plain.travel[-1])

    first = seated.loads["first break"]
    assert first == pytest.approx(plain.loads["first break"], rel=0.02)
    assert seated.travels["first break"] == pytest.approx(plain.travels["first break"], rel=0.02)
    assert first > seat_load  # the seating ended before the first bond broke


def test_one_seating_serves_every_speed(grain):
    """seat() once, then crush(seated=...) at two speeds: each curve (every sample, the steps,
    the seating's steps and samples) equal to the bit to the crush that seats on its own; the
    seated simulation is not stepped by the crushes (each steps a copy).  A crush from it that
    would end otherwise than the seating was told, or at a speed not below the seating's, is
    refused before a step."""
    _, crushed, scn, bed = grain
    seated = seat(scn, bed, 20.0, SEAT_SPEED, [SPEED, 2 * SPEED], until_broken=0.005,
                  max_travel=0.6 * bed.top, samples_per_mm=SAMPLES_PER_MM)
    at_seat = seated.simulation.step_count
    assert at_seat == seated.seating.steps > 0
    for speed in (SPEED, 2 * SPEED):
        own = crush(scn, bed, speed, until_broken=0.005, max_travel=0.6 * bed.top,
                    samples_per_mm=SAMPLES_PER_MM, seat_load=20.0, seat_speed=SEAT_SPEED)
        shared = crush(scn, bed, speed, until_broken=0.005, max_travel=0.6 * bed.top,
                       samples_per_mm=SAMPLES_PER_MM, seated=seated)
        assert own.seat_steps == shared.seat_steps == at_seat
        assert (own.steps, own.seat_samples, own.seat_load, own.seat_speed) == (
            shared.steps, shared.seat_samples, shared.seat_load, shared.seat_speed)
        for name in ("travel", "reaction", "broken_fraction", "time"):
            assert np.array_equal(getattr(own, name), getattr(shared, name)), name
        assert own.loads == shared.loads and own.loads["first break"] > 20.0
    assert seated.simulation.step_count == at_seat
    for wrong, key in (({"until_broken": 0.01}, "until_broken"),
                       ({"samples_per_mm": 100.0}, "samples_per_mm"),
                       ({"seat_load": 20.0, "seat_speed": SEAT_SPEED}, "seat_load")):
        args = {"until_broken": 0.005, "samples_per_mm": SAMPLES_PER_MM, **wrong}
        with pytest.raises(ValueError, match=key):
            crush(scn, bed, SPEED, max_travel=0.6 * bed.top, seated=seated, **args)
    with pytest.raises(ValueError, match="slower than the seating"):
        crush(scn, bed, SEAT_SPEED, until_broken=0.005, max_travel=0.6 * bed.top,
              samples_per_mm=SAMPLES_PER_MM, seated=seated)
    with pytest.raises(ValueError, match="seat_load"):
        seat(scn, bed, 0.0, SEAT_SPEED, [SPEED])
    assert seated.simulation.step_count == at_seat


def test_the_files_mark_the_seating(grain, tmp_path):
    """capacity.csv's column ``seating`` is 1 on the seating phase's samples and 0 after them,
    capacity.json gives the phase under ``seat``, and the figure is drawn (its dotted part)."""
    import json

    from granfrag.io.capacity import write_capacity
    from granfrag.io.csv import read_csv

    plain, crushed, _, _ = grain
    seated = crushed(seat_load=20.0, seat_speed=SEAT_SPEED)
    write_capacity(tmp_path, "grain.toml", [seated, plain], {}, "one grain")
    header, rows = read_csv(tmp_path / "capacity.csv")
    table = np.array(rows, dtype=float)
    marks = table[:, header.index("seating")]
    assert marks.tolist() == [1.0] * int(seated.seating.sum()) + [0.0] * (
        len(table) - int(seated.seating.sum()))
    seat = json.loads((tmp_path / "capacity.json").read_text())["curves"][0]["seat"]
    assert seat == {"load_N": 20.0, "speed_m_s": SEAT_SPEED, "travel_m": seated.seat_travel,
                    "steps": seated.seat_steps} and seated.seat_steps > 0
    assert (tmp_path / "capacity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_seating_that_cannot_be_is_refused(grain):
    """A seating speed not faster than the test's, or a load that is not a finite number of N,
    is refused before a step; so is a crush of a piston driven by a load table."""
    from granfrag.protocols.crush import crush_at_speed
    from granfrag.scenario.build import build_simulation

    _, crushed, scn, bed = grain
    for seat in ({"seat_load": 20.0, "seat_speed": SPEED}, {"seat_load": 20.0},
                 {"seat_load": float("nan"), "seat_speed": SEAT_SPEED},
                 {"seat_load": -1.0, "seat_speed": SEAT_SPEED}):
        with pytest.raises(ValueError, match="seat_"):
            crushed(**seat)
    setup = build_simulation(scn, bed=bed)  # the scenario's own, force-driven piston
    with pytest.raises(ValueError, match="velocity-driven"):
        crush_at_speed(setup.simulation, setup.piston_wall, setup.piston_start, SPEED, 0.005,
                       1e-3)
    assert setup.simulation.step_count == 0
