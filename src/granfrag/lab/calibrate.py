"""``granfrag calibrate``: the bond parameters that give a material's measured properties.

Free parameters, in the scenario's own keys: the elements' modulus ``material.young_modulus``
(E_el), the shear ratio ``bond.shear_ratio`` (alpha = k_s / k_n; the calibrated scenario uses
``bond.stiffness = "ratio"``), the three strengths of ``[bond]`` in the scenario's basis, and with a
target Weibull modulus the strength disorder ``bond.disorder_modulus``.  What is exactly known is
used first (docs/physics.md section 9):

1. The Poisson ratio depends on alpha alone (k_n and k_s scale together with E_el): alpha is found
   by Brent's method (scipy.optimize.brentq) on the measured small-strain nu of the compression
   specimen, which falls with alpha.
2. Young's modulus is linear in E_el at fixed alpha (every spring scales with it):
   E_el <- E_el E_target / E_measured, exact up to the test's resolution.
3. The strengths: at fixed stiffness a linear elastic-brittle lattice with a rate-independent law
   fails at loads proportional to a common factor on its three strengths, so that factor is
   first set from the first strength target; the Hertz contacts at the platens and the rate
   dependence make it only nearly so (3 to 4 % off on a 13-element grain), and where the first
   step leaves a target more than a tenth of its tolerance off, the factor is set again: with
   one strength target by the secant method on log(measured / target) against the factor's
   logarithm (:func:`secant_factor`), with two or three by scipy.optimize.least_squares on the
   same logarithms, which also sets the ratios f_c / f_t (1 to 100) and f_coh / f_t (0.1 to
   10); targets the bounds keep out are reported as not met.
4. A target Weibull modulus of sigma_c sets ``bond.disorder = "bond"`` and its modulus m_b: the
   grain's modulus is scanned up the grid m_b = 0.5 to 500 (it need not rise monotonically:
   disorder also smooths the scatter of the orientations) until the first interval that crosses
   the target, in which Brent's method finds m_b; a target outside what the whole scan reaches
   is refused.  The strengths are set again after it.

Every evaluation is the mean of its samples, always the same samples (the same orientations and
disorder seeds: common random numbers), so the function the solvers see is deterministic.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario import parse_scenario, records
from .statistics import fit_weibull, summary
from .targets import Targets, TargetsError
from .run import SampleRunner
from .tests import elastic_constants

#: The step of the strengths' finite differences, in log strength.
JAC_STEP = 0.03
#: The most evaluations :func:`secant_factor` makes, and the range its slope is kept in (the
#: slope of log strength against log factor is 1 for a linear brittle lattice).
SECANT_EVALUATIONS = 6
SECANT_SLOPES = (0.5, 2.0)
#: The strain of the elastic measurement, and the wave transits across the specimen it takes at
#: least: at fewer the loading's dynamic part shows (Lac du Bonnet granite at 0.4 m/s: 6 transits,
#: E 25 % high and no longer proportional to the elements' modulus; at 0.1 m/s and below, 1 %).
ELASTIC_STRAIN = 5e-4
ELASTIC_TRANSITS = 20


def elastic_speed(scn, speed: float) -> float:
    """The platen speed [m/s] of the elastic measurement: ``speed``, or slower so that the loading
    to ELASTIC_STRAIN takes ELASTIC_TRANSITS transits of a wave at c = (E / rho)^(1/2)."""
    c = math.sqrt(scn.material.young_modulus / scn.material.density)
    return min(float(speed), ELASTIC_STRAIN * c / ELASTIC_TRANSITS)


@dataclass
class Calibration:
    """The outcome: the calibrated scenario tables, the parameters, what each target achieved
    (mean and 95 % interval), whether all are met, and the evaluations it took."""

    raw: dict
    parameters: dict
    achieved: dict
    met: bool
    evaluations: int
    log: list[str] = field(default_factory=list)


class _Evaluator:
    """The measurements of the scenario tables ``raw`` (or of changed tables): the elastic ones
    in this process, the strength samples on ``runner`` (:class:`~granfrag.lab.run.SampleRunner`;
    None: in this process); ``source``, the scenario file its relative paths start from."""

    def __init__(self, raw: dict, targets: Targets, log, runner=None, source=None):
        self.raw, self.targets, self.log = copy.deepcopy(raw), targets, log
        self.runner = runner if runner is not None else SampleRunner(workers=0)
        self.source = None if source is None else str(source)
        self.count = 0

    def scenario(self, raw=None):
        return parse_scenario(raw or self.raw, self.source, check_geometry=False)

    # --- elasticity ------------------------------------------------------------------------
    def elastic(self, raw=None) -> tuple[float, float]:
        """(E [Pa], nu) of the compression specimen at small strain, its bonds made unbreakable."""
        raw = copy.deepcopy(raw or self.raw)
        b = raw["bond"]
        for key in ("tensile_strength", "compressive_strength", "cohesion"):
            b[key] = min(float(b[key]) * 1e6, 1e14)
        b["disorder"], b["rate_dependent"] = "none", False
        b.pop("disorder_modulus", None)
        scn = self.scenario(raw)
        c = self.targets.compression
        e, nu, _ = elastic_constants(scn, elastic_speed(scn, c.speed), c.platen_friction,
                                     c.across, ELASTIC_STRAIN, c.time_step)
        self.count += 1
        return e, nu

    # --- strengths -------------------------------------------------------------------------
    def samples(self, test: str, raw=None) -> np.ndarray:
        """The headline strength [Pa] of each sample of ``test``."""
        t = getattr(self.targets, test)
        raw = raw or self.raw
        self.scenario(raw)  # refused here, before any sample, if the tables are not valid
        key = {"crush": "strength_Pa", "compression": "ucs_Pa",
               "tension": "tensile_strength_Pa"}[test]
        self.count += 1
        tasks = [(raw, self.source, test, k, float(t.speed), t.platen_friction,
                  getattr(t, "across", 0), t.time_step) for k in range(t.samples)]
        return np.array([row[key] for row in self.runner.map(tasks)])


def _with(raw: dict, **keys) -> dict:
    out = copy.deepcopy(raw)
    for dotted, value in keys.items():
        table, key = dotted.split("__")
        out.setdefault(table, {})[key] = value
    return out


def _strength_keys(raw: dict) -> np.ndarray:
    b = raw["bond"]
    return np.array([b["tensile_strength"], b["compressive_strength"], b["cohesion"]], float)


def _set_strengths(raw: dict, f: np.ndarray) -> dict:
    return _with(raw, bond__tensile_strength=float(f[0]), bond__compressive_strength=float(f[1]),
                 bond__cohesion=float(f[2]))


def _elastic_step(ev: _Evaluator) -> None:
    c = ev.targets.compression
    if c is None or (c.poisson_ratio is None and c.young_modulus is None):
        return
    from scipy.optimize import brentq

    scn = ev.scenario()
    kn, ks = records.bond_law(scn).stiffnesses(scn.grains.element_radius)
    ev.raw = _with(ev.raw, bond__stiffness="ratio", bond__shear_ratio=float(ks / kn))
    for key in ("normal_stiffness", "shear_stiffness"):
        ev.raw["bond"].pop(key, None)
    if c.poisson_ratio is not None:
        def nu_gap(log_alpha):
            nu = ev.elastic(_with(ev.raw, bond__shear_ratio=math.exp(log_alpha)))[1]
            return nu - c.poisson_ratio

        lo, hi = math.log(1e-3), math.log(3.0)
        g_lo, g_hi = nu_gap(lo), nu_gap(hi)
        if g_lo < 0 or g_hi > 0:
            raise TargetsError(
                f"compression.poisson_ratio = {c.poisson_ratio:g}: this lattice's specimen "
                f"reaches nu {g_hi + c.poisson_ratio:.3g} to {g_lo + c.poisson_ratio:.3g} "
                "for shear ratios 0.001 to 3")
        alpha = math.exp(brentq(nu_gap, lo, hi, xtol=2e-3))
        ev.raw = _with(ev.raw, bond__shear_ratio=alpha)
        ev.log.append(f"shear ratio {alpha:.4g} for nu = {c.poisson_ratio:g}")
    if c.young_modulus is not None:
        # linear in E_el but for the loading's small dynamic part, which scaling moves a little:
        # the scaling repeated until E is within a tenth of the tolerance (two or three times)
        for _ in range(4):
            e = ev.elastic()[0]
            if abs(e / c.young_modulus - 1.0) <= 0.1 * c.tolerance:
                break
            e_el = float(ev.raw["material"]["young_modulus"]) * c.young_modulus / e
            ev.raw = _with(ev.raw, material__young_modulus=e_el)
            ev.log.append(f"element modulus {e_el:.4g} Pa for E = {c.young_modulus:g} Pa "
                          f"(measured {e:.4g} Pa at the one before)")


def secant_factor(residual, r0: float, tol: float) -> tuple[float, float, int]:
    """The root of ``residual(x)`` = log(measured / target strength) in x = log(common factor),
    from x = 0 where it is ``r0``, by the secant method: the first step takes the slope 1 of a
    linear brittle lattice, later ones the secant of the last two points, kept within
    :data:`SECANT_SLOPES` (the residual is a mean of failures, with small steps where the order
    of the breaks changes); a secant that is not positive (strength falling as the factor rises,
    which no brittle lattice does over a step) falls back to the slope 1.  Stops once
    ``|residual| <= tol``, at a residual that is not finite (a sample that never failed) or after
    :data:`SECANT_EVALUATIONS`; returns the best point x, its residual and the evaluations made
    (none when ``|r0| <= tol`` or ``r0`` is not finite: x = 0 then)."""
    x_prev, r_prev = 0.0, float(r0)
    best_x, best_r, n = x_prev, r_prev, 0
    if not math.isfinite(r_prev) or abs(r_prev) <= tol:
        return best_x, best_r, n
    x, slope = -r_prev, 1.0
    while n < SECANT_EVALUATIONS:
        r = float(residual(x))
        n += 1
        if not math.isfinite(r):
            break
        if abs(r) < abs(best_r):
            best_x, best_r = x, r
        if abs(r) <= tol or x == x_prev:
            break
        secant = (r - r_prev) / (x - x_prev)
        slope = min(max(secant, SECANT_SLOPES[0]), SECANT_SLOPES[1]) if secant > 0 else 1.0
        x_prev, r_prev = x, r
        x = x - r / slope
    return best_x, best_r, n


def _strength_step(ev: _Evaluator) -> None:
    goals = ev.targets.strengths()
    if not goals:
        return
    from scipy.optimize import least_squares

    tests = list(goals)
    f0 = _strength_keys(ev.raw)
    first = tests[0]
    scale = goals[first] / float(np.mean(ev.samples(first)))  # exact for a linear brittle lattice
    f0 = f0 * scale
    ev.log.append(f"strengths x {scale:.4g} from {first}")
    ratios0 = np.log(f0[1:] / f0[0])
    free = len(tests)  # the common factor, then the ratios f_c / f_t, f_coh / f_t

    def strengths(x):
        ratios = ratios0.copy()
        ratios[: free - 1] = x[1:]
        return f0[0] * math.exp(x[0]) * np.concatenate([[1.0], np.exp(ratios)])

    def residuals(x):
        raw = _set_strengths(ev.raw, strengths(x))
        return np.array([math.log(np.mean(ev.samples(t, raw)) / goals[t]) for t in tests])

    x0 = np.concatenate([[0.0], ratios0[: free - 1]])
    tol = min(getattr(ev.targets, t).tolerance for t in tests)
    r0 = residuals(x0)
    if free == 1 and abs(r0[0]) > 0.1 * tol:  # (a NaN r0: no step, reported as not met)
        x, r, n = secant_factor(lambda x: residuals(np.array([x]))[0], r0[0], 0.1 * tol)
        ev.log.append(f"secant on the common factor from {first}: log(measured / target) "
                      f"{r0[0]:.4f} -> {r:.4f} in {n} evaluations")
        x0 = np.array([x])
    elif np.max(np.abs(r0)) > 0.1 * tol:
        cache = {}

        def cached(x):
            key = tuple(np.round(x, 12))
            if key not in cache:
                cache[key] = residuals(x)
            return cache[key]

        def jacobian(x):  # forward differences of 3 % (in log strength: a failure force's
            f = cached(x)   # response, well above its noise, which scipy's default step is not)
            cols = []
            for k in range(len(x)):
                step = np.zeros_like(x)
                step[k] = JAC_STEP
                cols.append((cached(x + step) - f) / JAC_STEP)
            return np.column_stack(cols)

        # a compressive strength at least the tensile (a positive friction angle), a cohesion
        # within a decade of the tensile: the envelopes of a brittle solid
        lower = np.array([-np.inf, 0.0, math.log(0.1)])[:free]
        upper = np.array([np.inf, math.log(100.0), math.log(10.0)])[:free]
        x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
        fit = least_squares(cached, x0, jac=jacobian, bounds=(lower, upper), xtol=1e-3,
                            ftol=1e-4, max_nfev=40)
        ev.log.append(f"least squares on {', '.join(tests)}: log(measured / target) "
                      f"{np.round(r0, 4).tolist()} -> {np.round(fit.fun, 4).tolist()} in "
                      f"{len(cache)} evaluations")
        x0 = fit.x
    ev.raw = _set_strengths(ev.raw, strengths(x0))


#: The bond disorder moduli m_b scanned for a target Weibull modulus of the grain.
DISORDER_GRID = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 100.0, 500.0)


def _weibull_step(ev: _Evaluator) -> None:
    c = ev.targets.crush
    if c is None or c.weibull_modulus is None:
        return
    from scipy.optimize import brentq

    def gap(log_mb):
        raw = _with(ev.raw, bond__disorder="bond", bond__disorder_modulus=math.exp(log_mb))
        return fit_weibull(ev.samples("crush", raw)).modulus - c.weibull_modulus

    # the grain's modulus need not rise monotonically with m_b (disorder also smooths the
    # orientations' own scatter): scan up the grid until the first bracket with a crossing
    # (the points above it are not needed), then Brent's method in it
    grid = [math.log(m) for m in DISORDER_GRID]
    gaps = [gap(grid[0])]
    crossing = None
    for k in range(len(grid) - 1):
        gaps.append(gap(grid[k + 1]))
        if gaps[k] * gaps[k + 1] <= 0:
            crossing = k
            break
    if crossing is None:
        reach = [g + c.weibull_modulus for g in gaps]
        raise TargetsError(
            f"crush.weibull_modulus = {c.weibull_modulus:g}: bond disorder of modulus "
            f"{DISORDER_GRID[0]:g} to {DISORDER_GRID[-1]:g} gives this grain m = {min(reach):.3g} "
            f"to {max(reach):.3g} (over {c.samples} samples)")
    m_b = math.exp(brentq(gap, grid[crossing], grid[crossing + 1], xtol=0.02))
    ev.raw = _with(ev.raw, bond__disorder="bond", bond__disorder_modulus=m_b)
    ev.log.append(f"bond disorder modulus {m_b:.4g} for a grain modulus {c.weibull_modulus:g} "
                  f"(scanned m_b {DISORDER_GRID[0]:g} to {DISORDER_GRID[-1]:g})")


def _achieved(ev: _Evaluator) -> tuple[dict, bool]:
    out, met = {}, True
    t = ev.targets
    if t.compression is not None and (t.compression.young_modulus is not None
                                      or t.compression.poisson_ratio is not None):
        e, nu = ev.elastic()
        for name, value, goal in (("compression.young_modulus", e, t.compression.young_modulus),
                                  ("compression.poisson_ratio", nu, t.compression.poisson_ratio)):
            if goal is not None:
                ok = abs(value / goal - 1.0) <= t.compression.tolerance
                out[name] = {"target": goal, "achieved": value, "interval": None, "met": ok}
                met &= ok
    measured = {}
    for test, goal in t.strengths().items():
        values = measured[test] = ev.samples(test)
        s = summary(values)
        ok = abs(s["mean"] / goal - 1.0) <= getattr(t, test).tolerance
        out[f"{test}.strength"] = {"target": goal, "achieved": s["mean"],
                                   "interval": list(s["interval"]), "samples": len(values),
                                   "time_step": getattr(t, test).time_step, "met": ok}
        met &= ok
    if t.crush is not None and t.crush.weibull_modulus is not None:  # with or without a strength
        values = measured["crush"] if "crush" in measured else ev.samples("crush")
        w = fit_weibull(values)
        ok = w.modulus_interval[0] <= t.crush.weibull_modulus <= w.modulus_interval[1]
        out["crush.weibull_modulus"] = {"target": t.crush.weibull_modulus, "achieved": w.modulus,
                                        "interval": list(w.modulus_interval),
                                        "samples": len(values),
                                        "time_step": t.crush.time_step, "met": ok}
        met &= ok
    return out, met


def calibrate(scn, targets: Targets, workers: int | None = None,
              scheduler: str | None = None) -> Calibration:
    """Calibrate the bond parameters of ``scn`` to ``targets`` (module doc); raises
    :class:`~granfrag.lab.targets.TargetsError` for targets this material cannot reach.  The
    samples of each strength evaluation run on Dask as ``granfrag lab``'s do (``workers`` local
    1-thread processes, None: one per core, up to the most samples a target asks for, and in
    this process when that is 1; 0: in this process; or the workers of the ``scheduler`` at an
    address), one cluster for the whole calibration; the same numbers wherever they run."""
    log: list[str] = []
    runs = max((t.samples for t in (targets.crush, targets.compression, targets.tension)
                if t is not None), default=1)
    with SampleRunner(workers, scheduler, runs) as runner:
        ev = _Evaluator(scn.raw, targets, log, runner, scn.source)
        _elastic_step(ev)
        _strength_step(ev)
        if targets.crush is not None and targets.crush.weibull_modulus is not None:
            _weibull_step(ev)
            _strength_step(ev)  # disorder moves the mean strength: set the strengths again
        achieved, met = _achieved(ev)
    b, m = ev.raw["bond"], ev.raw["material"]
    params = {"material.young_modulus": m["young_modulus"],
              "bond.stiffness": b.get("stiffness", "elastic"),
              "bond.shear_ratio": b.get("shear_ratio"),
              "bond.tensile_strength": b["tensile_strength"],
              "bond.compressive_strength": b["compressive_strength"],
              "bond.cohesion": b["cohesion"],
              "bond.strength_basis": b.get("strength_basis", "force"),
              "bond.disorder": b.get("disorder", "none"),
              "bond.disorder_modulus": b.get("disorder_modulus")}
    return Calibration(ev.raw, params, achieved, met, ev.count, log)


def match_strengths(raw: dict, targets: Targets) -> tuple[dict, list[str]]:
    """The scenario tables ``raw`` with only their three strengths changed to meet the strength
    targets (step 3 of the module doc; their ratios kept with one target); returns the tables
    and what was done."""
    log: list[str] = []
    ev = _Evaluator(raw, targets, log)
    _strength_step(ev)
    return ev.raw, log
