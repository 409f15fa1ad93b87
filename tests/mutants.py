#!/usr/bin/env python3
"""Mutation check of the physics and unit tests (issue 32 item 3; docs/mutants.md).

Each mutant below is one small, plausible physics error (a constant, a sign, a missing factor, a
swapped index, a stale history, a wrong lever).  For each, this script copies the repository (no
.git, no .venv) into a temporary folder, plants that one error there, and runs

    python -m pytest -x -q -p no:cacheprovider <likely files>      then, if they all pass,
    python -m pytest -x -q -p no:cacheprovider tests/physics tests/unit --ignore=<likely files>

against the copy: PYTHONPATH is the copy's src/ (checked: ``granfrag.__file__`` must lie in the
copy), NUMBA_CACHE_DIR and XDG_CACHE_HOME point into the mutant's own temporary folder, so the
mutated kernels are compiled afresh and neither the real tree's kernel cache nor its cache of
prepared beds is touched.  A mutant is *caught* when some test fails; that test is then run on an
unmutated copy too, and must pass there (otherwise the result is reported as INVALID: a test that
fails anyway catches nothing).  A mutant whose tests all pass *survived*.

Not collected by pytest (the name does not match ``test_*.py``); run it as

    make mutants                       # every mutant, one at a time
    python tests/mutants.py --list     # the list
    python tests/mutants.py --only hertz_prefactor_force --only gravity_sign
    python tests/mutants.py --jobs 2   # two mutants at once (each compiles its own kernels)

Every original text must occur exactly once in its file, else the script stops before running
anything: the list cannot rot silently as the code changes.  Exit status 0 when every mutant was
caught, 1 when one survived (or could not be judged), 2 when the list no longer matches the code.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUITES = ("tests/physics", "tests/unit")
PYTEST = ("-m", "pytest", "-x", "-q", "-p", "no:cacheprovider")
COPY_IGNORE = shutil.ignore_patterns(".git", ".venv", "__pycache__", ".pytest_cache", "*.egg-info",
                                     "build", "results", "demo_output", "*.nbi", "*.nbc")


@dataclass(frozen=True)
class Mutant:
    """One planted error: in ``path`` (relative to the repository) each text of ``old`` (a string,
    or a tuple of strings for an error made consistently at several places of the file) is
    replaced by the matching text of ``new``."""

    name: str
    path: str
    old: str | tuple[str, ...]
    new: str | tuple[str, ...]
    error: str
    likely: tuple[str, ...]

    def edits(self):
        old = (self.old,) if isinstance(self.old, str) else self.old
        new = (self.new,) if isinstance(self.new, str) else self.new
        assert len(old) == len(new), self.name
        return list(zip(old, new))


CONTACT = "src/granfrag/physics/contact.py"
CONTACT_PASS = "src/granfrag/engine/contact_pass.py"
BOND_RECORD = "src/granfrag/engine/bond_record.py"
BOND_LANES = "src/granfrag/engine/bond_lanes.py"
WALL_PASS = "src/granfrag/engine/wall_pass.py"
GATHER = "src/granfrag/engine/gather.py"
BONDS = "src/granfrag/physics/bonds.py"
ENERGIES = "src/granfrag/engine/energies.py"
T_KERNEL = "tests/unit/test_contact_kernel.py"
T_HERTZ = "tests/physics/test_hertz_impact.py"
T_REST = "tests/physics/test_restitution.py"
T_OBLIQUE = "tests/physics/test_oblique_impact.py"
T_CONS = "tests/physics/test_conservation.py"
T_NEIGH = "tests/physics/test_neighbour_list.py"
T_MODES = "tests/physics/test_bond_pair_modes.py"
T_OBJ = "tests/physics/test_grain_objectivity.py"
T_FAIL = "tests/physics/test_bond_failure.py"
T_LAW = "tests/unit/test_bond_law.py"
T_ENERGY = "tests/physics/test_energy_balance.py"
T_PISTON = "tests/physics/test_piston.py"
T_LANES = "tests/physics/test_bond_lanes.py"
T_LANE_SPRINGS = "tests/unit/test_lane_springs.py"
T_UNEQUAL = "tests/physics/test_unequal_pairs.py"

MUTANTS = [
    # --- Hertz-Mindlin contact (docs/physics.md section 4) ---------------------------------------
    Mutant("hertz_prefactor_force", CONTACT,
           "k_hertz = 4.0 / 3.0 * e_star * math.sqrt(r_star)",
           "k_hertz = 1.3 * e_star * math.sqrt(r_star)",
           "Hertz stiffness K = 4/3 E* sqrt(R*) written with 1.3 for 4/3, in the force only "
           "(the energy keeps 4/3): K 2.5 % low",
           (T_KERNEL, T_HERTZ)),
    Mutant("tsuji_cn_exponent", CONTACT,
           "c_n = c0 * math.sqrt(math.sqrt(delta))",
           "c_n = c0 * math.sqrt(delta)",
           "Tsuji dashpot c_n = alpha sqrt(m* K) delta^0.25 with delta^0.5 in the implicit "
           "overlap-rate prediction",
           (T_KERNEL, T_REST)),
    Mutant("mindlin_kt_factor", CONTACT,
           "k_t = 8.0 * g_star * sqrt_rd",
           "k_t = 4.0 * g_star * sqrt_rd",
           "Mindlin stiffness k_t = 8 G* sqrt(R* delta) with 4 for 8",
           (T_KERNEL,)),
    Mutant("coulomb_cap_without_mu", CONTACT,
           "cap = mu * fn",
           "cap = fn",
           "Coulomb limit |F_t| <= mu F_n missing its factor mu",
           (T_KERNEL, T_OBLIQUE)),
    Mutant("coulomb_cap_elastic_force", CONTACT,
           "cap = mu * fn",
           "cap = mu * f_elastic",
           "Coulomb limit taken on the elastic Hertz force K delta^1.5 alone, without the normal "
           "dashpot and the no-attraction clipping",
           (T_OBLIQUE, T_KERNEL)),
    Mutant("tangential_dashpot_stored", CONTACT,
           "    ftz = -k_t * xi_z - c_t * tz\n",
           "    ftz = -k_t * xi_z - c_t * tz\n"
           "    xi_x = -ftx / k_t\n"
           "    xi_y = -fty / k_t\n"
           "    xi_z = -ftz / k_t\n",
           "the tangential dashpot accumulated into the stored spring (eq. 6 read literally: the "
           "spring keeps the total tangential force)",
           (T_KERNEL,)),
    Mutant("tangential_dashpot_normal_stiffness", CONTACT,
           "c_t = alpha * math.sqrt(m_star * k_t)",
           "c_t = alpha * math.sqrt(m_star * k_hertz)",
           "tangential dashpot c_t = alpha sqrt(m* k_t) written with the normal K (copy-paste "
           "of c_n's line)",
           (T_KERNEL,)),
    Mutant("contact_history_not_rotated", CONTACT,
           "xi_x, xi_y, xi_z = rotate_into_plane(xi_x, xi_y, xi_z, nx, ny, nz)",
           "pass  # mutant: stale tangential history",
           "stale history: the contact's tangential spring is not turned into the current "
           "tangent plane",
           (T_KERNEL, T_NEIGH)),
    Mutant("wall_r_star_half", WALL_PASS,
           "e_star[wi, m], g_star[wi, m], r,",
           "e_star[wi, m], g_star[wi, m], 0.5 * r,",
           "wall contact with R* = r/2 (the formula of two equal spheres) instead of R* = r",
           (T_HERTZ, T_PISTON)),
    Mutant("vrel_spin_sign", CONTACT_PASS,
           ("    vx = v[j, 0] - v[i, 0] - (ay * nz - az * ny)\n"
            "    vy = v[j, 1] - v[i, 1] - (az * nx - ax * nz)\n"
            "    vz = v[j, 2] - v[i, 2] - (ax * ny - ay * nx)\n"),
           ("    vx = v[j, 0] - v[i, 0] + (ay * nz - az * ny)\n"
            "    vy = v[j, 1] - v[i, 1] + (az * nx - ax * nz)\n"
            "    vz = v[j, 2] - v[i, 2] + (ax * ny - ay * nx)\n"),
           "wrong sign of the spin term of the contact-point relative velocity (bonds and "
           "contacts, scalar path): v_rel = (v_j - v_i) + (l_i w_i + l_j w_j) x n",
           (T_MODES, T_NEIGH)),
    Mutant("m_star_swapped_index", CONTACT_PASS,
           "m_star = mass[i] * mass[j] / (mass[i] + mass[j])",
           "m_star = mass[i] * mass[j] / (mass[i] + mass[i])",
           "swapped index i/j: m* = m_i m_j / (m_i + m_i) (exact only for equal masses)",
           (T_NEIGH,)),
    Mutant("dashpot_prediction_full_step", GATHER,
           "    store_row(vp, k, vx + h * ax, vy + h * ay, vz + h * az)\n",
           "    store_row(vp, k, vx + dt * ax, vy + dt * ay, vz + dt * az)\n",
           "velocity predicted for the dashpots extrapolated a full step, v(t + dt/2) + dt a, "
           "instead of half a step (velocity at t + 3 dt/2, not at the force's time)",
           (T_NEIGH, T_REST)),
    Mutant("gravity_sign", GATHER,
           "fz = f[k, 2] + mass[k] * gravity[2]",
           "fz = f[k, 2] - mass[k] * gravity[2]",
           "gravity applied upwards (sign of m g_z in the gather)",
           (T_CONS, T_PISTON)),
    # --- bonds (docs/physics.md sections 2 and 3) ------------------------------------------------
    Mutant("bond_torque_lever_swapped", CONTACT_PASS,
           ("    t[i, 0] -= radius[i] * mx\n"
            "    t[i, 1] -= radius[i] * my\n"
            "    t[i, 2] -= radius[i] * mz\n"),
           ("    t[i, 0] -= radius[j] * mx\n"
            "    t[i, 1] -= radius[j] * my\n"
            "    t[i, 2] -= radius[j] * mz\n"),
           "wrong lever: the torque of a bond (or broken-bond contact) on i uses s r_j instead "
           "of s r_i",
           (T_UNEQUAL, T_MODES)),
    Mutant("bond_shear_not_rotated", BOND_RECORD,
           "sx, sy, sz = rotate_into_plane(shear[b, 0], shear[b, 1], shear[b, 2], nx, ny, nz)",
           "sx, sy, sz = shear[b, 0], shear[b, 1], shear[b, 2]",
           "stale history: the bond's shear spring is not turned into the new tangent plane "
           "(scalar path)",
           (T_OBJ, T_LANES)),
    Mutant("rate_natural_log", BONDS,
           "xr = math.log10(rate / rate_unit)",
           "xr = math.log(rate / rate_unit)",
           "eq. 8's x = log10(rate / unit) taken as a natural logarithm",
           (T_FAIL,)),
    Mutant("break_energy_without_half", BOND_RECORD,
           "released = 0.5 * fn * fn / kn + ",
           "released = fn * fn / kn + ",
           "energy bookkeeping: a broken bond releases F_n^2 / k_n instead of F_n^2 / (2 k_n)",
           (T_ENERGY,)),
    Mutant("lane_shear_increment_sign", BOND_LANES,
           "P[D0 * LANES + g], sx, sy, sz, tx, ty, tz,",
           "P[D0 * LANES + g], sx, sy, sz, -tx, -ty, -tz,",
           "shear spring increment +k_s v_t dt instead of -k_s v_t dt in the vector-lane bond "
           "kernel only (the path of every bed of eight or more equal grains)",
           (T_LANE_SPRINGS, T_LANES)),
    Mutant("twist_sign", "src/granfrag/physics/tangent.py",
           "return sx * c + cx * s, sy * c + cy * s, sz * c + cz * s",
           "return sx * c - cx * s, sy * c - cy * s, sz * c - cz * s",
           "shear-spring rotation sign: the bond spring turned by -theta about n, against the "
           "pair's mean spin (scalar path and lanes: physics.tangent.turn_by)",
           (T_OBJ,)),
    Mutant("kn_missing_sqrt2", BONDS,
           "kn = self.young_modulus * r / (math.sqrt(2.0) * (1.0 - 2.0 * nu))",
           "kn = self.young_modulus * r / (1.0 - 2.0 * nu)",
           "bond normal stiffness k_n = E r / (sqrt(2) (1 - 2 nu)) missing its sqrt(2)",
           (T_LAW,)),
    Mutant("ks_poisson_sign", BONDS,
           "return kn, kn * (1.0 - 4.0 * nu) / (1.0 + nu)",
           "return kn, kn * (1.0 + 4.0 * nu) / (1.0 + nu)",
           "k_s = k_n (1 - 4 nu)/(1 + nu) with + 4 nu",
           (T_LAW,)),
    Mutant("phi_t_coefficient", BONDS,
           "PHI_TENSION = (0.8743, -0.02987, 0.04379)",
           "PHI_TENSION = (0.8743, -0.02987, 0.4379)",
           "rate polynomial phi_t: x^2 coefficient 0.04379 mistyped 0.4379",
           (T_LAW, T_FAIL)),
    Mutant("shear_friction_sign", BONDS,
           "return f_coh + tan_phi * max(-fn, 0.0)",
           "return f_coh + tan_phi * max(fn, 0.0)",
           "Mohr-Coulomb shear line gains friction from tension instead of compression "
           "(sign of F_n in tan(phi_b) max(-F_n, 0))",
           (T_LAW, T_FAIL)),
    Mutant("compression_cap_sign", BONDS,
           "if -fn >= f_c:",
           "if fn >= f_c:",
           "compression cap compares F_n instead of -F_n with F_c",
           (T_LAW, T_FAIL)),
    # --- materials, restitution, motion ------------------------------------------------------
    Mutant("mindlin_compliance_factor", "src/granfrag/physics/materials.py",
           "return (2.0 - self.poisson_ratio) / self.shear_modulus",
           "return 2.0 * (2.0 - self.poisson_ratio) / self.shear_modulus",
           "Mindlin G*: each body's share of 1/G* doubled, 2 (2 - nu)/G (the formula of two "
           "identical bodies used per body): k_t half",
           ("tests/unit/test_materials.py", T_OBLIQUE, T_NEIGH)),
    Mutant("restitution_map_unclipped", "src/granfrag/physics/restitution.py",
           ("    return -force if force > 0.0 else 0.0\n",
            "        if ds_new < 0.0 and s_new**1.5 + alpha * s_new**0.25 * ds_new <= 0.0:\n"
            "            return -ds_new  # clipped: coasting apart from here on\n"),
           ("    return -force\n",
            ""),
           "alpha(e) solved for the unclipped Tsuji collision (the dashpot allowed to pull), "
           "while the engine clips the force at zero",
           (T_REST,)),
    Mutant("verlet_half_kick", "src/granfrag/engine/simulation.py",
           "self.dt, 0.5 * self.dt, self.skin",
           "self.dt, self.dt, self.skin",
           "velocity Verlet's half kick h = dt/2 written h = dt",
           (T_HERTZ, T_CONS)),
    Mutant("inertia_two_thirds", "src/granfrag/engine/builder.py",
           "inertia=0.4 * m * r**2",
           "inertia=2.0 / 3.0 * m * r**2",
           "moment of inertia 2/3 m r^2 (a hollow sphere) instead of 2/5 m r^2",
           (T_OBLIQUE, T_MODES)),
    # --- energy bookkeeping (docs/physics.md section 7) ----------------------------------------
    Mutant("kinetic_energy_without_half", ENERGIES,
           "et += 0.5 * mass[k] * ",
           "et += mass[k] * ",
           "translational kinetic energy m v^2 without the 1/2",
           (T_CONS, T_REST)),
    Mutant("rotational_energy_omitted", ENERGIES,
           "er += 0.5 * inertia[k] * (w[k, 0] ** 2 + w[k, 1] ** 2 + w[k, 2] ** 2)",
           "er += 0.0",
           "rotational kinetic energy left out of the energy balance",
           (T_MODES, T_ENERGY)),
    Mutant("hertz_energy_exponent", CONTACT,
           "e_star * math.sqrt(r_star) * delta * delta * math.sqrt(delta)",
           "e_star * math.sqrt(r_star) * delta * math.sqrt(delta)",
           "Hertz elastic energy 2/5 K delta^2.5 with the force's exponent 1.5 (the energies of "
           "pairs and walls, and a breaking bond's released energy)",
           (T_CONS, T_REST)),
    Mutant("tangential_energy_stiffness", ENERGIES,
           "return 8.0 * g_star * math.sqrt(r_star * delta) if kt_model == TANGENTIAL_MINDLIN else kt_const",
           "return 4.0 * g_star * math.sqrt(r_star * delta) if kt_model == TANGENTIAL_MINDLIN else kt_const",
           "energy bookkeeping: the tangential springs' energy 1/2 k_t |xi|^2 with 4 G* for 8 G* "
           "(the force keeps 8)",
           (T_UNEQUAL, T_ENERGY)),
]


# ---------------------------------------------------------------------------------------------

def check_list(root: Path, mutants) -> list[str]:
    """Problems with the list: a name used twice, a file missing, a text not found exactly once."""
    problems = []
    names = [m.name for m in mutants]
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.append(f"{name}: name used twice")
    for m in mutants:
        path = root / m.path
        if not path.is_file():
            problems.append(f"{m.name}: {m.path} does not exist")
            continue
        text = path.read_text()
        for old, new in m.edits():
            count = text.count(old)
            if count != 1:
                problems.append(f"{m.name}: {m.path} holds the original text {count} times "
                                f"(must be exactly once): {old!r}")
            if old == new:
                problems.append(f"{m.name}: replacement equals the original")
        for f in m.likely:
            if not (root / f).is_file():
                problems.append(f"{m.name}: likely test file {f} does not exist")
    return problems


def apply(tree: Path, m: Mutant) -> None:
    path = tree / m.path
    text = path.read_text()
    for old, new in m.edits():
        assert text.count(old) == 1, (m.name, old)
        text = text.replace(old, new)
    path.write_text(text)


def environment(tree: Path, scratch: Path) -> dict:
    """The environment of a run in ``tree``: its src/ first on the path, caches in ``scratch``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree / "src")
    env["NUMBA_CACHE_DIR"] = str(scratch / "numba-cache")
    env["XDG_CACHE_HOME"] = str(scratch / "xdg-cache")  # prepared beds (and the kernel default)
    env["MPLBACKEND"] = "Agg"
    env.pop("PYTEST_ADDOPTS", None)
    return env


