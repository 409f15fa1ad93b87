"""Breaking bonded grains give the same bits with 1 and 2 threads (issue 5, point 4).

Eight weak 57-element grains in a cylinder crushed by a piston driven down at 5 m/s: bonds break
(in the cluster-parallel bond kernel), broken bonds act as contacts, grains touch through the
Verlet list, the list is rebuilt.  Positions, spins, bond states and break records must be equal
to the last bit whatever the thread count."""
import numba
import numpy as np

import granfrag as gf
from granfrag.geometry import add_grains
from granfrag.geometry.packing import lattice_packing


def _crush(threads):
    numba.set_num_threads(threads)
    try:
        law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                         tensile_strength=2.0, compressive_strength=6.0, cohesion=3.0)
        b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                             contact=gf.ContactLaw(restitution=0.5, friction=0.1))
        mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
        packing = lattice_packing(8, 2e-3, 6.5e-3)
        add_grains(b, packing.centres, 2e-3, 0.4e-3, mat, law, seed=7)
        steel = gf.Material(200e9, 0.3, 7800.0)
        b.add_plane((0, 0, 0), (0, 0, 1), steel)
        b.add_cylinder(6.5e-3, steel, friction=0.2)
        top = b.add_plane((0, 0, packing.centres[:, 2].max() + 2e-3), (0, 0, -1), steel)
        b.set_piston(top, 0.01, [0.0], [5.0], mode="velocity")
        sim = b.build(dt="auto", max_overlap=1.0)  # a determinism check, not a physics one
        sim.serial_below = 0  # 456 elements: run the parallel kernels all the same
        sim.run(steps=5000)
        return sim
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def test_breaking_bed_same_bits_with_one_and_two_threads():
    one = _crush(1)
    two = _crush(2)
    assert one.broken_bond_count > 20          # the bed really breaks
    assert one.pairs.builds > 1                # and the neighbour list was rebuilt
    assert one.broken_bond_count == two.broken_bond_count
    for a, b in ((one.elements.x, two.elements.x), (one.elements.w, two.elements.w),
                 (one.bonds.shear, two.bonds.shear), (one.bonds.break_time, two.bonds.break_time),
                 (one.elements.dissipated, two.elements.dissipated)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.bonds.intact, two.bonds.intact)
