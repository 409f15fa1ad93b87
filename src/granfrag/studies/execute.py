"""Running a study on Dask: plan, skip what is done, submit the rest, record each run as it ends.

:func:`run_study` lays out the output folder::

    DIR/study.json          the study as expanded (axes, seeds, runs) and where it ran
    DIR/study.csv           one row per ended run (see :mod:`granfrag.studies.table`)
    DIR/runs/<name>/        one folder per run: scenario.toml and every normal output
    DIR/study.md, DIR/points.csv, DIR/tests.csv, DIR/figures/   the summary (when all runs ended)

Each pending run's scenario is written to its folder and checked by the scenario loader first (no
geometry): a point the loader refuses is recorded as "invalid" with the loader's message and never
sent.  The others are submitted as Dask tasks (:func:`granfrag.studies.runner.execute_run`), in
order; a row is written the moment each one ends.  A task whose workers died twice comes back as
``KilledWorker`` and is recorded as "lost".  Ctrl-C cancels what is left, closes the cluster and
returns: the table holds exactly the runs ended so far, and the same command carries on.  A full
disk (a run that ended "disk full", or a file of the study that could not be written:
:class:`granfrag.diskspace.DiskFull`) stops the study the same way, with ``disk_full`` saying
which file; that run gets no row, so the same command reruns it once space is freed.
"""
from __future__ import annotations

import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import write_json
from ..diskspace import DiskFull
from .cluster import Plan, local_client, plan_local, remote_client
from .expand import RunSpec, expand
from .runner import ATTEMPTS_FILE, SCENARIO_FILE, execute_run
from .schema import Study, load_study
from .table import StudyTable, columns_for


@dataclass
class StudyOutcome:
    """What :func:`run_study` did."""

    study: Study
    out_dir: Path
    plan: Plan | None
    total: int
    skipped: int
    ran: int = 0
    statuses: dict = field(default_factory=dict)
    interrupted: bool = False
    wall_time: float = 0.0
    disk_full: str | None = None


class _DiskFullStop(Exception):
    """A full disk stops the study (module doc)."""


def _base_row(r: RunSpec) -> dict:
    row = {"run": r.name, "index": r.index, "seed": r.seed}
    row.update(r.point)
    return row


def prepare_run(study: Study, r: RunSpec, folder: Path, threads: int) -> str | None:
    """Write the run's scenario.toml; None if the scenario loader accepts it, else its message."""
    from ..io import toml
    from ..scenario import ScenarioError, load_scenario

    scenario = r.scenario
    if "run.threads" not in study.fixed and "run.threads" not in study.axes:
        scenario = dict(scenario)
        scenario["run"] = dict(scenario.get("run", {}), threads=threads)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ATTEMPTS_FILE).unlink(missing_ok=True)  # counts this invocation's tries only
    toml.write(folder / SCENARIO_FILE, scenario)
    try:
        load_scenario(folder / SCENARIO_FILE, check_geometry=False)
    except ScenarioError as exc:
        return str(exc)
    return None


