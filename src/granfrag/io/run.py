"""A run with its outputs: :func:`run_with_outputs` (what ``granfrag run`` does) and :func:`drive`,
which steps the simulation to the end with the scheduler of its reporters observing and finishes
them however the run ends (Ctrl-C, SIGTERM, an unstable run), so every output written before the
stop stays readable: the figures mark the stop on their time axes, the bed is drawn as it was at
the stop, and run.json lists the snapshots the run never reached.

A full disk (or quota, or a read-only file system: :class:`granfrag.diskspace.DiskFull`) stops
the run as a signal does, with status "disk full": the outputs are completed where there is room,
run.json says so where it can be written, and no new checkpoint is written (the outputs may hold
less than the run's state knows), so the last good checkpoint stays and ``granfrag resume``
continues from it once space is freed.
"""
from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

from ..diskspace import DiskFull, no_room_reason
from ..engine.simulation import SimulationError
from ..protocols.loop import step_until
from .outdir import check_output_dir, clear_previous_run
from .progress import ProgressDisplay
from .progress import SimulationProgress
from .reporters import Run, standard_reporters
from .scheduler import Scheduler
from .signals import StopFlag, StopRequested, catch_stop_signals


@dataclass
class RunResult:
    """How a run ended: ``status`` is "finished", "interrupted" (SIGINT, Ctrl-C), "terminated"
    (SIGTERM), "disk full" (module doc) or "failed"; ``message`` says why; ``signal`` names a stop signal that arrived
    (also one that only cut the figures short), else None."""

    status: str
    message: str
    out_dir: Path
    wall_time: float
    steps: int
    sim_time: float
    files: list[str] = field(default_factory=list)
    signal: str | None = None
    checkpoint: Path | None = None


def outputs_of(setup, out_dir, progress=None, stop: StopFlag | None = None, reporters=(),
               on_sample=None) -> tuple[Scheduler, dict]:
    """The scheduler of a run's standard reporters (:func:`~.reporters.standard_reporters`) with
    ``reporters`` (the caller's own, before the checkpoint) and, if given, ``on_sample(moment)``
    called at each sample; returns it and the standard reporters by name."""
    run = Run(setup, Path(out_dir), progress or ProgressDisplay(quiet=True), stop,
              until=setup.scenario.run.duration, steps0=setup.simulation.step_count)
    scheduler = Scheduler(run, [], samples=None)
    named = standard_reporters(run, scheduler, extra=reporters, on_sample=on_sample)
    scheduler.reporters = list(named.values())
    scheduler.samples = named["series"]
    return scheduler, named


def run_with_outputs(setup, out_dir, on_sample=None, progress=None, *, overwrite: bool = False,
                     stop: StopFlag | None = None, handle_signals: bool = True,
                     check_folder: bool = True, reporters=()) -> RunResult:
    """Run ``setup`` for the scenario's duration, writing every output into ``out_dir``.

    ``on_sample(moment)`` is called after each sample; ``progress`` (a
    :class:`~granfrag.io.progress.ProgressDisplay`) shows the progress of the run and of the figures;
    ``reporters`` are outputs of the caller's own (:class:`~.reporters.base.Reporter`).  The
    folder is checked first (:func:`granfrag.io.outdir.check_output_dir`: a folder holding a
    previous run is refused unless ``overwrite``, which clears that run's files).  SIGINT
    (Ctrl-C) and SIGTERM stop the run at the next chunk with a checkpoint (``handle_signals``,
    in the main thread; or set ``stop`` yourself); a
    :class:`~granfrag.engine.simulation.SimulationError` stops it too.  The outputs written so far
    are completed (figures, run.json) and the result says how it ended.  ``check_folder=False``
    leaves the folder to the caller (a parameter study keeps its own files there and clears the
    rest itself)."""
    out = Path(out_dir)
    if check_folder:
        check_output_dir(out, overwrite)
        clear_previous_run(out)
    out.mkdir(parents=True, exist_ok=True)
    with _signals(stop, handle_signals) as flag:
        scheduler, _ = outputs_of(setup, out, progress, flag, reporters, on_sample)
        return drive(scheduler, setup.scenario.run.duration, flag)


