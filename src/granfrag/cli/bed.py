"""``granfrag prepare`` (the bed, prepared and saved) and ``capacity`` (the bed's load capacity)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.table import Table

from .common import (EXIT_INTERRUPTED, EXIT_SCENARIO, _bed_line, _build, _Command, _console,
                     _load, app)


@app.command(cls=_Command)
def prepare(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
            output: Optional[Path] = typer.Option(None, "-o", "--output", metavar="BEDFILE",
                                                  help="bed file to write (default: [bed] file, "
                                                       "or the user cache)"),
            quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress"),
            log_interval: float = typer.Option(10.0, "--log-interval", metavar="SECONDS",
                                               help="seconds between progress lines when the "
                                                    "output is not a terminal")) -> None:
    """Prepare the scenario's bed (clusters settled in contact) and save it for later runs."""
    from ..io.progress import ProgressDisplay
    from ..scenario.bed import bed_file_of, cache_path

    console, err = _console(), _console(stderr=True)
    scn = _load(file)
    if not scn.bed.prepare:
        err.print(f"{file}: bed.prepare = false: this scenario uses no prepared bed",
                  highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    progress = ProgressDisplay(console, quiet=quiet, interval=log_interval)
    setup = _build(file, scn, progress, err, output)
    where = output or bed_file_of(scn) or cache_path(scn)
    console.print(_bed_line(setup.bed, setup.packing.note), highlight=False)
    console.print(f"bed file: {where}", highlight=False)


@app.command(cls=_Command)
def capacity(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
             speed: list[float] = typer.Option([0.025, 0.05], "--speed", metavar="M/S",
                                               help="piston speed (repeat for several)"),
             until: float = typer.Option(0.10, "--until", metavar="FRACTION",
                                         help="stop at this fraction of bonds broken"),
             seat_load: float = typer.Option(0.0, "--seat-load", metavar="N",
                                             help="seat the plate first, once for every "
                                                  "speed: at --seat-speed until the bed's "
                                                  "reaction reaches this load [N] (or a bond "
                                                  "breaks); 0: no seating"),
             seat_speed: float = typer.Option(0.1, "--seat-speed", metavar="M/S",
                                              help="plate speed of the seating phase, "
                                                   "faster than every --speed"),
             time_step: float = typer.Option(1.0, "--time-step", metavar="FRACTION",
                                             help="time step as a fraction of the largest "
                                                  "stable one (below 1 checks the loads' "
                                                  "convergence in the step)"),
             output: Optional[Path] = typer.Option(None, "-o", "--output", metavar="DIR",
                                                   help="folder for capacity.csv, .json, .png "
                                                        "(default: <file stem>_capacity)"),
             quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress"),
             log_interval: float = typer.Option(10.0, "--log-interval", metavar="SECONDS",
                                                help="seconds between progress lines")) -> None:
    """Crush the prepared bed quasi-statically at constant piston speeds: load against travel, and
    the load at the first broken bond and at 0.1 %, 1 % and 10 % of the bonds broken.  Each
    crush is written as soon as it ends; Ctrl-C keeps those (exit status 130)."""
    from ..io.capacity import write_capacity
    from ..io.progress import ProgressDisplay, SimulationProgress
    from ..io.signals import interrupt_on_sigint
    from ..protocols.crush import MAX_SPEED, seating_problem
    from ..protocols.loop import time_step_problem
    from ..scenario.capacity import LEVELS, crush, seat, speed_dependence

    console, err = _console(), _console(stderr=True)
    if not speed or any(not (v > 0 and v < MAX_SPEED) for v in speed):
        err.print(f"--speed = {speed}: each speed must be a number of m/s in (0, {MAX_SPEED:g})",
                  highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    if not 0 < until < 1:
        err.print(f"--until = {until}: must be a fraction in (0, 1)", highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    problem = (seating_problem(seat_load, seat_speed, speed, speed_name="every --speed")
               or time_step_problem(time_step))
    if problem is not None:
        key, value, rule = problem
        err.print(f"--{key.replace('_', '-')} = {value}: {rule}", highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    scn = _load(file)
    if not scn.bed.prepare:
        err.print(f"{file}: bed.prepare = false: the capacity is measured on a prepared bed",
                  highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    out = output or Path(f"{file.stem}_capacity")
    out.mkdir(parents=True, exist_ok=True)
    progress = ProgressDisplay(console, quiet=quiet, interval=log_interval)
    bed = _build(file, scn, progress, err).bed

    def broken(s):
        return {"broken": f"{s.broken_bond_count / max(s.bonds.count, 1):.2%}"}

    seated, curves = None, []
    doing = "the seating"
    try:
        with interrupt_on_sigint():  # Ctrl-C stops it even started with & from a script
            if seat_load > 0.0:  # one seating for every speed (scenario/capacity.seat)
                name = f"seating the plate at {seat_speed:g} m/s to {seat_load:g} N"
                with progress.phase(name, total=1.0, bound=True) as phase:
                    seated = seat(scn, bed, seat_load, seat_speed, speed, until_broken=until,
                                  progress=SimulationProgress(phase, extra=broken),
                                  time_step=time_step)
            for v in speed:
                doing = f"the crush at {v:g} m/s"
                with progress.phase(f"crushing at {v:g} m/s", total=1.0, bound=True) as phase:
                    start = 0 if seated is None else seated.simulation.step_count
                    curves.append(crush(scn, bed, v, until_broken=until, seated=seated,
                                        progress=SimulationProgress(phase, extra=broken,
                                                                    start_step=start),
                                        time_step=time_step))
                # each crush on disk as soon as it ends (the files replaced atomically)
                write_capacity(out, file, curves, speed_dependence(curves), scn.title)
    except KeyboardInterrupt:
        done = ", ".join(f"{c.speed:g}" for c in curves)
        kept = f"{out}/ holds the crushes at {done} m/s" if curves else "nothing was written"
        err.print(f"interrupted during {doing}: {kept}", highlight=False)
        raise typer.Exit(EXIT_INTERRUPTED)
    spread = speed_dependence(curves)
    table = Table(title=f"{file}: bed capacity", show_header=True)
    table.add_column("level")
    for c in curves:
        table.add_column(f"load at {c.speed:g} m/s [N]", justify="right")
        table.add_column("travel [mm]", justify="right")
    table.add_column("spread", justify="right")
    for name, _ in LEVELS:
        cells = []
        for c in curves:
            cells += [f"{c.loads[name]:.4g}", f"{c.travels[name] * 1e3:.3g}"]
        table.add_row(name, *cells, f"{spread[name]:.1%}")
    console.print(table)
    console.print(f"outputs in {out}/", highlight=False)


