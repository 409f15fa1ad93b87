"""Continuing a checkpointed run and its outputs: what ``granfrag resume DIR`` does.

The checkpoint (DIR/checkpoint.h5, :mod:`granfrag.io.reporters.checkpoint`) holds the simulation's
whole state and, under /extra, the set-up and each reporter's state.  :func:`resume_with_outputs`
loads it, rebuilds the :class:`~granfrag.scenario.Setup` without packing or building again, lets
each reporter cut its files back to what the checkpoint knew (a run killed after its checkpoint had
written more) and runs on to the scenario's duration or ``until``.  The outputs then hold the same
numbers, bit for bit, as those of a run that was never stopped.

A checkpoint whose scenario is not the one of the run in DIR (run.json) is refused, as is one of
another format version (:class:`~granfrag.engine.checkpoint.CheckpointError`).  A damaged
checkpoint.h5 (:class:`~granfrag.engine.checkpoint.DamagedCheckpoint`) is never resumed from:
:func:`load_latest` falls back to checkpoint.previous.h5 when that one is whole (the damaged file
is kept as checkpoint.damaged.h5 and the previous one becomes checkpoint.h5), and refuses the
folder, naming both files and what is damaged, when it is not.  Temporary files a killed run
left (``.*.tmp``) are removed before the run goes on.
"""
from __future__ import annotations

import json
from pathlib import Path

import os

from ..engine.checkpoint import CheckpointError, DamagedCheckpoint, load_checkpoint
from ..engine.simulation import Simulation
from ..scenario import Setup
from .reporters import CHECKPOINT
from .reporters.checkpoint import PREVIOUS
from .run import RunResult, _signals, drive, outputs_of
from .setup_state import setup_from_state
from .signals import StopFlag


class ResumeError(ValueError):
    """A run that cannot be continued (the message says why)."""


def load_setup(path) -> tuple[Setup, dict]:
    """(Setup, the reporters' states) from a run's checkpoint file ``path``."""
    sim, extra = load_checkpoint(path, Simulation)
    if "run" not in extra or "reporters" not in extra:
        raise CheckpointError(f"{path}: a simulation checkpoint without a run's outputs "
                              "(written by sim.save, not by a run): load it with Simulation.load")
    return setup_from_state(sim, extra["run"]), extra["reporters"]


DAMAGED = "checkpoint.damaged.h5"


def load_latest(out_dir) -> tuple[tuple, str]:
    """(what :func:`load_setup` returns, a note) for the last whole checkpoint of the run in
    ``out_dir`` (module doc); the note is empty unless the last one was damaged."""
    out = Path(out_dir)
    path, previous = out / CHECKPOINT, out / PREVIOUS
    try:
        return load_setup(path), ""
    except DamagedCheckpoint as exc:
        if not previous.is_file():
            raise
        damage = exc
    try:
        loaded = load_setup(previous)
    except CheckpointError as exc:
        raise DamagedCheckpoint(f"{damage}; and the previous one cannot be used either: {exc}"
                                ) from None
    os.replace(path, out / DAMAGED)
    os.replace(previous, path)
    note = (f"{damage}; kept as {DAMAGED}. Resuming from the previous checkpoint instead "
            f"(t = {loaded[0].simulation.time:.6g} s), now {CHECKPOINT}")
    return loaded, note


def clear_temporaries(out: Path) -> list[Path]:
    """Remove the temporary files (``.*.tmp``, :mod:`granfrag.atomic`) a killed run left in
    ``out`` and its frames/ and figures/; returns them."""
    gone = []
    for folder in (out, out / "frames", out / "figures"):
        for p in folder.glob(".*.tmp"):
            if p.is_file():
                p.unlink(missing_ok=True)
                gone.append(p)
    return gone


def _check_same_run(out: Path, setup: Setup) -> None:
    info_path = out / "run.json"
    try:
        info = json.loads(info_path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ResumeError(f"{info_path}: cannot read the run to continue ({exc})") from None
    if info.get("scenario") != setup.scenario.raw:
        raise ResumeError(f"{out / CHECKPOINT}: written by a different scenario than the run in "
                          f"{out} (run.json); refusing to mix two runs")


def resume_with_outputs(out_dir, until: float | None = None, on_sample=None, progress=None, *,
                        stop: StopFlag | None = None, handle_signals: bool = True,
                        loaded: tuple | None = None, reporters=()) -> RunResult:
    """Continue the run in ``out_dir`` from its checkpoint to the end the run had (the scenario's
    duration, or an earlier resume's ``until``), or to ``until`` [s] (which may lie beyond it),
    writing on into the same outputs.  ``loaded`` is what :func:`load_setup` returned for this
    folder's checkpoint, if the caller has it already; ``reporters`` are the caller's own outputs,
    as given to :func:`~granfrag.io.run.run_with_outputs` (each continues from its state)."""
    out = Path(out_dir)
    path = out / CHECKPOINT
    if not path.is_file():
        raise ResumeError(f"{out}: no {CHECKPOINT} to resume from (set [output] "
                          "checkpoint_interval, or stop a run with Ctrl-C or SIGTERM)")
    setup, states = loaded if loaded is not None else load_latest(out)[0]
    _check_same_run(out, setup)
    clear_temporaries(out)
    sim = setup.simulation
    end = float(states["run_info"]["until"]) if until is None else float(until)
    if not end > sim.time - 0.5 * sim.dt:
        raise ResumeError(f"until = {end:g} s: the checkpoint is already at t = {sim.time:.6g} s")
    with _signals(stop, handle_signals) as flag:
        scheduler, _ = outputs_of(setup, out, progress, flag, reporters, on_sample)
        try:
            scheduler.restore(states)
        except KeyError as exc:
            raise ResumeError(f"{path}: {exc.args[0]}; resume with the outputs and reporters "
                              "the run had") from None
        return drive(scheduler, end, flag)
