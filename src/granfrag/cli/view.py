"""``granfrag view``: the run in a browser (one self-contained HTML page, or a local server)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from .common import EXIT_SCENARIO, _Command, _console, app

COLOURS = ("damage", "fragment", "grain", "speed")


@app.command(cls=_Command)
def view(run_dir: Path = typer.Argument(..., metavar="RUN_DIR",
                                        help="a run's results folder (it must hold results.h5)"),
         html: Optional[Path] = typer.Option(None, "--html", metavar="FILE",
                                             help="the page (default RUN_DIR/viewer.html)"),
         every: int = typer.Option(1, "--every", metavar="K",
                                   help="show every K-th frame of the run (and always the last)"),
         color: str = typer.Option("damage", "--color", metavar="damage|fragment|grain|speed",
                                   help="the colouring the page opens with"),
         serve: bool = typer.Option(False, "--serve",
                                    help="serve the page from 127.0.0.1, reading frames on demand"),
         port: int = typer.Option(8000, "--port", help="the port of --serve (0: any free one)"),
         quiet: bool = typer.Option(False, "-q", "--quiet", help="print nothing but errors"),
         ) -> None:
    """Write the run's 3-D viewer (one HTML file that opens offline), or serve it with --serve."""
    from ..viz.viewer import read_viewer_data, write_viewer

    err, out = _console(stderr=True), _console()
    problems = []
    results = run_dir / "results.h5"
    if not results.is_file():
        problems.append(f"RUN_DIR = {str(run_dir)!r}: holds no results.h5 (a run writes it when "
                        f"its outputs include \"hdf5\")")
    if color not in COLOURS:
        problems.append(f"--color = {color!r}: must be one of {', '.join(COLOURS)}")
    if every < 1:
        problems.append(f"--every = {every}: must be a whole number >= 1")
    if not 0 <= port <= 65535:
        problems.append(f"--port = {port}: must lie in 0..65535")
    if problems:
        for p in problems:
            err.print(p, markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    try:
        data = read_viewer_data(results, every=every, colour=color)
    except (OSError, KeyError, ValueError) as exc:
        err.print(f"cannot read {results}: {exc}", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    if serve:
        _serve(data, port, out, quiet)
        return
    target = html or run_dir / "viewer.html"
    size = write_viewer(data, target)
    if not quiet:
        out.print(f"{target}: {size / 1e6:.3g} MB, {len(data.frames)} frames of "
                  f"{data.meta['elements']} elements; open it in a browser (no network needed)",
                  markup=False, soft_wrap=True)


def _serve(data, port: int, out, quiet: bool) -> None:
    from ..viz.viewer.serve import make_server

    try:
        log = None if quiet else (lambda line: out.print(line, markup=False, soft_wrap=True))
        server = make_server(data, port, log=log)
    except OSError as exc:
        _console(stderr=True).print(f"--port = {port}: cannot listen there ({exc})", markup=False)
        raise typer.Exit(EXIT_SCENARIO)
    if not quiet:
        out.print(f"http://127.0.0.1:{server.server_address[1]}/ serves the viewer of "
                  f"{data.path.parent} ({len(data.frames)} frames of {data.meta['elements']} "
                  f"elements, read on demand); Ctrl-C stops", markup=False, soft_wrap=True)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
