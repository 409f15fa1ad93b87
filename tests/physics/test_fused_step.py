"""The kick and drift made inside the gather give the bits of the kick and drift made alone.

Within a compiled chunk of steps the gather that closes one step makes the next step's opening
half-kick and drift from the values it still holds (``forces.gather`` with ``drift``, through
``forces._kick_drift_store``); a chunk that ends leaves the next opening kick and drift to
``integrator.kick_drift``, which reads them back from the arrays.  A run cut into chunks of seven
steps takes the second path at every seventh step, a run in one chunk almost never: through the
breaking bed's crush (bonds fail, broken bonds turn into contacts, the piston and the walls push)
both must agree to the last bit, with and without Cundall local damping."""
import numpy as np
import pytest

from beds import breaking_bed


def _run(chunk, damping, steps=7000):
    sim = breaking_bed("velocity", grains=8)
    sim.local_damping = damping
    sim.serial_below = 0  # the parallel kernels, whatever the size
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.step(k)
        done += k
    return sim


@pytest.mark.parametrize("damping", [0.0, 0.3])
def test_chunks_of_seven_steps_give_the_bits_of_one_chunk(damping):
    whole, cut = _run(7000, damping), _run(7, damping)
    assert whole.step_count == cut.step_count == 7000
    assert whole.broken_bond_count > 10  # the crush has begun: the failure paths were taken
    assert whole.broken_bond_count == cut.broken_bond_count
    for name in ("x", "v", "w", "f", "t", "v_pred", "w_pred", "dissipated"):
        np.testing.assert_array_equal(getattr(whole.elements, name), getattr(cut.elements, name),
                                      err_msg=name)
    np.testing.assert_array_equal(whole.bonds.shear, cut.bonds.shear)
    np.testing.assert_array_equal(whole.walls.force, cut.walls.force)
    assert whole.time == cut.time


def test_the_forces_left_after_a_run_are_the_totals():
    """Within a chunk the gather that also drifts leaves f and t unstored (the next bond pass
    overwrites them); the chunk's last step stores them.  So after ``step`` the forces are the
    totals: bonds and contacts cancel in pairs, and sum f = sum m g + the walls' forces on the
    elements (the piston pressing, the floor and cylinder holding), to rounding.  Were only the
    bond sums left, sum f would be about 0 against a weight of 1e-3 N and a piston force of
    several N."""
    sim = breaking_bed("velocity", grains=8)
    sim.serial_below = 0
    sim.step(7000)
    assert sim.broken_bond_count > 10
    el = sim.elements
    weight = el.mass.sum() * sim.gravity
    walls = sim.wall_forces().sum(axis=0)
    assert np.linalg.norm(walls) > 1e3 * np.linalg.norm(weight)  # the piston pushes hard
    scale = np.abs(sim.forces).sum()
    np.testing.assert_allclose(sim.forces.sum(axis=0), weight + walls, rtol=0, atol=1e-12 * scale)
