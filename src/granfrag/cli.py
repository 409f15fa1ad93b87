"""The ``granfrag`` command: ``run``, ``validate`` and ``info``.

Errors in a scenario print one clean line per problem (no traceback) and exit with status 2; a run
stopped by Ctrl-C exits with 130 and one that went unstable with 3, both after finishing the outputs
written so far.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="DEM simulation of the impact fragmentation of granular beds (Jiang et al. 2014).")
console = Console()
err = Console(stderr=True)

EXIT_SCENARIO = 2
EXIT_FAILED = 3
EXIT_INTERRUPTED = 130


def _load(path: Path):
    from .scenario import ScenarioError, load_scenario

    try:
        return load_scenario(path)
    except ScenarioError as exc:
        err.print(str(exc), markup=False, highlight=False)
        raise typer.Exit(EXIT_SCENARIO)


@app.command()
def validate(file: Path = typer.Argument(..., help="scenario TOML file")) -> None:
    """Check a scenario and print what it implies (counts, stiffnesses, masses, dt, failure strains)."""
    from .scenario import derived_quantities, grain_centres

    scn = _load(file)
    d = derived_quantities(scn)
    packing = grain_centres(scn, dry=True)
    table = Table(title=f"{file}: valid" + (f" ({scn.title})" if scn.title else ""), show_header=False)
    table.add_column("quantity", style="bold")
    table.add_column("value")
    for k, v in d.lines():
        table.add_row(k, v)
    kind = scn.packing.kind
    table.add_row("packing", f"{kind}: fraction {packing.fraction:.3f}, bed top {packing.height:.4g} m"
                  + (" (loose column before pouring)" if kind == "poured" else ""))
    console.print(table)
    for w in d.warnings:
        console.print(f"[yellow]warning:[/yellow] {w}", highlight=False)


@app.command()
def run(file: Path = typer.Argument(..., help="scenario TOML file"),
        output: Optional[Path] = typer.Option(None, "-o", "--output",
                                              help="results folder (default: <file stem>_output)"),
        quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress bar")) -> None:
    """Run a scenario and write results.h5, CSV, ParaView frames, figures and run.json."""
    from .geometry.packing import PackingError
    from .io.recorder import run_with_outputs
    from .scenario import ScenarioError, build_simulation

    scn = _load(file)
    out = output or Path(f"{file.stem}_output")
    t0 = time.time()
    try:
        with console.status("packing grains and building the bed"):
            setup = build_simulation(scn)
    except (ScenarioError, PackingError, ValueError) as exc:
        err.print(f"cannot build {file}: {exc}", markup=False, highlight=False)
        raise typer.Exit(EXIT_SCENARIO)
    sim = setup.simulation
    console.print(f"{file}: {setup.grains.count} grains, {sim.elements.count} elements, "
                  f"{sim.bonds.count} bonds; packing {setup.packing.kind} (fraction "
                  f"{setup.packing.fraction:.3f}); dt {sim.dt:.3g} s; built in {time.time() - t0:.1f} s",
                  highlight=False)
    duration = scn.run.duration
    with Progress(TextColumn("[bold]t = {task.fields[t]:.4f} ms"), BarColumn(),
                  TextColumn("{task.percentage:>5.1f}%"),
                  TextColumn("{task.fields[rate]:>7.0f} steps/s"),
                  TextColumn("bonds broken {task.fields[broken]}"),
                  TextColumn("grains fragmented {task.fields[grains]}"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console,
                  disable=quiet) as bar:
        task = bar.add_task("run", total=duration, t=0.0, rate=0.0, broken=0, grains=0)
        clock = {"t": time.time(), "steps": sim.step_count}

        def update(rec):
            now = time.time()
            rate = (sim.step_count - clock["steps"]) / max(now - clock["t"], 1e-9)
            clock.update(t=now, steps=sim.step_count)
            bar.update(task, completed=min(sim.time, duration), t=sim.time * 1e3, rate=rate,
                       broken=rec.series["broken_bonds"][-1],
                       grains=rec.series["broken_grains"][-1])

        result = run_with_outputs(setup, out, on_sample=update)
    steps_rate = result.steps / max(result.wall_time, 1e-9)
    console.print(f"{result.status}: t = {result.sim_time:.6g} s, {result.steps} steps in "
                  f"{result.wall_time:.1f} s ({steps_rate:.0f} steps/s, "
                  f"{steps_rate * sim.elements.count:.3g} element-steps/s); "
                  f"{int((sim.bonds.intact == 0).sum())} bonds broken; outputs in {out}/",
                  highlight=False)
    if result.status == "interrupted":
        err.print(result.message, markup=False)
        raise typer.Exit(EXIT_INTERRUPTED)
    if result.status == "failed":
        err.print(f"the run failed: {result.message}", markup=False, highlight=False)
        raise typer.Exit(EXIT_FAILED)


@app.command()
def info() -> None:
    """Versions, threads and where the kernels are cached."""
    import numba

    from .io.recorder import versions

    for k, v in versions().items():
        console.print(f"{k}: {v}", highlight=False)
    console.print(f"numba threads: {numba.get_num_threads()}; kernels cached beside their modules",
                  highlight=False)


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