def run(cmd, cwd: Path, env: dict, log, timeout: float) -> int:
    """Run ``cmd``, its output appended to ``log``; returns its status (-9 on a timeout)."""
    log.write(f"$ {' '.join(map(str, cmd))}\n")
    log.flush()
    proc = subprocess.Popen([str(c) for c in cmd], cwd=cwd, env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # this run's own process group only
        proc.wait()
        log.write(f"\n*** timed out after {timeout:.0f} s\n")
        return -9


def granfrag_location(tree: Path, env: dict) -> str:
    out = subprocess.run([sys.executable, "-c", "import granfrag; print(granfrag.__file__)"],
                         cwd=tree, env=env, capture_output=True, text=True)
    return out.stdout.strip() or out.stderr.strip()


def _nodeid(tree: Path, classname: str, name: str) -> str:
    """pytest node id of a junit test case (classname dotted path of the module [and class])."""
    parts = [p for p in classname.split(".") if p] if classname else name.split(".")
    rest = [name] if classname else []
    for k in range(len(parts), 0, -1):
        path = "/".join(parts[:k]) + ".py"
        if (tree / path).is_file():
            return "::".join([path, *parts[k:], *rest])
    return "::".join([classname, name]) if classname else name


def first_failure(tree: Path, xml: Path) -> str | None:
    if not xml.is_file():
        return None
    for case in ET.parse(xml).getroot().iter("testcase"):
        if case.find("failure") is not None or case.find("error") is not None:
            return _nodeid(tree, case.get("classname", ""), case.get("name", ""))
    return None


class Pristine:
    """An unmutated copy of the repository (with its own caches) on which a test that caught a
    mutant is run again: it must pass there.  Results are kept per test."""

    def __init__(self, root: Path, timeout: float):
        self.tree = root / "tree"
        self.scratch = root
        self.timeout = timeout
        self.results: dict[str, bool] = {}
        self.lock = threading.Lock()

    def passes(self, nodeid: str) -> bool:
        with self.lock:
            if nodeid not in self.results:
                env = environment(self.tree, self.scratch)
                with open(self.scratch / "confirm.log", "a") as log:
                    rc = run([sys.executable, *PYTEST, nodeid], self.tree, env, log, self.timeout)
                self.results[nodeid] = rc == 0
            return self.results[nodeid]


def judge(m: Mutant, snapshot: Path, work: Path, pristine: Pristine, timeout: float,
          keep: bool) -> dict:
    """Plant ``m`` in a copy of ``snapshot`` and run the tests; returns the result record."""
    start = time.monotonic()
    folder = work / m.name
    tree = folder / "tree"
    shutil.copytree(snapshot, tree, ignore=COPY_IGNORE, symlinks=True)
    apply(tree, m)
    env = environment(tree, folder)
    result = {"name": m.name, "file": m.path, "error": m.error, "status": "ERROR", "test": None}
    log_path = folder / "pytest.log"
    with open(log_path, "w") as log:
        where = granfrag_location(tree, env)
        log.write(f"granfrag imported from {where}\n")
        if not Path(where).resolve().is_relative_to((tree / "src").resolve()):
            result["test"] = f"granfrag imported from {where}, not from the mutated copy"
        else:
            likely = list(dict.fromkeys(m.likely))
            stages = [likely, [*SUITES, *(f"--ignore={f}" for f in likely)]]
            left = timeout
            for k, args in enumerate(stages):
                xml = folder / f"junit-{k}.xml"
                t0 = time.monotonic()
                rc = run([sys.executable, *PYTEST, f"--junitxml={xml}", *args], tree, env, log,
                         left)
                left -= time.monotonic() - t0
                if rc == 0:
                    continue
                if rc == -9:
                    result.update(status="TIMEOUT", test=f"timed out after {timeout:.0f} s")
                    break
                failed = first_failure(tree, xml)
                if rc != 1 or failed is None:
                    result["test"] = f"pytest exit status {rc}, no failing test found"
                    break
                if pristine.passes(failed):
                    result.update(status="CAUGHT", test=failed)
                else:
                    result.update(status="INVALID", test=f"{failed} fails unmutated too")
                break
            else:
                result["status"] = "SURVIVED"
    result["seconds"] = round(time.monotonic() - start, 1)
    result["log"] = str(log_path)
    if not keep:  # the tree and its compiled kernels; the log stays
        shutil.rmtree(tree, ignore_errors=True)
        for cache in ("numba-cache", "xdg-cache"):
            shutil.rmtree(folder / cache, ignore_errors=True)
    return result


def line(r: dict) -> str:
    test = r["test"] or ""
    return f"{r['name']:<38} {r['status']:<9} {test}  ({r['seconds']:.0f} s)"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--list", action="store_true", help="print the mutants and exit")
    p.add_argument("--only", action="append", metavar="NAME",
                   help="run only this mutant (repeatable, or comma-separated)")
    p.add_argument("--jobs", type=int, default=1, help="mutants run at once (default 1)")
    p.add_argument("--timeout", type=float, default=2400.0,
                   help="seconds allowed for one mutant's tests (default 2400)")
    p.add_argument("--keep", action="store_true", help="keep the mutated copies")
    p.add_argument("--json", metavar="FILE", help="also write the results to FILE")
    a = p.parse_args(argv)

    problems = check_list(REPO, MUTANTS)
    if problems:
        print("tests/mutants.py: the mutant list no longer matches the code:", file=sys.stderr)
        for problem in problems:
            print("  " + problem, file=sys.stderr)
        return 2
    chosen = MUTANTS
    if a.only:
        wanted = [n for item in a.only for n in item.split(",") if n]
        unknown = sorted(set(wanted) - {m.name for m in MUTANTS})
        if unknown:
            print(f"unknown mutant(s): {', '.join(unknown)} (see --list)", file=sys.stderr)
            return 2
        chosen = [m for m in MUTANTS if m.name in wanted]
    if a.list:
        for m in chosen:
            print(f"{m.name:<38} {m.path}\n    {m.error}\n    first: {', '.join(m.likely)}")
        print(f"{len(chosen)} mutants")
        return 0

    work = Path(tempfile.mkdtemp(prefix="granfrag-mutants-"))
    snapshot = work / "pristine" / "tree"
    shutil.copytree(REPO, snapshot, ignore=COPY_IGNORE, symlinks=True)  # tests frozen as of now
    pristine = Pristine(work / "pristine", a.timeout)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip() or "?"
    dirty = subprocess.run(["git", "status", "--porcelain", "-uno", "--", "src", "tests"], cwd=REPO,
                           capture_output=True, text=True).stdout.strip()
    print(f"{len(chosen)} mutants of granfrag at {commit}{' (with local changes)' if dirty else ''},"
          f" {a.jobs} at a time; logs in {work}", flush=True)
    started = time.monotonic()
    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        futures = {pool.submit(judge, m, snapshot, work, pristine, a.timeout, a.keep): m
                   for m in chosen}
        for future in concurrent.futures.as_completed(futures):
            m = futures[future]
            try:
                r = future.result()
            except Exception as exc:  # a broken copy or the like: reported, not hidden
                r = {"name": m.name, "file": m.path, "error": m.error, "status": "ERROR",
                     "test": f"{type(exc).__name__}: {exc}", "seconds": 0.0}
            results[m.name] = r
            print(line(r), flush=True)
    wall = time.monotonic() - started
    ordered = [results[m.name] for m in chosen]
    counts = {s: sum(r["status"] == s for r in ordered)
              for s in ("CAUGHT", "SURVIVED", "TIMEOUT", "INVALID", "ERROR")}
    print("\nsummary")
    for r in ordered:
        print("  " + line(r))
    print(f"{len(ordered)} mutants: " + ", ".join(f"{n} {s.lower()}" for s, n in counts.items() if n)
          + f"; wall time {wall / 60:.1f} min; commit {commit}")
    if a.json:
        Path(a.json).write_text(json.dumps({"commit": commit, "local_changes": bool(dirty),
                                            "date": time.strftime("%Y-%m-%d %H:%M %Z"),
                                            "wall_seconds": round(wall, 1), "results": ordered},
                                           indent=1))
    if not a.keep:
        shutil.rmtree(pristine.tree, ignore_errors=True)
        for cache in ("numba-cache", "xdg-cache"):
            shutil.rmtree(pristine.scratch / cache, ignore_errors=True)
    ok = counts["CAUGHT"] + counts["TIMEOUT"] == len(ordered)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
