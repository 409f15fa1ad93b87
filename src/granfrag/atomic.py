"""Atomic files: everything granfrag writes goes to a temporary file beside its target, which is
renamed over the target only once it is complete.

``os.replace`` is atomic on one file system, so a process killed at any moment leaves either no
file, the previous complete one or the new complete one, never a truncated file.  The temporary
name is ``.<name>.<pid>.<8 hex digits>.tmp`` in the target's folder (the rename never crosses file
systems; two processes never share a temporary file; ``granfrag run --overwrite`` clears
leftovers by the pattern ``.*.tmp``).  ``durable=True`` also flushes the file and the rename to
the disk (``fsync``), for files a later run relies on: checkpoints, prepared beds, study tables.

This is the one place that writes files atomically; figures use it through
:func:`granfrag.viz.save.save_figure`.  A write that fails for lack of room (a full disk, a spent
quota, a read-only file system) raises :class:`granfrag.diskspace.DiskFull` naming the target,
with the temporary file removed and the target as it was; ``needed`` [bytes], where the caller
knows it, is checked against the free space before anything is written.
"""
from __future__ import annotations

import json
import os
import secrets
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .diskspace import writing


def temporary_name(path: Path) -> Path:
    """A fresh temporary path beside ``path`` (module doc)."""
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _sync_folder(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def replacing(path, durable: bool = False, needed: int | None = None) -> Iterator[Path]:
    """A temporary path to write in full; on leaving the block without an error it replaces
    ``path``, on any error (a stop signal included) it is removed and ``path`` is left as it was.
    ``needed`` is the size the file will have [bytes], if known (module doc).

    The temporary file is created by the caller (so it gets the usual permissions), which may
    also leave it unwritten: then nothing is replaced."""
    path = Path(path)
    tmp = temporary_name(path)
    try:
        with writing(path, needed):
            yield tmp
            if durable and tmp.exists():
                with open(tmp, "rb+") as fh:
                    os.fsync(fh.fileno())
            if tmp.exists():
                os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    if durable:
        _sync_folder(path.parent)


def write_text(path, text: str, durable: bool = False) -> Path:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically; returns the path."""
    path = Path(path)
    with replacing(path, durable, needed=len(text)) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            fh.write(text)
    return path


def write_json(path, data, durable: bool = False) -> Path:
    """Write ``data`` as indented JSON (values JSON cannot hold go through ``str``, numpy floats
    through ``float``) to ``path`` atomically."""
    return write_text(path, json.dumps(data, indent=2, default=_plain) + "\n", durable)


def _plain(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)
