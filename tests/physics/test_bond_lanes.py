"""Bonds computed in vector lanes give the same bits as the scalar bond pass (issue 13, item 6).

The breaking bed's eight grains are copies of one template, so the bond pass takes them as one
work item of eight lanes (engine/clusters.py); with ``lanes = 1`` every grain is its own item,
computed bond by bond.  Through 5,000 steps of crushing (bonds fail, the failed ones turn into
contacts, the lanes hand those bonds to the scalar path), both must agree to the last bit."""
import numpy as np

from beds import breaking_bed
from granfrag.engine.clusters import cluster_layout


def _crush(lanes):
    sim = breaking_bed("velocity")
    if lanes == 1:
        sim.clusters = cluster_layout(sim.elements.count, sim.bonds.i, sim.bonds.j, lanes=1)
    sim.run(steps=5000)
    return sim


def test_lanes_give_the_bits_of_the_scalar_bond_pass():
    lanes, scalar = _crush(8), _crush(1)
    assert lanes.clusters.lane_items == 1 and scalar.clusters.lane_items == 0
    assert lanes.broken_bond_count > 20  # the lanes' scalar path for failing bonds was taken
    assert lanes.broken_bond_count == scalar.broken_bond_count
    for name in ("x", "v", "w", "f", "t", "dissipated"):
        np.testing.assert_array_equal(getattr(lanes.elements, name),
                                      getattr(scalar.elements, name), err_msg=name)
    for name in ("shear", "force", "intact", "break_time", "break_mode", "break_fn", "break_fs",
                 "break_energy"):
        np.testing.assert_array_equal(getattr(lanes.bonds, name), getattr(scalar.bonds, name),
                                      err_msg=name)
