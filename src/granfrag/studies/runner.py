"""One run of a study, as a Dask task: load its scenario, run it with every output, measure it.

:func:`execute_run` is what the workers execute.  It never raises for an outcome of the run
itself: a point the scenario loader refuses (or a packing that does not fit) comes back as status
"invalid" with the loader's message, an instability (:class:`~granfrag.engine.simulation.SimulationError`) as
"failed", Ctrl-C as "interrupted", a full disk as "disk full" (the study stops), anything else as
"error" with the exception's type and text.
A worker that dies is Dask's business: the scheduler reschedules its task (see
:mod:`granfrag.studies.execute`).

The run's folder holds ``scenario.toml`` (written by the study, readable by ``granfrag run``), every
normal output of :func:`granfrag.io.run.run_with_outputs`, ``fragments.csv`` (each final
fragment's grain, elements and mass fraction) and ``attempts`` (how many times a worker started
it: 2 after a worker died under it once).
"""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

from ..atomic import write_json, write_text
from ..diskspace import DiskFull

SCENARIO_FILE = "scenario.toml"
ATTEMPTS_FILE = "attempts"
KEEP = {SCENARIO_FILE, ATTEMPTS_FILE}


def _api():
    """The names this task uses (imported late: a worker process pays for numba only here)."""
    from ..engine.simulation import SimulationError
    from ..geometry.packing import PackingError
    from ..io.run import run_with_outputs
    from ..scenario import ScenarioError, build_simulation, load_scenario

    return load_scenario, ScenarioError, build_simulation, PackingError, run_with_outputs, \
        SimulationError


def _clear(folder: Path) -> None:
    """Remove what an earlier, unfinished attempt left (keeps scenario.toml and attempts)."""
    for p in folder.iterdir():
        if p.name in KEEP:
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def _count_attempt(folder: Path) -> int:
    f = folder / ATTEMPTS_FILE
    try:
        n = int(f.read_text().strip() or 0) + 1
    except (OSError, ValueError):
        n = 1
    write_text(f, f"{n}\n")
    return n


def _write_fragments(path: Path, frags) -> None:
    write_text(path, "grain,elements,mass_fraction\n"
               + "".join(f"{int(g)},{int(k)},{float(m)!r}\n" for g, k, m in frags))


def _note(folder: Path, status: str, message: str) -> None:
    """A run.json for a run that never started (the run_info reporter writes it for the others)."""
    write_json(folder / "run.json", {"status": status, "message": message})


def set_threads(threads: int) -> int:
    """Use ``threads`` numba threads in this process (at most its pool size); returns the count."""
    import numba

    n = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


def execute_run(folder: str, threads: int) -> dict:
    """Run the scenario in ``folder``/scenario.toml there; returns status, message, metrics.

    Parameters
    ----------
    folder : str
        The run's folder (absolute; on a file system the workers share for a remote cluster).
    threads : int
        numba threads for this run.

    Returns
    -------
    dict
        ``status``, ``message``, ``attempts``, ``worker`` (host:pid), ``threads`` and, for a run
        that started, the columns of :data:`granfrag.studies.metrics.METRICS`.
    """
    from .metrics import run_metrics

    load_scenario, ScenarioError, build_simulation, PackingError, run_with_outputs, \
        SimulationError = _api()
    folder = Path(folder)
    try:
        attempts = _count_attempt(folder)
        _clear(folder)
    except DiskFull as exc:
        return {"status": "disk full", "message": str(exc)}
    used = set_threads(threads)
    row = {"attempts": attempts, "threads": used, "worker": f"{os.uname().nodename}:{os.getpid()}"}
    t0 = time.perf_counter()
    try:
        scn = load_scenario(folder / SCENARIO_FILE)
        setup = build_simulation(scn)
    except (ScenarioError, PackingError) as exc:
        row.update(status="invalid", message=str(exc), wall_s=time.perf_counter() - t0)
        _note(folder, "invalid", str(exc))
        return row
    except KeyboardInterrupt:
        row.update(status="interrupted", message="interrupted while building")
        return row
    except DiskFull as exc:
        row.update(status="disk full", message=str(exc))
        return row
    except Exception as exc:  # noqa: BLE001 - recorded in the table, the study goes on
        row.update(status="error", message=f"{type(exc).__name__}: {exc}",
                   wall_s=time.perf_counter() - t0)
        _note(folder, "error", row["message"])
        return row
    set_threads(used)  # build_simulation applies run.threads; the study's choice stands
    try:
        result = run_with_outputs(setup, folder, check_folder=False)  # _clear did the clearing
    except SimulationError as exc:  # run_with_outputs catches these; kept for safety
        row.update(status="failed", message=str(exc))
        return row
    except DiskFull as exc:  # run_with_outputs stops on these; kept for safety
        row.update(status="disk full", message=str(exc))
        return row
    except Exception as exc:  # noqa: BLE001
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
        return row
    if result.status == "disk full":
        row.update(status=result.status, message=result.message)
        return row
    metrics, frags = run_metrics(setup, result.wall_time, result.steps)
    try:
        _write_fragments(folder / "fragments.csv", frags)
    except DiskFull as exc:
        row.update(status="disk full", message=str(exc))
        return row
    row.update(metrics)
    row.update(status=result.status, message=result.message)
    return row
