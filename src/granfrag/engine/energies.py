"""Energy bookkeeping of a simulation [J].

    kinetic_translational = sum 1/2 m |v|^2,   kinetic_rotational = sum 1/2 I |w|^2
    elastic_contacts      = sum 2/5 K delta^2.5 + 1/2 k_t |xi|^2 (pairs and walls)
    elastic_bonds         = sum 1/2 k_n (d - d0)^2 + 1/2 |F_s|^2 / k_s
    gravitational         = -sum m g . x
    piston                = 1/2 m_p v_p^2 - m_p g . x_p (a force-driven piston plate; a velocity-driven
                            one is a moving wall)
    dissipated            = energy lost in dashpots, clipping, sliding and local damping
    released              = elastic energy of the bonds at failure, less the Hertz energy of the
                            contact that took over (lost to the model: the springs vanish)
    load_work             = work done by the piston's load since the start (force-driven piston)
    wall_work             = work done on the elements by planes moved at a prescribed velocity
                            (a velocity-driven piston included), trapezoid rule over each step
    work                  = load_work + wall_work, the work done on the system

``total`` = everything above but the work, minus the work: the energy balance, constant up to the
integration error (O(dt^2) in the elastic parts, and the dashpot bookkeeping of
physics.contact).  Its change since the start, compared with the work done, is the closure of the
balance that the time-series reporter writes (io/reporters/series.py) (issue 12).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.contact import TANGENTIAL_MINDLIN, hertz_elastic_energy
from .safety import wall_gap
from .state import PISTON_FORCE


@njit(cache=True)
def _kinetic(v, w, mass, inertia):
    et = 0.0
    er = 0.0
    for k in range(v.shape[0]):
        et += 0.5 * mass[k] * (v[k, 0] ** 2 + v[k, 1] ** 2 + v[k, 2] ** 2)
        er += 0.5 * inertia[k] * (w[k, 0] ** 2 + w[k, 1] ** 2 + w[k, 2] ** 2)
    return et, er


@njit(cache=True)
def _tangential_stiffness(g_star, r_star, delta, kt_model, kt_const):
    return 8.0 * g_star * math.sqrt(r_star * delta) if kt_model == TANGENTIAL_MINDLIN else kt_const


def kinetic_energy(elements) -> tuple[float, float]:
    """(translational, rotational) kinetic energy [J] of :class:`~granfrag.engine.state.Elements`."""
    et, er = _kinetic(elements.v, elements.w, elements.mass, elements.inertia)
    return float(et), float(er)


@njit(cache=True)
def _pair_elastic(x, radius, material, pair_i, pair_j, skip, history, e_star, g_star,
                  kt_model, kt_const):
    e = 0.0
    for p in range(pair_i.shape[0]):
        i = pair_i[p]
        j = pair_j[p]
        if skip[p] != 0:
            continue
        d = math.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2 + (x[j, 2] - x[i, 2]) ** 2)
        delta = radius[i] + radius[j] - d
        if delta <= 0.0:
            continue
        r_star = radius[i] * radius[j] / (radius[i] + radius[j])
        es = e_star[material[i], material[j]]
        kt = _tangential_stiffness(g_star[material[i], material[j]], r_star, delta, kt_model, kt_const)
        e += hertz_elastic_energy(delta, es, r_star)
        e += 0.5 * kt * (history[p, 0] ** 2 + history[p, 1] ** 2 + history[p, 2] ** 2)
    return e


@njit(cache=True)
def _wall_elastic(x, radius, material, kind, point, normal, wall_radius, e_star, g_star, history,
                  kt_model, kt_const):
    e = 0.0
    for k in range(x.shape[0]):
        for wi in range(kind.shape[0]):
            delta = radius[k] - wall_gap(x, k, wi, kind, point, normal, wall_radius)
            if delta <= 0.0:
                continue
            r = radius[k]
            es = e_star[wi, material[k]]
            kt = _tangential_stiffness(g_star[wi, material[k]], r, delta, kt_model, kt_const)
            e += hertz_elastic_energy(delta, es, r)
            e += 0.5 * kt * (history[k, wi, 0] ** 2 + history[k, wi, 1] ** 2 + history[k, wi, 2] ** 2)
    return e


@njit(cache=True)
def _bond_elastic(x, bi, bj, d0, kn, ks, shear, intact):
    e = 0.0
    for b in range(bi.shape[0]):
        if intact[b] == 0:
            continue
        i = bi[b]
        j = bj[b]
        d = math.sqrt((x[j, 0] - x[i, 0]) ** 2 + (x[j, 1] - x[i, 1]) ** 2 + (x[j, 2] - x[i, 2]) ** 2)
        e += 0.5 * kn[b] * (d - d0[b]) ** 2
        if ks[b] > 0.0:  # k_s = 0 (nu = 1/4): no shear spring, no shear energy
            e += 0.5 * (shear[b, 0] ** 2 + shear[b, 1] ** 2 + shear[b, 2] ** 2) / ks[b]
    return e


def energies(sim) -> dict[str, float]:
    """Energy terms [J] of a :class:`~granfrag.engine.simulation.Simulation` (module docstring)."""
    el, bo, wa, pl = sim.elements, sim.bonds, sim.walls, sim.pairs
    et, er = kinetic_energy(el)
    e_star, g_star = sim.contact_tables
    kt_model, kt_const = sim.contact_law.tangential_model, sim.contact_law.tangential_stiffness
    contacts = _pair_elastic(el.x, el.radius, el.material, pl.i, pl.j,
                             np.zeros(pl.count, dtype=np.uint8), pl.history, e_star, g_star,
                             kt_model, kt_const)
    # broken bonds are contacts on their bond record, the tangential spring in ``shear``
    # (row-major copies of the column-major records, so the kernels see one array type)
    shear = np.ascontiguousarray(bo.shear)
    contacts += _pair_elastic(el.x, el.radius, el.material, bo.i, bo.j, bo.intact, shear,
                              e_star, g_star, kt_model, kt_const)
    contacts += _wall_elastic(el.x, el.radius, el.material, wa.kind, wa.point, wa.normal, wa.radius,
                              wa.e_star, wa.g_star, wa.history, kt_model, kt_const)
    bonds = _bond_elastic(el.x, bo.i, bo.j, bo.rest_length, bo.kn, bo.ks, shear, bo.intact)

    gravitational = -float(np.sum(el.mass * (el.x @ sim.gravity)))
    piston = 0.0
    if sim.piston.wall >= 0 and sim.piston.mode == PISTON_FORCE:  # a force-driven plate is a body; a
        # velocity-driven one is a moving wall, whose work is in wall_work
        w = sim.piston.wall
        speed = float(wa.velocity[w] @ wa.normal[w])
        piston = 0.5 * sim.piston.mass * speed**2 - sim.piston.mass * float(wa.point[w] @ sim.gravity)
    dissipated = float(el.dissipated.sum())
    out = {
        "kinetic_translational": et,
        "kinetic_rotational": er,
        "elastic_contacts": contacts,
        "elastic_bonds": bonds,
        "gravitational": gravitational,
        "piston": piston,
        "dissipated": dissipated,
        "released": float(bo.break_energy.sum()),
    }
    stored = sum(out.values())
    out["load_work"] = sim.load_work
    out["wall_work"] = float(wa.work[:, 3].sum())
    out["work"] = out["load_work"] + out["wall_work"]
    out["total"] = stored - out["work"]
    return out
