"""The output folder of a run: checked before any work, cleared only when asked, never half-mixed.

:func:`check_output_dir` runs before the bed is built: the path must be a folder (or not exist yet,
below a folder that can be written), writable, and empty, or hold a previous granfrag run and be
given ``overwrite=True``.  Nothing is written or removed by the check, so a run that then fails its
checks leaves an earlier run as it was.  :func:`clear_previous_run` removes the previous run's
files once the new run is ready to start; it removes only the files granfrag writes
(:data:`RUN_FILES`, ``frames/``, ``figures/``), and a folder holding anything else is refused even
with ``overwrite``, so a mistyped ``-o ~`` can never empty a home folder.
"""
from __future__ import annotations

import fnmatch
import os
import tempfile
from pathlib import Path

#: Files of a run, by pattern relative to the output folder.
RUN_FILES = ("results.h5", "timeseries.csv", "grains.csv", "layers.csv", "fragment_sizes.csv",
             "fragment_fits.csv", "bed.pvd",
             "container.pvd", "run.json", "run.log", "checkpoint.h5", "*.tmp", ".*.tmp", "frames",
             "frames/*", "figures", "figures/*")


class OutputDirError(ValueError):
    """The output folder cannot take this run; the message names the folder and the remedy."""


def _is_run_file(rel: str) -> bool:
    return any(fnmatch.fnmatchcase(rel, pattern) for pattern in RUN_FILES)


def _contents(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def foreign_files(folder: Path) -> list[str]:
    """Entries of ``folder`` that a granfrag run does not write."""
    return [rel for rel in _contents(folder) if not _is_run_file(rel)]


def _probe(folder: Path) -> None:
    """Create and remove a file in ``folder``: the only sure test that it can be written."""
    try:
        fd, name = tempfile.mkstemp(prefix=".granfrag-probe-", dir=folder)
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise OutputDirError(f"output folder {folder}: cannot write there "
                             f"({exc.strerror or exc})") from None


def check_output_dir(path, overwrite: bool = False) -> Path:
    """Check that ``path`` can take a new run (module docstring); writes nothing.  Returns it."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputDirError(f"output folder {out}: exists and is not a folder")
    if not out.exists():
        parent = out.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise OutputDirError(f"output folder {out}: {parent} is not a folder")
        _probe(parent)
        return out
    _probe(out)
    contents = _contents(out)
    if not contents:
        return out
    foreign = foreign_files(out)
    if foreign:
        shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
        raise OutputDirError(f"output folder {out}: holds files that are not a granfrag run's "
                             f"({shown}); choose an empty or new folder")
    if not overwrite:
        raise OutputDirError(f"output folder {out}: holds a previous run ({len(contents)} files); "
                             "pass --overwrite (overwrite=True) to replace it, or choose another "
                             "folder")
    return out


def clear_previous_run(path) -> None:
    """Remove the files of a previous run from ``path`` (only those: see the module docstring)."""
    out = Path(path)
    if not out.is_dir():
        return
    foreign = foreign_files(out)
    if foreign:
        raise OutputDirError(f"output folder {out}: holds files that are not a granfrag run's "
                             f"({', '.join(foreign[:5])}); not cleared")
    for p in sorted(out.rglob("*"), key=lambda q: len(q.parts), reverse=True):
        if p.is_dir():
            p.rmdir()
        else:
            p.unlink()
