"""``granfrag validate``, ``run`` and ``resume``."""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from .common import (EXIT_DISK_FULL, EXIT_SCENARIO, MAX_MEMORY_HELP, _bed_line, _build, _Command,
                     _console, _load, _report, app, warn_space)

def predicted_stops(scn, derived) -> list[str]:
    """Why a run of ``scn`` is expected to stop before its end, from its derived quantities:
    an element contact must overlap more than ``run.max_overlap`` before it carries a bond
    strength, so a load that breaks bonds that way stops the run at max_overlap first."""
    limit = scn.run.max_overlap
    over = {k: v for k, v in derived.overlap_ratio.items() if v > limit}
    if not over:
        return []
    what = ", ".join(f"{k} {v:.3g} r" for k, v in over.items())
    return [f"an element contact carries the bond strength only at a Hertz overlap beyond "
            f"run.max_overlap = {limit:g} r ({what}): once the load presses contacts that far, "
            "the run stops (exit status 3) before those bonds can break; weaken the bonds (see "
            "bond.strength_basis), stiffen the material or lower the load"]


@app.command(cls=_Command)
def validate(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
             max_memory: float = typer.Option(16.0, "--max-memory", metavar="GIB",
                                              help=MAX_MEMORY_HELP)) -> None:
    """Check a scenario and print what it implies (counts, stiffnesses, masses, dt, failure strains)."""
    from ..scenario import derived_quantities, grain_centres
    from ..scenario.budget import estimate

    out = _console()
    scn = _load(file, max_memory)
    d = derived_quantities(scn)
    packing = grain_centres(scn, dry=True)
    stops = predicted_stops(scn, d)
    verdict = "valid, but expected to stop early (see below)" if stops else "valid"
    from rich.text import Text

    from ..scenario.errors import cut

    title = f"{file}: {verdict}" + (f" ({cut(scn.title, 200)})" if scn.title else "")
    table = Table(title=Text(title), show_header=False)
    table.add_column("quantity", style="bold")
    table.add_column("value")
    for k, v in d.lines():
        table.add_row(Text(k), Text(v))
    kind = scn.packing.kind
    table.add_row("estimated memory", f"{estimate(scn).memory / 2 ** 30:.3g} GiB "
                                      f"(limit {max_memory:g} GiB, --max-memory)")
    table.add_row("packing", f"{kind}: fraction {packing.fraction:.3f}, bed top {packing.height:.4g} m"
                  + (" (loose column before pouring)" if kind == "poured" else ""))
    out.print(table)
    for w in d.warnings:
        out.print(Text.assemble(("warning: ", "yellow"), w), soft_wrap=True)
    for s in stops:
        out.print(Text.assemble(("this run is expected to stop early: ", "bold red"), s),
                  soft_wrap=True)


@app.command(cls=_Command)
def run(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
        output: Optional[Path] = typer.Option(None, "-o", "--output", metavar="DIR",
                                              help="results folder (default: <file stem>_output)"),
        overwrite: bool = typer.Option(False, "--overwrite",
                                       help="replace the previous run in the results folder"),
        max_memory: float = typer.Option(16.0, "--max-memory", metavar="GIB", help=MAX_MEMORY_HELP),
        quiet: bool = typer.Option(False, "-q", "--quiet",
                                   help="no progress (neither bar nor log lines)"),
        log_interval: float = typer.Option(10.0, "--log-interval", metavar="SECONDS",
                                           help="seconds between progress lines when the output "
                                                "is not a terminal"),
        bed: Optional[Path] = typer.Option(None, "--bed", metavar="BEDFILE",
                                           help="prepared bed to start from (written there if "
                                                "absent; default: [bed] file, or the cache)")) -> None:
    """Run a scenario and write results.h5, CSV, ParaView frames, figures and run.json."""
    from ..io.outdir import OutputDirError, check_output_dir
    from ..io.progress import ProgressDisplay
    from ..io.run import run_with_outputs

    console, err = _console(), _console(stderr=True)
    if not log_interval >= 0.0:
        err.print(f"--log-interval = {log_interval}: must be >= 0 seconds", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    scn = _load(file, max_memory)
    out = output or Path(f"{file.stem}_output")
    try:
        check_output_dir(out, overwrite)
    except OutputDirError as exc:
        err.print(str(exc), markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    progress = ProgressDisplay(console, quiet=quiet, interval=log_interval)
    t0 = time.time()
    setup = _build(file, scn, progress, err, bed)
    sim = setup.simulation
    console.print(f"{file}: {setup.grains.count} grains, {sim.elements.count} elements, "
                  f"{sim.bonds.count} bonds; packing {setup.packing.kind} (fraction "
                  f"{setup.packing.fraction:.3f}); dt {sim.dt:.3g} s; built in {time.time() - t0:.1f} s",
                  markup=False)
    if setup.bed is not None:
        console.print(_bed_line(setup.bed, setup.packing.note), markup=False)
    warn_space(out, setup, err)
    try:
        result = run_with_outputs(setup, out, progress=progress, overwrite=overwrite)
    except OutputDirError as exc:  # the folder changed while the bed was built
        err.print(str(exc), markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    _report(result, sim, out, console, err)


@app.command(cls=_Command)
def resume(folder: Path = typer.Argument(..., metavar="DIR",
                                         help="results folder of a run with a checkpoint.h5"),
           until: Optional[float] = typer.Option(None, "--until", metavar="SECONDS",
                                                 help="run on to this time [s] (default: the "
                                                      "run's own end)"),
           quiet: bool = typer.Option(False, "-q", "--quiet",
                                      help="no progress (neither bar nor log lines)"),
           log_interval: float = typer.Option(10.0, "--log-interval", metavar="SECONDS",
                                              help="seconds between progress lines when the "
                                                   "output is not a terminal")) -> None:
    """Continue a stopped run from its checkpoint, writing on into the same outputs."""

    from ..diskspace import DiskFull
    from ..engine.checkpoint import CheckpointError
    from ..io.progress import ProgressDisplay
    from ..io.resume import ResumeError, load_latest, resume_with_outputs
    from ..scenario import ScenarioError

    console, err = _console(), _console(stderr=True)
    if until is not None and not (math.isfinite(until) and until > 0):
        err.print(f"--until = {until!r}: must be a finite time > 0 s", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    if not log_interval >= 0.0:
        err.print(f"--log-interval = {log_interval}: must be >= 0 seconds", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    try:
        (setup, state), note = load_latest(folder)
    except (CheckpointError, ScenarioError) as exc:
        err.print(f"cannot resume {folder}: {exc}", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    except DiskFull as exc:
        err.print(f"cannot resume {folder}: {exc}", markup=False)
        raise typer.Exit(EXIT_DISK_FULL)
    if note:
        err.print(f"warning: {note}", markup=False)
    sim = setup.simulation
    end = until if until is not None else float(state["run_info"]["until"])
    console.print(f"{folder}: resuming at t = {sim.time:.6g} s (step {sim.step_count}) up to "
                  f"t = {end:.6g} s", markup=False)
    progress = ProgressDisplay(console, quiet=quiet, interval=log_interval)
    warn_space(folder, setup, err, resumed=True)
    try:
        result = resume_with_outputs(folder, until, progress=progress, loaded=(setup, state))
    except DiskFull as exc:
        err.print(f"cannot resume {folder}: {exc}", markup=False)
        raise typer.Exit(EXIT_DISK_FULL)
    except (ResumeError, CheckpointError, ScenarioError, FileNotFoundError) as exc:
        err.print(f"cannot resume {folder}: {exc}", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    _report(result, sim, folder, console, err)


