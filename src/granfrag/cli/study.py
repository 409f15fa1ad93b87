"""``granfrag sweep``: a parameter study on Dask."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import EXIT_DISK_FULL, EXIT_INTERRUPTED, EXIT_SCENARIO, _Command, _console, app


@app.command(cls=_Command)
def sweep(file: Path = typer.Argument(..., metavar="STUDY", help="study TOML file"),
          output: Optional[Path] = typer.Option(None, "-o", "--output",
                                                help="study folder (default: <file stem>_study)"),
          scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                  help="address of a running Dask scheduler "
                                                       "(default: a local cluster)"),
          workers: Optional[int] = typer.Option(None, "--workers", min=1,
                                                help="local worker processes (default: cores / threads)"),
          threads: Optional[int] = typer.Option(None, "--threads", min=1,
                                                help="numba threads per run (default: cores / workers)"),
          retry_failed: bool = typer.Option(False, "--retry-failed",
                                            help="also rerun runs recorded as failed (unstable) or invalid"),
          ) -> None:
    """Run a parameter study on Dask: every point of the axes x seeds, one folder and one row each.

    Rerunning the same command skips the runs already in study.csv (but those lost or in error);
    Ctrl-C stops with the table
    holding exactly the runs ended so far (exit status 130), a full disk likewise (exit status 4)."""
    from ..diskspace import DiskFull
    from ..io.signals import interrupt_on_sigint
    from ..studies import StudyError, run_study

    console, err = _console(), _console(stderr=True)

    def started(outcome, pending):
        console.print(f"{file}: {outcome.total} runs ({outcome.study.point_count} points x "
                      f"{len(outcome.study.seeds)} seeds); {outcome.skipped} already in "
                      f"{outcome.out_dir / 'study.csv'}; running {pending}", highlight=False)
        console.print(outcome.plan.describe(), highlight=False)

    def ended(row, k, n):
        frac = row.get("broken_fraction")
        what = f", {100 * frac:.3g} % of bonds broken" if frac is not None else ""
        wall = row.get("wall_s")
        took = f" in {wall:.1f} s" if wall is not None else ""
        msg = " ".join(line.strip() for line in str(row.get("message") or "").splitlines())
        note = "" if row["status"] == "finished" else f": {msg[:300]}"
        retried = f" (attempt {row['attempts']})" if (row.get("attempts") or 1) > 1 else ""
        console.print(f"[{k}/{n}] {row['run']}: {row['status']}{took}{what}{retried}{note}",
                      markup=False, highlight=False)

    try:
        with interrupt_on_sigint():  # Ctrl-C stops it even started with & from a script
            outcome = run_study(file, output, scheduler=scheduler, workers=workers,
                                threads=threads, retry_failed=retry_failed, on_start=started,
                                on_row=ended)
    except StudyError as exc:
        err.print(str(exc), markup=False, highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    except DiskFull as exc:  # before any run: the study's folder has no room
        err.print(f"stopped, the disk is full: {exc}", markup=False, highlight=False)
        raise typer.Exit(EXIT_DISK_FULL)
    except ValueError as exc:  # a table of another study in the folder
        err.print(str(exc), markup=False, highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    out = outcome.out_dir
    if outcome.disk_full:
        err.print(f"stopped, the disk is full: {outcome.disk_full}; {out / 'study.csv'} holds the "
                  "runs ended so far: free space, then rerun the same command to carry on",
                  markup=False, highlight=False)
        raise typer.Exit(EXIT_DISK_FULL)
    if outcome.interrupted:
        err.print(f"interrupted: {out / 'study.csv'} holds the runs ended so far; rerun the same "
                  "command to carry on", markup=False, highlight=False)
        raise typer.Exit(EXIT_INTERRUPTED)
    counts = ", ".join(f"{n} {s}" for s, n in sorted(outcome.statuses.items())) or "nothing to run"
    console.print(f"{outcome.ran} runs in {outcome.wall_time:.1f} s ({counts}); "
                  f"{outcome.skipped} skipped; table {out / 'study.csv'}, summary {out / 'study.md'}",
                  highlight=False)


