"""The ``granfrag`` command: ``run``, ``resume``, ``validate``, ``sweep``, ``view`` and ``info``.

Errors in a scenario, or an output folder that cannot take the run, print one clean line per
problem (plain text, no traceback) and exit with status 2 before any work; a run stopped by Ctrl-C
(SIGINT) exits with 130, one stopped by SIGTERM with 143, both after a checkpoint and after
finishing the outputs written so far; one that went unstable exits with 3; one stopped by a full
disk (or quota, or a read-only file system) with 4, the last checkpoint kept.  Long phases report
their progress (:mod:`granfrag.io.progress`): a bar on a terminal, plain log lines otherwise;
``-q`` silences both.  The process ends as soon as its outputs are flushed (:func:`main`).
"""
from __future__ import annotations

import os
import sys

from . import bed, info, lab, run, study, view  # noqa: F401  (each registers its commands on app)
from ..diskspace import DiskFull
from .common import (EXIT_DISK_FULL, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_SCENARIO,  # noqa: F401
                     EXIT_STATUS, EXIT_TERMINATED, app)
from .info import threading_layer  # noqa: F401
from .run import predicted_stops  # noqa: F401


def main() -> None:  # pragma: no cover
    """The console entry point: run the command, flush every output, then end the process at
    once (``os._exit``): numba's thread pool, the progress thread and the interpreter's shutdown
    would otherwise keep a finished run alive for seconds."""
    code = 0
    try:
        app()
    except SystemExit as exc:
        if exc.code is None:
            code = 0
        elif isinstance(exc.code, int):
            code = exc.code
        else:
            print(exc.code, file=sys.stderr)
            code = 1
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
    except DiskFull as exc:  # one escaped the command's own handling: still one plain line
        print(f"granfrag: {exc}", file=sys.stderr)
        code = EXIT_DISK_FULL
    except BaseException:
        import traceback

        traceback.print_exc()
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)

