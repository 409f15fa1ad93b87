"""Atomic text files: written to a temporary file beside the target, then renamed over it.

``os.replace`` is atomic on one file system, so a process killed at any moment leaves either no
file, the previous complete one or the new complete one.  (Figures: :func:`granfrag.viz.save.save_figure`.)
"""
from __future__ import annotations

import os
from pathlib import Path


def write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; on any error the temporary
    file is removed and ``path`` is left as it was."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
