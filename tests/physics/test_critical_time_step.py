"""The exact critical time step of a bonded grain, and how far inside it the accepted step lies
(docs/physics.md section 5).

Velocity Verlet is stable while omega dt < 2 for every mode.  For the bonds linearised about the
present positions the modes are those of M^-1/2 K M^-1/2, K assembled here by loops over the
bonds from the relative displacement of the contact point that the bond pass uses,
Delta = u_j - u_i - s (r_i theta_i + r_j theta_j) x n, and the springs k_n along n and k_s
across it.  Checked: the engine's own integrator, stepping a vibrating grain, stays bounded just
below that exact critical step and blows up just above it, so the linearisation is the
integrator's; and the largest step a run accepts, 0.25 of the bond time, is at most half of it
(0.34 of it on the paper's grain, whose critical step is 0.731 sqrt(m / k_n)), whichever of k_n
and k_s is larger.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from granfrag.engine.simulation import SimulationError
from granfrag.geometry import add_grains

R = 1e-3
STRONG = dict(tensile_strength=1e9, compressive_strength=1e9, cohesion=1e9, rate_dependent=False)
#: The paper's shear ratio (examples/paper_2014.toml), and shear springs stiffer than the normal.
LAWS = {
    "ratio a=0.1": gf.BondLaw(stiffness="ratio", young_modulus=1e9, shear_ratio=0.1, **STRONG),
    "ratio a=2": gf.BondLaw(stiffness="ratio", young_modulus=1e9, shear_ratio=2.0, **STRONG),
    "elastic nu=0.2": gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                                 **STRONG),
}


def _grain(law, elements_across=5):
    """A free grain of radius elements_across R (57 elements at 5), no gravity, no walls."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(1e9, 0.2, 2600.0))
    add_grains(b, [[0.0, 0.0, 0.0]], elements_across * R, R, mat, law, seed=1)
    return b.build(dt="auto")


def _scaled_stiffness(sim) -> np.ndarray:
    """M^-1/2 K M^-1/2 of the intact bonds of ``sim`` (6 DOF an element: u, theta)."""
    e, bonds = sim.elements, sim.bonds
    k = np.zeros((6 * e.count, 6 * e.count))
    for b in range(bonds.count):
        i, j = int(bonds.i[b]), int(bonds.j[b])
        r = e.x[j] - e.x[i]
        d = float(np.linalg.norm(r))
        n = r / d
        s = d / (e.radius[i] + e.radius[j])
        cross = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])  # [n]x
        spring = bonds.kn[b] * np.outer(n, n) + bonds.ks[b] * (np.eye(3) - np.outer(n, n))
        # Delta = B q: -(r_i theta_i) x n = [n]x (r_i theta_i)
        big_b = np.zeros((3, 6 * e.count))
        big_b[:, 6 * i:6 * i + 3] = -np.eye(3)
        big_b[:, 6 * j:6 * j + 3] = np.eye(3)
        big_b[:, 6 * i + 3:6 * i + 6] = s * e.radius[i] * cross
        big_b[:, 6 * j + 3:6 * j + 6] = s * e.radius[j] * cross
        k += big_b.T @ spring @ big_b
    m = np.repeat(np.stack([e.mass, e.inertia], 1), 3, 1).ravel()
    scale = 1.0 / np.sqrt(m)
    return k * scale[:, None] * scale[None, :]


def _exact_critical_step(sim) -> float:
    """2 / sqrt(lambda_max) [s] of M^-1/2 K M^-1/2."""
    return 2.0 / math.sqrt(np.linalg.eigvalsh(_scaled_stiffness(sim))[-1])


@pytest.mark.parametrize("name", list(LAWS))
def test_the_accepted_step_is_at_most_half_the_exact_critical_step(name):
    """stable_limit <= 0.5 of the exact critical step for each law; on the paper's grain the
    critical step is 0.731 sqrt(m / k_n) and the accepted one 0.34 of it."""
    sim = _grain(LAWS[name])
    exact = _exact_critical_step(sim)
    assert sim.limits.stable_limit <= 0.5 * exact
    if name == "ratio a=0.1":
        unit = math.sqrt(sim.elements.mass.min() / sim.bonds.kn.max())
        assert exact / unit == pytest.approx(0.731, abs=0.002)
        assert sim.limits.stable_limit / exact == pytest.approx(0.342, abs=0.002)


def _largest_speed_after(sim, dt, steps=20_000, chunk=2_000) -> float:
    """The largest element speed over ``steps`` steps at ``dt`` [s] of ``sim`` started with random
    velocities and spins, over the largest at the start; inf if the engine stops it."""
    rng = np.random.default_rng(3)
    sim.elements.v[:] = rng.normal(0.0, 1e-3, sim.elements.v.shape)
    sim.elements.w[:] = rng.normal(0.0, 1.0, sim.elements.w.shape)
    sim.dt = dt
    start, worst = np.abs(sim.elements.v).max(), 0.0
    try:
        for _ in range(steps // chunk):
            sim.step(chunk)
            if not np.isfinite(sim.elements.v).all():
                return math.inf
            worst = max(worst, float(np.abs(sim.elements.v).max()))
    except SimulationError:  # elements passed through each other
        return math.inf
    return worst / start


@pytest.mark.parametrize("name", ["ratio a=0.1", "ratio a=2"])
def test_the_integrator_goes_unstable_at_the_exact_critical_step(name):
    """The grain vibrating at 0.97 of the exact critical step keeps its speeds (within a factor
    of 3 of the start over 20,000 steps); at 1.03 of it an unstable mode grows until the engine
    stops it or the speeds are a thousand times the start."""
    exact = _exact_critical_step(_grain(LAWS[name]))
    assert _largest_speed_after(_grain(LAWS[name]), 0.97 * exact) < 3.0
    assert _largest_speed_after(_grain(LAWS[name]), 1.03 * exact) > 1e3
