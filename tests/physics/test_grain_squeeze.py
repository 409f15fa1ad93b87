"""A single bonded grain crushed between two plates breaks into fragments 
(docs/physics.md sections 3, 6).

A 57-element hcp grain (R = 5 mm, r = 1 mm, the paper's strengths 1.2 / 3.6 / 1.8 kN, no rate
dependence so that each recorded break can be checked exactly) sits on a fixed rigid plate; a
second rigid plate comes down at 5 m/s (quasi-static: a wave crosses the grain in ~4 us, the load
builds over ~200 us).  The lattice is aligned so that a close-packed layer of 7 elements faces
each plate: the grain then splits in tension, like a Brazilian test.  (With a random orientation
single elements carry the point loads and are crushed first; the grain needs about 2 mm of travel
to come apart, too slow for a unit test.)  Checked:
more than one fragment; the plates' forces equal at the first break; every break at its threshold; every broken bond recorded with its time, grain and mode, and its recorded
forces satisfy the criterion of its mode (tension F_n >= F_t; compression -F_n >= F_c; shear
|F_s| >= F_coh + tan(phi_b) max(-F_n, 0) while inside the other two); the report's bond counts
agree with the break records.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from granfrag.analysis.fragments import analyse_fragments
from granfrag.geometry import add_grains
from reference import bond_stiffness_ratio, derived_friction_tangent

R_GRAIN = 5e-3
R_EL = 1e-3
F_T, F_C, F_COH = 1.2e3, 3.6e3, 1.8e3


def test_grain_crushed_between_plates_fragments():
    """Fragments > 1 within 1.5 mm of plate travel (it splits after about 1.1 mm).  At the first
    break the grain is in quasi-static equilibrium: the two plates push with equal forces (within
    2 %; measured 1e-4).  Every break happens at its threshold: the recorded force exceeds the
    strength by less than 10 k V dt (k the spring of its mode, V the plate speed, dt the step:
    the most a bond force can grow in one step while relative speeds inside the grain stay within
    ten times the plate's; measured at most 5.8), so a strength read with the wrong factor (a rate
    factor, the wrong basis) fails it."""
    law = gf.BondLaw(stiffness="ratio", young_modulus=30e9, shear_ratio=0.1, rate_dependent=False,
                     tensile_strength=F_T, compressive_strength=F_C, cohesion=F_COH)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=0.5,
                                                                        friction=0.1))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    gs = add_grains(b, [[0.0, 0.0, 0.0]], R_GRAIN, R_EL, mat, law, orientation="aligned")
    z = gs.centres[0, 2] + (gs.template @ gs.rotations[0].T)[:, 2]
    assert np.count_nonzero(np.isclose(z, z.max())) == 7
    rigid = gf.Material(math.inf, 0.3)
    speed = 5.0
    b.add_plane((0, 0, z.min() - R_EL), (0, 0, 1), material=rigid, friction=0.3)
    b.add_plane((0, 0, z.max() + R_EL), (0, 0, -1), material=rigid, friction=0.3,
                velocity=(0, 0, -speed))
    sim = b.build(dt="auto")
    travel_max = 1.5e-3
    report = analyse_fragments(sim)
    assert report.fragment_count[0] == 1 and report.intact_fraction[0] == 1.0
    plates_at_first_break = None
    while sim.time * speed < travel_max:
        sim.step(200)
        if plates_at_first_break is None and sim.broken_bond_count:
            plates_at_first_break = sim.wall_forces()[:2, 2].copy()
        report = analyse_fragments(sim)
        if report.fragment_count[0] > 1:
            break
    rec = sim.broken_bonds()
    assert report.fragment_count[0] > 1
    assert len(rec["bond"]) == gs.bonds_per_grain - report.intact_bonds[0] > 0
    assert np.all(rec["grain"] == gs.grain_ids[0])
    assert np.all((rec["time"] > 0) & (rec["time"] <= sim.time))
    assert np.all(np.diff(rec["time"]) >= 0)
    floor, plate = plates_at_first_break
    assert floor > 0.0 and plate < 0.0
    assert -plate == pytest.approx(floor, rel=0.02)
    tan_phi = derived_friction_tangent(F_T, F_C)   # 1/sqrt(3): docs/physics.md section 3
    kn, ks = bond_stiffness_ratio(30e9, 0.1, R_EL)
    grows_n, grows_s = 10.0 * kn * speed * sim.dt, 10.0 * ks * speed * sim.dt
    for mode, fn, fs in zip(rec["mode"], rec["fn"], rec["fs"]):
        if mode == "tension":
            assert F_T <= fn < F_T + grows_n
        elif mode == "compression":
            assert F_C <= -fn < F_C + grows_n and fn < F_T
        else:
            assert mode == "shear"
            line = F_COH + tan_phi * max(-fn, 0.0)
            assert line <= fs < line + grows_s and fn < F_T and -fn < F_C
    modes = set(rec["mode"])
    print(f"\nsqueeze: {len(rec['bond'])} bonds broken by {sorted(modes)} after "
          f"{sim.time * speed * 1e3:.3f} mm; {report.fragment_count[0]} fragments, largest "
          f"{report.largest_fraction[0]:.3f}, {report.detached[0]} detached")
