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

import copy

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


def _one_context_crush(scn, bed, speed, seat_load):
    """The seated crush as granfrag 4dc003c ran it, before one seating served every speed: the
    seating and the test phase in one engine_overrides context, with one sampler.  Returns the
    samples (travel, reaction, broken fraction, time) and the steps."""
    from granfrag.engine.loop import step_until
    from granfrag.engine.overrides import engine_overrides
    from granfrag.protocols.crush import _drive, _Samples
    from granfrag.scenario.build import build_simulation
    from granfrag.scenario.capacity import velocity_driven

    setup = build_simulation(velocity_driven(scn, speed), bed=bed)
    sim, max_travel, until = setup.simulation, 0.6 * bed.top, 0.005
    window = int(round(SEAT_WINDOW * 1e3 * SAMPLES_PER_MM))
    with engine_overrides(sim, dt=sim.limits.stable_limit):
        samples = _Samples(sim, setup.piston_wall, setup.piston_start)

        def crush_on(v, seated):
            if not samples.going_on(max_travel, until) or seated():
                return
            _drive(sim, v)
            every = max(1, int(round(1e-3 / SAMPLES_PER_MM / v / sim.dt)))
            step_until(sim, every=every, observers=[samples],
                       stop=lambda s: not samples.going_on(max_travel, until) or seated())
        crush_on(SEAT_SPEED, lambda: samples.seated(seat_load, window))
        crush_on(speed, lambda: False)
    return (np.array(samples.travel), np.array(samples.reaction), np.array(samples.broken),
            np.array(samples.time)), sim.step_count


def test_one_seating_serves_every_speed(grain):
    """seat() once, then crush(seated=...) at two speeds: each curve (every sample, the steps,
    the seating's steps and samples) equal to the bit to the crush that seats on its own, and
    to the crush as it ran before, seating and test in one override context; the seated
    simulation is not stepped by the crushes (each steps a copy)."""
    _, _, scn, bed = grain
    seated = seat(scn, bed, 20.0, SEAT_SPEED, [SPEED, 2 * SPEED], until_broken=0.005,
                  max_travel=0.6 * bed.top, samples_per_mm=SAMPLES_PER_MM)
    at_seat = seated.simulation.step_count
    assert at_seat == seated.seating.steps > 0
    for speed in (SPEED, 2 * SPEED):
        own = crush(scn, bed, speed, until_broken=0.005, max_travel=0.6 * bed.top,
                    samples_per_mm=SAMPLES_PER_MM, seat_load=20.0, seat_speed=SEAT_SPEED)
        shared = crush(scn, bed, speed, until_broken=0.005, max_travel=0.6 * bed.top,
                       samples_per_mm=SAMPLES_PER_MM, seated=seated)
        before, steps_before = _one_context_crush(scn, bed, speed, 20.0)
        assert own.seat_steps == shared.seat_steps == at_seat
        assert (own.steps, own.seat_samples, own.seat_load, own.seat_speed) == (
            shared.steps, shared.seat_samples, shared.seat_load, shared.seat_speed)
        assert shared.steps == steps_before
        for k, name in enumerate(("travel", "reaction", "broken_fraction", "time")):
            assert np.array_equal(getattr(own, name), getattr(shared, name)), name
            assert np.array_equal(before[k], getattr(shared, name)), name
        assert own.loads == shared.loads and own.loads["first break"] > 20.0
    assert seated.simulation.step_count == at_seat


def test_a_crush_from_a_seating_that_does_not_fit_is_refused(grain):
    """A crush from a seated plate that would end otherwise than the seating was told, asks for
    a seating of its own, runs at a speed not below the seating's (or not > 0), on another bed,
    or on a simulation that is not where the seating ended, is refused before a step, naming
    the key, as is one at another time step; so is a seating of no load, for no test speed or
    at a time step that is no fraction of the stable one."""
    from granfrag.protocols.crush import crush_at_speed
    from granfrag.scenario.build import build_simulation

    _, _, scn, bed = grain
    seated = seat(scn, bed, 20.0, SEAT_SPEED, [SPEED], until_broken=0.005,
                  max_travel=0.6 * bed.top, samples_per_mm=SAMPLES_PER_MM)
    at_seat = seated.simulation.step_count
    ends = {"until_broken": 0.005, "max_travel": 0.6 * bed.top, "samples_per_mm": SAMPLES_PER_MM}
    for wrong, key in (({"until_broken": 0.01}, "until_broken"),
                       ({"max_travel": 0.5 * bed.top}, "max_travel"),
                       ({"samples_per_mm": 100.0}, "samples_per_mm"),
                       ({"seat_load": 20.0}, "seat_load"),
                       ({"seat_speed": SEAT_SPEED}, "seat_speed"),
                       ({"time_step": 0.5}, "seated at 1.0; a crush from it must step alike")):
        with pytest.raises(ValueError, match=key):
            crush(scn, bed, SPEED, seated=seated, **{**ends, **wrong})
    for speed, rule in ((SEAT_SPEED, "slower than the seating"), (0.0, r"in \(0, "),
                        (-SPEED, r"in \(0, ")):
        with pytest.raises(ValueError, match=rule):
            crush(scn, bed, speed, seated=seated, **ends)
    with pytest.raises(ValueError, match="another bed"):
        crush(scn, copy.copy(bed), SPEED, seated=seated, **ends)
    fresh = build_simulation(scn, bed=bed)  # a simulation the seating never stepped
    with pytest.raises(ValueError, match="not where the seating ended"):
        crush_at_speed(fresh.simulation, seated.piston_wall, seated.piston_start, SPEED,
                       seated=seated.seating, **ends)
    with pytest.raises(ValueError, match="not the one seated"):
        crush_at_speed(seated.simulation, seated.piston_wall, seated.piston_start + 1e-3, SPEED,
                       seated=seated.seating, **ends)
    assert fresh.simulation.step_count == 0 and seated.simulation.step_count == at_seat
    with pytest.raises(ValueError, match="seat_load"):
        seat(scn, bed, 0.0, SEAT_SPEED, [SPEED])
    with pytest.raises(ValueError, match="speeds"):
        seat(scn, bed, 20.0, SEAT_SPEED, [])
    for fraction in (0.0, 1.5):
        with pytest.raises(ValueError, match=rf"time_step = {fraction}: must be in \(0, 1\]"):
            seat(scn, bed, 20.0, SEAT_SPEED, [SPEED], time_step=fraction)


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
