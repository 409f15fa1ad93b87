"""What every ``granfrag`` command shares: the exit statuses, the typer application and its help
style, the consoles, loading a scenario, building its bed with progress, and the line that reports
how a run ended."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from typer.core import TyperCommand, TyperGroup

EXIT_SCENARIO = 2
EXIT_FAILED = 3
EXIT_DISK_FULL = 4
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
EXIT_STATUS = {"interrupted": EXIT_INTERRUPTED, "terminated": EXIT_TERMINATED,
               "failed": EXIT_FAILED, "disk full": EXIT_DISK_FULL}
#: Width of the output when it is not a terminal (a pipe, a file): wide enough that no table wraps.
PIPE_WIDTH = 200


class _PlainHelp:
    """Help text without typer's type placeholders: no ``<bool>`` after a flag or ``<path>`` after
    an argument (its metavar says it), and ``FILE`` rather than ``{FILE}`` in the usage line."""

    def get_params(self, ctx):
        params = super().get_params(ctx)
        for p in params:
            if getattr(p, "param_type_name", "") == "argument" or getattr(p, "is_flag", False):
                p.display_type_rich = lambda *args, **kwargs: None
        return params

    def collect_usage_pieces(self, ctx):
        return [s[1:-1] if s.startswith("{") and s.endswith("}") else s
                for s in super().collect_usage_pieces(ctx)]


class _Group(_PlainHelp, TyperGroup):
    pass


class _Command(_PlainHelp, TyperCommand):
    pass


app = typer.Typer(add_completion=False, no_args_is_help=True, cls=_Group,
                  help="DEM simulation of the impact fragmentation of granular beds (Jiang et al. 2014).")


def _console(stderr: bool = False) -> Console:
    """A console on stdout (or stderr); wide when it is not a terminal, so tables do not wrap.
    User text (file names, scenario values) never turns into emoji or highlighting; messages on
    stderr are never broken into lines."""
    kw = {"stderr": stderr, "emoji": False, "highlight": False, "soft_wrap": stderr}
    c = Console(**kw)
    return c if c.is_terminal else Console(width=PIPE_WIDTH, **kw)


def _version(value: bool) -> None:
    if value:
        from .._version import __version__

        print(f"granfrag {__version__}")
        raise typer.Exit()


@app.callback()
def _main(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the version and exit")) -> None:
    """DEM simulation of the impact fragmentation of granular beds (Jiang et al. 2014)."""


MAX_MEMORY_HELP = "refuse scenarios whose estimated memory exceeds this many GiB"


def _max_memory(gib: float) -> float:

    if not (math.isfinite(gib) and gib > 0):
        _console(stderr=True).print(f"--max-memory = {gib!r}: must be a finite number of GiB > 0",
                                    markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    return gib * 2 ** 30


def _load(path: Path, max_memory_gib: float = 16.0):
    from ..scenario import ScenarioError, load_scenario

    try:
        return load_scenario(path, max_memory=_max_memory(max_memory_gib))
    except ScenarioError as exc:
        _console(stderr=True).print(str(exc), markup=False)
        raise typer.Exit(EXIT_SCENARIO)


def _report(result, sim, out, console, err) -> None:
    steps_rate = result.steps / max(result.wall_time, 1e-9)
    console.print(f"{result.status}: t = {result.sim_time:.6g} s, {result.steps} steps in "
                  f"{result.wall_time:.1f} s ({steps_rate:.0f} steps/s, "
                  f"{steps_rate * sim.elements.count:.3g} element-steps/s); "
                  f"{int((sim.bonds.intact == 0).sum())} bonds broken; outputs in {out}/",
                  markup=False)
    if result.status in ("interrupted", "terminated", "disk full"):
        err.print(result.message, markup=False)
        raise typer.Exit(EXIT_STATUS[result.status])
    if result.status == "failed":
        err.print(f"the run failed: {result.message}", markup=False)
        raise typer.Exit(EXIT_FAILED)
    if result.signal:  # the run finished, a stop signal came during the figures
        err.print(f"{result.signal} received after the run had finished: its outputs are complete"
                  + (f" ({result.message})" if result.message else ""), markup=False)
        raise typer.Exit(EXIT_TERMINATED if result.signal == "SIGTERM" else EXIT_INTERRUPTED)


def warn_space(folder, setup, err, resumed: bool = False) -> None:
    """Print a warning when ``folder``'s file system has less room than the outputs of the run
    (the rest of it, ``resumed``) need (:func:`granfrag.io.space.space_warning`)."""
    from ..io.space import space_warning

    sim = setup.simulation
    line = space_warning(folder, setup, start=sim.time if resumed else 0.0)
    if line:
        err.print(f"warning: {line}", markup=False)


def _build(file: Path, scn, progress, err, bed_file: Optional[Path] = None, **kwargs):
    """Pack (or pour), prepare or reuse the bed, and build the Setup, with progress; a problem exits
    with EXIT_SCENARIO and a one-line message, a preparation that went unstable (a
    SimulationError: an overlap beyond max_overlap, a NaN) with EXIT_FAILED and one line."""
    from ..diskspace import DiskFull
    from ..engine.simulation import SimulationError
    from ..geometry.bed import BedFileError
    from ..geometry.packing import PackingError
    from ..io.progress import SimulationProgress
    from ..protocols.pour import pour_fields
    from ..scenario import ScenarioError, build_simulation, grain_centres
    from ..scenario.bed import BedPreparationError

    from ..warmup import ensure_kernels

    ensure_kernels(progress)
    try:
        if scn.bed.prepare:
            return build_simulation(scn, bed_file=bed_file, progress=bed_stages(progress),
                                    **kwargs)
        p = scn.packing
        if p.kind == "poured":
            with progress.phase("pouring", total=p.settle_time, bound=True) as phase:
                settling = SimulationProgress(phase, extra=pour_fields(p.settle_speed))
                packing = grain_centres(scn, progress=settling)
        else:
            with progress.phase("packing"):
                packing = grain_centres(scn)
        with progress.phase("building the bed"):
            return build_simulation(scn, packing, **kwargs)
    except DiskFull as exc:
        err.print(f"cannot build {file}: {exc}", markup=False, highlight=False)
        raise typer.Exit(EXIT_DISK_FULL)
    except (ScenarioError, PackingError, BedPreparationError, BedFileError, ValueError) as exc:
        err.print(f"cannot build {file}: {exc}", markup=False, highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    except SimulationError as exc:
        err.print(f"cannot build {file}: the bed's preparation went unstable: {exc}", markup=False,
                  highlight=False)
        raise typer.Exit(EXIT_FAILED)


class _StageReport:
    """A stage of the bed preparation shown as a phase (see :func:`bed_stages`)."""

    def __init__(self, phase, fields):
        from ..io.progress import SimulationProgress

        self.phase = phase
        self.loop = SimulationProgress(phase, extra=fields) if fields is not None else \
            (lambda sim, done, total: phase.update(done / total if total else None))

    def update(self, fraction=None, fields=None) -> None:
        self.phase.update(fraction, fields)


def bed_stages(progress):
    """The ``stage`` of :func:`granfrag.scenario.bed.prepare_bed` for a ProgressDisplay: each stage
    a phase "preparing the bed: <stage>", its fraction the simulated time against the stage's
    most time (so "left at most"), its numbers those of the stage's stop test."""
    from contextlib import contextmanager

    @contextmanager
    def stage(name, total, fields):
        with progress.phase(f"preparing the bed: {name}", total=total, bound=True) as phase:
            yield _StageReport(phase, fields)
    return stage


def _bed_line(bed, note: str) -> str:
    s = bed.statistics
    return (f"{note}; bed: {s['grains']} grains, mean coordination {s['coordination']:.2f}, "
            f"{s['loose_grains']} without contact, packing fraction {s['packing_fraction']:.3f}, "
            f"floor carries {s['floor_force_ratio']:.3f} of the weight, residual kinetic energy "
            f"{s['kinetic_energy']:.3g} J, largest overlap {s['max_overlap']:.3g} r, bond load "
            f"{s['bond_load_ratio']:.3g} of the quasi-static strength")


