"""Bonds computed in vector lanes give the same bits as the scalar bond pass (issue 13, item 6).

The breaking bed's nineteen grains are copies of one template, so the builder stores the bonds of
the first sixteen interleaved (template bond by template bond) and the bond pass takes them as two
work items of eight lanes, the last three as one item of three lanes (engine/clusters.py; until
issue 33 they were single grains), here on two threads; built with ``lanes=False`` the bonds
stay in cluster order and every grain is computed
bond by bond.  Through 10,000 steps, the last ones crushing (bonds fail, the failed ones
turn into contacts, the lanes hand those in contact to the scalar path and give those apart the
contact law's zero themselves), both must agree to the last bit, bond for bond."""
import numpy as np

from beds import breaking_bed


def _crush(lanes):
    sim = breaking_bed("velocity", lanes=lanes, grains=19)
    sim.serial_below = 0  # 1,083 elements: the parallel kernels, on every thread
    sim.run(steps=10000)  # the piston reaches the bed after about 6,000 steps
    return sim


def test_lanes_give_the_bits_of_the_scalar_bond_pass():
    lanes, scalar = _crush(True), _crush(False)
    assert lanes.clusters.lane_items == 3 and lanes.clusters.lane_clusters == 19
    assert list(np.diff(lanes.clusters.item_start)) == [8, 8, 3]
    assert scalar.clusters.lane_items == 0
    assert not np.array_equal(lanes.bonds.i, scalar.bonds.i)  # stored in another order
    assert lanes.broken_bond_count > 20  # the lanes' scalar path for failing bonds was taken
    assert lanes.broken_bond_count == scalar.broken_bond_count
    # both kinds of broken bond: apart with no contact spring (the lanes give the contact law's
    # zero themselves) and in contact (handed to the scalar path)
    x, r, bonds = lanes.elements.x, lanes.elements.radius, lanes.bonds
    gap = np.linalg.norm(x[bonds.j] - x[bonds.i], axis=1) - r[bonds.i] - r[bonds.j]
    broken = bonds.intact == 0
    assert (broken & (gap >= 0.0) & ~bonds.shear.any(axis=1)).sum() > 10
    assert (broken & (gap < 0.0)).sum() > 10
    for name in ("x", "v", "w", "f", "t", "dissipated"):
        _same_bits(getattr(lanes.elements, name), getattr(scalar.elements, name), name)
    n = lanes.elements.count  # the same bond in both: sort each by (i, j)
    a = np.argsort(lanes.bonds.i * n + lanes.bonds.j)
    b = np.argsort(scalar.bonds.i * n + scalar.bonds.j)
    for name in ("i", "j", "rest_length", "shear", "force", "intact", "break_time", "break_mode",
                 "break_fn", "break_fs", "break_energy"):
        _same_bits(getattr(lanes.bonds, name)[a], getattr(scalar.bonds, name)[b], name)


def _same_bits(a, b, name):
    """Equal to the bit (0.0 and -0.0 differ, and a NaN equals the same NaN)."""
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, name
    np.testing.assert_array_equal(a.view(np.uint8), b.view(np.uint8), err_msg=name)


def test_a_bed_in_lanes_resumes_from_its_checkpoint_bit_for_bit(tmp_path):
    import granfrag as gf

    sim = breaking_bed("velocity")
    sim.run(steps=2500)
    sim.save(tmp_path / "lanes.h5")
    sim.run(steps=2500)
    resumed = gf.Simulation.load(tmp_path / "lanes.h5")
    assert resumed.clusters.lane_items == 1  # the interleaved bonds came back as they were
    resumed.run(steps=2500)
    assert sim.broken_bond_count == resumed.broken_bond_count > 0
    for name in ("x", "w", "dissipated"):
        np.testing.assert_array_equal(getattr(sim.elements, name), getattr(resumed.elements, name))
    for name in ("i", "shear", "force", "break_time"):
        np.testing.assert_array_equal(getattr(sim.bonds, name), getattr(resumed.bonds, name))


def test_the_bond_pass_refuses_a_lane_count_other_than_lanes():
    # the lane count reaches the kernel at run time (bond_lanes.add_element_lanes): a wrong one
    # would add too few or too many lanes, so the kernel refuses it before any work
    import pytest

    from granfrag.engine import bond_pass

    sim = breaking_bed("velocity", lanes=True, grains=19)
    x, v, w, f, t, radius, mass, inertia, material, dissipated, vp, wp = sim.elements.kernel_args()
    b = sim.bonds
    layout = sim.clusters.kernel_args()
    assert layout[-1] == 8
    f_before = f.copy()
    with pytest.raises(ValueError, match="lane_count"):
        bond_pass.bond_forces(sim.elements.kernel_args(), b.kernel_args(), (*layout[:-1], 4),
                              sim._contact_args(), sim._pair_args(), sim.time, sim.dt)
    np.testing.assert_array_equal(f, f_before)


def test_fine_grains_in_lanes_give_the_bits_of_the_scalar_bond_pass():
    """Grains of R/r = 8 (257 elements, 1,206 bonds: above the old 256-element limit of a lane
    template, clusters.LANE_ELEMENTS, now 1,024) are taken in lanes too (ten grains: one item of
    eight and one of two lanes), and through 6,000 steps of crushing (bonds break) agree with the
    scalar pass to the last bit."""
    def crush(lanes):
        sim = breaking_bed("velocity", lanes=lanes, grains=10, element_radius=0.25e-3)
        sim.serial_below = 0
        sim.run(steps=6000)
        return sim

    lanes, scalar = crush(True), crush(False)
    assert lanes.elements.count == 10 * 257
    assert list(np.diff(lanes.clusters.item_start)) == [8, 2]
    assert scalar.clusters.lane_items == 0
    assert lanes.broken_bond_count == scalar.broken_bond_count > 20
    for name in ("x", "v", "w", "f", "t"):
        np.testing.assert_array_equal(getattr(lanes.elements, name),
                                      getattr(scalar.elements, name), err_msg=name)


def test_merged_units_give_the_bits_of_one_unit_a_grain():
    """Built without lanes, the nineteen grains' single items are merged four grains (228
    elements) to a unit (clusters.merge_single_units); through 10,000 steps of crushing they give
    the bits of the layout with one unit a grain."""
    from granfrag.engine.clusters import cluster_layout

    def crush(merge):
        sim = breaking_bed("velocity", lanes=False, grains=19)
        sim.clusters = cluster_layout(sim.elements.count, sim.bonds.i, sim.bonds.j, merge=merge)
        sim.serial_below = 0
        sim.run(steps=10000)
        return sim

    merged, single = crush(256), crush(1)
    assert list(np.diff(merged.clusters.element_start)) == [4 * 57] * 4 + [3 * 57]
    assert len(single.clusters.item_start) - 1 == 19
    assert merged.broken_bond_count == single.broken_bond_count > 20
    for name in ("x", "v", "w", "f", "t", "dissipated"):
        np.testing.assert_array_equal(getattr(merged.elements, name),
                                      getattr(single.elements, name), err_msg=name)
    for name in ("shear", "force", "break_time"):
        np.testing.assert_array_equal(getattr(merged.bonds, name), getattr(single.bonds, name))