def _signals(stop, handle_signals):
    return catch_stop_signals(stop) if handle_signals else nullcontext(stop or StopFlag())


def drive(scheduler: Scheduler, until: float, flag: StopFlag | None = None) -> RunResult:
    """Start the outputs of ``scheduler``, run the simulation up to time ``until`` [s] with it
    observing, then finish the outputs.  Chunks end on the step nearest to each output time due
    (:mod:`.reporters.base`); a resumed run restores the reporters' schedules, so it stops on the
    same steps as the run it continues."""
    run = scheduler.run
    sim, checkpoint = run.sim, _checkpoint_of(scheduler)
    run.until = until
    status, message, signal_name, error = "finished", "", None, None
    try:
        scheduler.start()
        scheduler(sim)  # t = 0, or whatever was due when a checkpoint was written
        with run.progress.phase("run", total=until) as phase:
            series = scheduler.samples
            shown = SimulationProgress(phase, extra=lambda s: {
                "grains fragmented": series.rows["broken_grains"][-1]}, start_step=sim.step_count)
            # one chunk from each output due to the next (not 1 % of the run: the progress line
            # follows the outputs, as the figures and files do)
            step_until(sim, until=until, every=2 ** 62, next_due=scheduler.next_due,
                       observers=[scheduler], progress=shown)
    except StopRequested as exc:
        status, signal_name = exc.status, exc.signal_name
        message = f"{exc.status} by {signal_name} at t = {sim.time:.6g} s"
        try:
            checkpoint.write()
            message += f"; checkpoint written: continue with `granfrag resume {run.out}`"
        except Exception as err:  # the outputs must still be closed
            message += f"; no checkpoint: {err}"
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {sim.time:.6g} s"
        if checkpoint.path is not None:
            message += f"; the last checkpoint ({checkpoint.path.name}) can be resumed"
    except SimulationError as exc:
        status, message = "failed", str(exc)
    except Exception as exc:  # a full disk stops; anything else (a reporter's own error): the
        if isinstance(exc, DiskFull) or no_room_reason(exc):  # outputs say so, then it propagates
            status, message = "disk full", disk_full_message(exc, sim, checkpoint, run.out)
        else:
            status, message = "failed", f"{type(exc).__name__}: {exc}"
            error = exc
    finally:
        ending = scheduler.finish(status, message)
    if error is not None:
        raise error
    if flag is not None and flag.signal_name and signal_name is None:
        signal_name = flag.signal_name
    files = sorted(str(p.relative_to(run.out)) for p in run.out.rglob("*") if p.is_file())
    return RunResult(ending.status, ending.full_message, run.out, run.wall_time,
                     sim.step_count - run.steps0, sim.time, files, signal_name, checkpoint.path)


def disk_full_message(exc: BaseException, sim, checkpoint, out: Path) -> str:
    """What a run stopped by a full disk says: the write that failed, and how to go on."""
    what = str(exc) if isinstance(exc, DiskFull) else f"disk full: {exc}"
    where = f"stopped at t = {sim.time:.6g} s"
    if checkpoint.path is not None and checkpoint.saved_time is not None:
        return (f"{what}; {where}; the last checkpoint ({checkpoint.path.name}, t = "
                f"{checkpoint.saved_time:.6g} s) is kept: free space, then continue with "
                f"`granfrag resume {out}`")
    if getattr(checkpoint.run.scenario.output, "checkpoint_interval", None):
        return (f"{what}; {where}; no checkpoint had been written yet, so nothing can be "
                "resumed: free space and run it again")
    return (f"{what}; {where}; no checkpoint had been written (set [output] "
            "checkpoint_interval to be able to continue a run after a full disk)")


def _checkpoint_of(scheduler: Scheduler):
    from .reporters.checkpoint import Checkpoint

    return next(r for r in scheduler.reporters if isinstance(r, Checkpoint))
