"""Breaking bonded grains give the same bits with 1 and 2 threads (issue 5, point 4).

Weak 57-element grains in a cylinder crushed by a piston driven down at 5 m/s: bonds break (in the
cluster-parallel bond kernel), broken bonds act as contacts, grains touch through the Verlet list,
the list is rebuilt.  Positions, spins, bond states and break records must be equal to the last
bit whatever the thread count: eight grains in the scalar bond loop (``lanes=False``: eight work
items), and nineteen with lanes (two lane items and three single grains, issue 13).

Two threads are needed, not two cores: on a one-CPU machine tests/conftest.py gives numba two
threads (NUMBA_NUM_THREADS = 2, set before numba is imported), which time-share the core."""
import numba
import numpy as np
import pytest

from beds import breaking_bed


def _crush(threads, grains, lanes):
    numba.set_num_threads(threads)
    try:
        sim = breaking_bed("velocity", lanes=lanes, grains=grains)  # determinism, not physics
        sim.serial_below = 0  # 456 elements: run the parallel kernels all the same
        sim.run(steps=5000 if grains == 8 else 10000)  # the taller bed is reached later
        return sim
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                    reason="NUMBA_NUM_THREADS < 2 set by the user (tests/conftest.py gives 2)")
@pytest.mark.parametrize("grains, lanes", [(8, False), (19, True)])
def test_breaking_bed_same_bits_with_one_and_two_threads(grains, lanes):
    one = _crush(1, grains, lanes)
    two = _crush(2, grains, lanes)
    assert one.clusters.lane_items == (3 if lanes else 0)  # 19 grains: items of 8, 8 and 3
    assert one.broken_bond_count > 20          # the bed really breaks
    assert one.pairs.builds > 1                # and the neighbour list was rebuilt
    assert one.broken_bond_count == two.broken_bond_count
    for a, b in ((one.elements.x, two.elements.x), (one.elements.w, two.elements.w),
                 (one.bonds.shear, two.bonds.shear), (one.bonds.break_time, two.bonds.break_time),
                 (one.elements.dissipated, two.elements.dissipated)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.bonds.intact, two.bonds.intact)
