"""Continuing a checkpointed run and its outputs: what ``granfrag resume DIR`` does.

The checkpoint (DIR/checkpoint.h5, written by the :class:`~granfrag.io.recorder.Recorder`) holds
the simulation's whole state and, under /extra, the scenario, the packing, the grains and the
recorder's samples, frames and schedules.  :func:`resume_with_outputs` loads it, rebuilds the
:class:`~granfrag.scenario.Setup` without packing or building again, cuts results.h5,
timeseries.csv and the ParaView frames back to what the checkpoint knew (a run killed after its
checkpoint had written more) and runs on to the scenario's duration or ``until``.  The outputs
then hold the same numbers, bit for bit, as those of a run that was never stopped.

A checkpoint whose scenario is not the one of the run in DIR (run.json) is refused, as is one of
another format version (:class:`~granfrag.engine.checkpoint.CheckpointError`).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..engine.checkpoint import CheckpointError, load_checkpoint
from ..engine.simulation import Simulation
from ..geometry.grains import GrainSet
from ..geometry.packing import Packing
from ..scenario import Setup, parse_scenario
from .recorder import CHECKPOINT, Recorder, RunResult, drive
from .signals import StopFlag, catch_stop_signals


class ResumeError(ValueError):
    """A run that cannot be continued (the message says why)."""


def load_setup(path) -> tuple[Setup, dict]:
    """(Setup, recorder state) from a run's checkpoint file ``path``."""
    sim, extra = load_checkpoint(path)
    if not isinstance(sim, Simulation) or "run" not in extra or "recorder" not in extra:
        raise CheckpointError(f"{path}: a simulation checkpoint without a run's outputs "
                              "(written by sim.save, not by a run): load it with Simulation.load")
    run = extra["run"]
    raw = json.loads(run["scenario"])
    scn = parse_scenario(raw, run["scenario_file"] or None, check_geometry=False)
    scn._load = (np.asarray(run["load_times"]), np.asarray(run["load_values"]))
    setup = Setup(sim, scn, Packing(**run["packing"]), GrainSet(**run["grains"]),
                  int(run["piston_wall"]), float(run["piston_start"]))
    return setup, extra["recorder"]


def _check_same_run(out: Path, setup: Setup) -> None:
    info_path = out / "run.json"
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ResumeError(f"{info_path}: cannot read the run to continue ({exc})") from None
    if info.get("scenario") != setup.scenario.raw:
        raise ResumeError(f"{out / CHECKPOINT}: written by a different scenario than the run in "
                          f"{out} (run.json); refusing to mix two runs")


def resume_with_outputs(out_dir, until: float | None = None, on_sample=None, reporter=None, *,
                        stop: StopFlag | None = None, handle_signals: bool = True,
                        loaded: tuple | None = None) -> RunResult:
    """Continue the run in ``out_dir`` from its checkpoint to the end the run had (the scenario's
    duration, or an earlier resume's ``until``), or to ``until`` [s] (which may lie beyond it),
    writing on into the same outputs.  ``loaded`` is what :func:`load_setup` returned for this
    folder's checkpoint, if the caller has it already."""
    out = Path(out_dir)
    path = out / CHECKPOINT
    if not path.is_file():
        raise ResumeError(f"{out}: no {CHECKPOINT} to resume from (set [output] "
                          "checkpoint_interval, or stop a run with Ctrl-C or SIGTERM)")
    setup, state = loaded if loaded is not None else load_setup(path)
    _check_same_run(out, setup)
    end = float(state.get("until", setup.scenario.run.duration)) if until is None else float(until)
    if not end > setup.simulation.time - 0.5 * setup.simulation.dt:
        raise ResumeError(f"until = {end:g} s: the checkpoint is already at "
                          f"t = {setup.simulation.time:.6g} s")
    ctx = catch_stop_signals(stop) if handle_signals else _null(stop)
    with ctx as flag:
        rec = Recorder(setup, out, on_sample, reporter, stop=flag, state=state)
        rec.checkpoint_path = path
        return drive(rec, end, flag)


def _null(stop):
    from contextlib import nullcontext

    return nullcontext(stop or StopFlag())
