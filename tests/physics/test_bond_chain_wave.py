"""A long-wavelength pulse travels along a bonded chain at c = 2 r sqrt(k_n / m)
(docs/physics.md section 7).

A chain of equal elements (spacing a = 2 r) joined by normal springs k_n is the monatomic lattice
with dispersion omega = 2 sqrt(k_n/m) sin(k a / 2): phase and group velocities tend to
c = a sqrt(k_n/m) for k a -> 0, the group velocity being c cos(k a / 2).  A Gaussian pulse of
width sigma = 12 a has spectral weight at k ~ 1/sigma, so its peak moves at c (1 - O((a/sigma)^2
/ 8)) ~ c (1 - 1e-3).  Launched as a right-going wave u_n = A g(x_n), v_n = -c A g'(x_n).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf

R = 1e-3
N = 300
LAW = gf.BondLaw(stiffness="explicit", normal_stiffness=1e7, shear_stiffness=1e6,
                 rate_dependent=False)


def _peak_time(t, s):
    """Time of the maximum of s(t), refined by a parabola through the three samples around it."""
    k = int(np.argmax(s))
    y0, y1, y2 = s[k - 1], s[k], s[k + 1]
    return t[k] + 0.5 * (t[1] - t[0]) * (y0 - y2) / (y0 - 2 * y1 + y2)


def test_pulse_speed_in_a_chain():
    """Peak of the element velocity passes stations 120 and 220 (100 spacings apart) separated by
    100 a / c: speed within 0.5 % of 2 r sqrt(k_n/m)."""
    a = 2 * R
    m = 2600.0 * 4 / 3 * math.pi * R**3
    c = a * math.sqrt(LAW.normal_stiffness / m)
    sigma = 12 * a
    x0 = 60 * a
    xs = np.arange(N) * a
    g = np.exp(-0.5 * ((xs - x0) / sigma) ** 2)
    amp = 1e-7                                        # strain ~ 1e-7 / sigma, far below breaking
    u = amp * g
    v = c * amp * (xs - x0) / sigma**2 * g            # -c du/dx: right-going
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    pos = np.column_stack([xs + u, np.zeros(N), np.zeros(N)])
    b.add_elements(pos, R, mat, velocities=np.column_stack([v, np.zeros(N), np.zeros(N)]))
    pairs = np.column_stack([np.arange(N - 1), np.arange(1, N)])
    b.add_bonds(pairs, LAW, rest_length=np.full(N - 1, a))
    sim = b.build(dt=0.05 * math.sqrt(m / LAW.normal_stiffness))
    stations = (120, 220)
    t_end = (stations[1] * a - x0 + 4 * sigma) / c
    times, vel = [], []
    while sim.time < t_end:
        sim.step(2)
        times.append(sim.time)
        vel.append(sim.elements.v[list(stations), 0].copy())
    times = np.array(times)
    vel = np.array(vel)
    t1 = _peak_time(times, vel[:, 0])
    t2 = _peak_time(times, vel[:, 1])
    speed = (stations[1] - stations[0]) * a / (t2 - t1)
    assert speed == pytest.approx(c, rel=5e-3)
    assert sim.bonds.intact.all()
