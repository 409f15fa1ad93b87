"""``granfrag lab``: standard tests on the scenario's material (:mod:`granfrag.lab`), and
``granfrag calibrate``: the bond parameters that give a material's measured properties."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import EXIT_SCENARIO, _Command, _console, _load, app


@app.command(cls=_Command)
def lab(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
        test: str = typer.Argument(..., metavar="TEST", help="crush, compression or tension"),
        samples: Optional[int] = typer.Option(None, "--samples", metavar="N",
                                              help="samples per speed (default: crush 30, "
                                                   "compression and tension 3)"),
        speed: list[float] = typer.Option([0.05, 0.1], "--speed", metavar="M/S",
                                          help="platen speed (repeat: two or more check that the "
                                               "test is quasi-static)"),
        platen_friction: float = typer.Option(0.3, "--platen-friction", metavar="MU",
                                              help="Coulomb friction of the platens"),
        across: int = typer.Option(12, "--across", metavar="N",
                                   help="elements across a compression or tension specimen"),
        output: Optional[Path] = typer.Option(None, "-o", "--output", metavar="DIR",
                                              help="folder for lab.json, lab.csv, lab.md and "
                                                   "figures (default: <file stem>_lab_<test>)"),
        workers: Optional[int] = typer.Option(None, "--workers", min=0,
                                              help="local Dask worker processes (0: run the "
                                                   "samples in this process)"),
        scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                help="address of a running Dask scheduler"),
        time_step: float = typer.Option(1.0, "--time-step", metavar="FRACTION",
                                        help="time step as a fraction of the largest stable one "
                                             "(below 1 checks convergence in the step)"),
        quiet: bool = typer.Option(False, "-q", "--quiet", help="no progress")) -> None:
    """Test the scenario's own grain material: crush single grains between platens, or compress a
    bonded cylinder, or split a bonded disc (Brazilian test); statistics over the samples, the
    Weibull fit and the quasi-static check (docs/physics.md section 9)."""
    from ..lab.report import write_lab
    from ..lab.run import LabSettings, run_lab

    console, err = _console(), _console(stderr=True)
    try:
        settings = LabSettings(test, samples, tuple(speed), platen_friction, across,
                               workers, scheduler, time_step=time_step)
    except ValueError as exc:
        err.print(f"granfrag lab: {exc}", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    scn = _load(file)
    out = output or Path(f"{file.stem}_lab_{test}")
    n = settings.samples * len(settings.speeds)
    console.print(f"{file}: {test}, {settings.samples} samples x {len(settings.speeds)} speeds",
                  markup=False)

    def progress(done, total):
        if not quiet:
            console.print(f"  sample {done}/{total}", markup=False)

    result = run_lab(scn, settings, progress=progress)
    write_lab(result, out, scn.title)
    main = result["main"]
    for v, stats in result["by_speed"].items():
        if main in stats:
            s = stats[main]
            console.print(f"{v} m/s: {main} mean {s['mean']:.4g}, sd {s['sd']:.3g} over "
                          f"{stats['samples']} samples", markup=False)
    q = result["quasi_static"]
    if q.get("agree") is False:
        err.print(f"the speeds differ by {q['spread']:.1%} (more than {q['tolerance']:.0%}): "
                  "too fast for a quasi-static test", markup=False)
    console.print(f"{n} samples in {result['wall_time_s']:.1f} s; outputs in {out}/", markup=False)


@app.command(cls=_Command)
def calibrate(file: Path = typer.Argument(..., metavar="FILE", help="scenario TOML file"),
              targets_file: Path = typer.Argument(..., metavar="TARGETS",
                                                  help="targets TOML file (docs/cli.md)"),
              output: Path = typer.Option(..., "-o", "--output", metavar="CALIBRATED",
                                          help="the calibrated scenario file to write (and "
                                               "calibration.md beside it)"),
              workers: Optional[int] = typer.Option(None, "--workers", min=0,
                                                    help="local Dask worker processes for the "
                                                         "samples (0: in this process)"),
              scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                      help="address of a running Dask "
                                                           "scheduler")) -> None:
    """Find the element modulus, shear ratio, bond strengths (and strength disorder) that give
    the targets' grain crushing strength, specimen E, nu, UCS and tensile strength
    (docs/physics.md section 9); targets that cannot be met together exit with status 2."""
    from ..atomic import write_text
    from ..lab.calibrate import calibrate as run_calibration
    from ..lab.report import calibrated_toml, calibration_markdown
    from ..lab.targets import TargetsError, load_targets

    console, err = _console(), _console(stderr=True)
    scn = _load(file)
    try:
        targets = load_targets(targets_file)
        console.print(f"{file}: calibrating to {targets_file}", markup=False)
        cal = run_calibration(scn, targets, workers, scheduler)
    except TargetsError as exc:
        err.print(str(exc), markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    write_text(output, calibrated_toml(cal, file, targets_file))
    md = output.with_name("calibration.md")
    write_text(md, calibration_markdown(cal, file, targets_file))
    for name, a in cal.achieved.items():
        console.print(f"{name}: asked {a['target']:.4g}, achieved {a['achieved']:.4g}"
                      f"{'' if a['met'] else '  (NOT met)'}", markup=False)
    console.print(f"{cal.evaluations} evaluations; {output} and {md}", markup=False)
    if not cal.met:
        raise typer.Exit(1)