def run_study(study_file, out_dir=None, scheduler: str | None = None, workers: int | None = None,
              threads: int | None = None, retry_failed: bool = False, on_start=None,
              on_row=None, summarise: bool = True) -> StudyOutcome:
    """Run every run of the study in ``study_file`` that has no row yet (or did not finish, with
    ``retry_failed``), then write the summary.

    Parameters
    ----------
    study_file : path
    out_dir : path, optional
        Default ``<study stem>_study`` beside the current directory.
    scheduler : str, optional
        Address of a running Dask scheduler; default a local cluster.
    workers, threads : int, optional
        Local worker processes and numba threads per run (:func:`~granfrag.studies.cluster.plan_local`);
        ``threads`` also overrides the study's ``threads``.
    on_start : callable(outcome, pending), optional
        Called once the cluster is up (``outcome.plan`` says how), before any run.
    on_row : callable(row, ended, pending), optional
        Called after each row is written.
    summarise : bool
        Write study.md, points.csv, tests.csv and the figures when no run is left.
    """
    t_start = time.perf_counter()
    study_file = Path(study_file)
    study = load_study(study_file)
    runs = expand(study)
    out = Path(out_dir) if out_dir is not None else Path(f"{study_file.stem}_study")
    out = out.resolve()
    (out / "runs").mkdir(parents=True, exist_ok=True)
    table = StudyTable(out / "study.csv", columns_for(list(study.axes)))
    done = table.done(retry_failed)
    pending = [r for r in runs if r.name not in done]
    outcome = StudyOutcome(study, out, None, len(runs), len(runs) - len(pending))
    threads = threads or study.threads

    client = cluster = None
    if pending:
        if scheduler:
            client, plan = remote_client(scheduler, threads)
        else:
            plan = plan_local(len(pending), workers, threads)
        outcome.plan = plan
    write_json(out / "study.json", {
        "study_file": str(study.source), "title": study.title,
        "scenario": str(study.scenario_path), "axes": study.axes, "set": study.fixed,
        "seeds": study.seeds, "seed_keys": study.seed_keys, "compare": study.compare,
        "runs": [r.name for r in runs],
        "cluster": outcome.plan.describe() if outcome.plan else None})

    ended = 0

    def record(row: dict) -> None:
        nonlocal ended
        ended += 1
        if row.get("status") == "disk full":
            outcome.disk_full = f"run {row['run']}: {row.get('message')}"
            raise _DiskFullStop
        if row.get("status") != "interrupted":
            try:
                table.put(row)
            except DiskFull as exc:
                outcome.disk_full = str(exc)
                raise _DiskFullStop from None
        outcome.statuses[row["status"]] = outcome.statuses.get(row["status"], 0) + 1
        if on_row is not None:
            on_row(row, ended, len(pending))

    futures = {}
    try:
        if pending:
            to_send = []
            for r in pending:
                msg = prepare_run(study, r, out / "runs" / r.name, outcome.plan.threads)
                if msg is not None:
                    record(dict(_base_row(r), status="invalid", message=msg, attempts=0))
                else:
                    to_send.append(r)
            if to_send:
                if client is None:
                    client = local_client(outcome.plan)
                    cluster = client.cluster
                if on_start is not None:
                    on_start(outcome, len(to_send))
                token = uuid.uuid4().hex[:8]
                for r in to_send:
                    fut = client.submit(execute_run, str(out / "runs" / r.name), outcome.plan.threads,
                                        key=f"granfrag-run-{r.name}-{token}", pure=False)
                    futures[fut] = r
                _collect(futures, record, out / "runs")
        outcome.ran = ended
    except KeyboardInterrupt:
        outcome.interrupted = True
        outcome.ran = ended
    except (_DiskFullStop, DiskFull) as exc:
        if isinstance(exc, DiskFull):
            outcome.disk_full = str(exc)
        outcome.interrupted = True
        outcome.ran = ended
    finally:
        if futures and client is not None:
            try:
                client.cancel(list(futures))
            except Exception:  # noqa: BLE001 - closing anyway
                pass
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    outcome.wall_time = time.perf_counter() - t_start
    if summarise and not outcome.interrupted:
        from .report import write_summary

        write_summary(study, out)
    return outcome


def _attempts(folder: Path):
    try:
        return int((folder / ATTEMPTS_FILE).read_text().strip())
    except (OSError, ValueError):
        return None


def _collect(futures: dict, record, runs_dir: Path) -> None:
    """Record each future's row as it completes (``KilledWorker``: status "lost")."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    for fut in as_completed(list(futures)):
        r = futures[fut]
        base = _base_row(r)
        try:
            result = fut.result()
        except KilledWorker as exc:
            result = {"status": "lost", "message": f"its worker died twice while running it ({exc})",
                      "attempts": _attempts(runs_dir / r.name)}
        except Exception as exc:  # noqa: BLE001 - recorded, the study goes on
            result = {"status": "error", "message": f"{type(exc).__name__}: {exc}"}
        base.update(result)
        record(base)
