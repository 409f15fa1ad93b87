"""Atomic figure files: a figure is drawn into a temporary file beside its target, then renamed.

``os.replace`` is atomic on one file system, so a run killed while a figure is being written leaves
either no file, the previous complete file or the new complete one, never a truncated PNG.
"""
from __future__ import annotations

import os
import secrets
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 150


def save_figure(fig, path, dpi: int = DPI) -> Path:
    """Write ``fig`` to ``path`` atomically and close it; the format follows the file's suffix.

    The figure goes into a temporary file in the same folder (so the rename cannot cross file
    systems), which replaces ``path`` only once it is complete.  On any error the temporary file is
    removed, ``path`` is left as it was, and the error propagates.
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    # a fresh name, opened by savefig itself: the file gets the usual permissions (umask), not
    # the 0600 of tempfile.mkstemp
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        fig.savefig(tmp, dpi=dpi, format=fmt)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    return path
