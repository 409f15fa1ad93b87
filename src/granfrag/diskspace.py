"""A full disk (or quota, or a read-only folder) as an ordinary stop: :class:`DiskFull`.

Every write granfrag makes goes through :func:`writing` (the atomic files of
:mod:`granfrag.atomic`, the appends to results.h5, the checkpoints), which

* checks, before it writes, that the file's file system has room for the bytes it is about to
  write (``needed``) and raises :class:`DiskFull` when it has not, so that the common case stops
  before any byte of the write, and
* turns an ``OSError`` that says the disk is full (``ENOSPC``), the quota is spent (``EDQUOT``),
  the file is too large (``EFBIG``), the file system is read-only (``EROFS``) or the folder cannot
  be written (``EACCES``, ``EPERM``: made read-only while the run went on) into :class:`DiskFull`,
  HDF5's errors too (their text carries ``errno = 28``).

The message is one plain line: the file, the space needed and the space free, in MB or GB.  The
run's driver (:func:`granfrag.io.run.drive`) stops on it as on a stop signal (status "disk full",
exit status 4); nothing already written is removed, so the last checkpoint stays and
``granfrag resume`` continues from it once space is freed.
"""
from __future__ import annotations

import errno
import os
import re
import shutil
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

#: errno values that mean "no room to write here".
NO_ROOM = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "disk quota exceeded",
           errno.EFBIG: "file too large for the file system",
           errno.EROFS: "read-only file system"}
#: errno values that mean "this folder cannot be written", counted as no room by :func:`writing`
#: only (a folder made read-only while the run went on).
NOT_WRITABLE = {errno.EACCES: "the folder is not writable (read-only, or no permission)",
                errno.EPERM: "the folder is not writable (read-only, or no permission)"}
_HDF5_ERRNO = re.compile(r"errno = (\d+)")
#: Room asked for beyond a write's own bytes: 4 kB (a file system block) and 2 % (HDF5's headers).
MARGIN, MARGIN_SHARE = 4096, 0.02


class DiskFull(OSError):
    """A write that failed, or would fail, for lack of space; ``path`` is the file, ``needed`` and
    ``free`` are bytes (None when unknown), ``reason`` says why in words."""

    def __init__(self, path, needed: int | None, free: int | None, reason: str):
        self.path, self.needed, self.free, self.reason = Path(path), needed, free, reason
        need = f"needs about {size_text(needed)}" if needed is not None else "needs more room"
        have = f", {size_text(free)} free there" if free is not None else ""
        super().__init__(errno.ENOSPC, f"disk full: cannot write {self.path} ({reason}; it "
                                       f"{need}{have})")

    def __str__(self) -> str:
        return self.args[1]

    def __reduce__(self):  # picklable, for a study's workers
        return DiskFull, (self.path, self.needed, self.free, self.reason)


def size_text(n: int | None) -> str:
    """``n`` bytes in words: "12.3 MB", "4.56 GB" (SI prefixes)."""
    if n is None:
        return "?"
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(n) >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def free_bytes(path) -> int | None:
    """Bytes an ordinary user may still write on the file system of ``path`` (or of its nearest
    existing parent); None when that cannot be asked."""
    p = Path(path)
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return int(shutil.disk_usage(p).free)
    except OSError:
        return None


def no_room_reason(exc: BaseException, write: bool = False) -> str | None:
    """Why ``exc`` says there is no room to write (:data:`NO_ROOM`; with ``write``, raised by a
    write, also :data:`NOT_WRITABLE`), or None if it does not."""
    code = getattr(exc, "errno", None)
    if code is None and isinstance(exc, (OSError, RuntimeError)):  # h5py: errno in the text
        m = _HDF5_ERRNO.search(str(exc))
        code = int(m.group(1)) if m else None
    return NO_ROOM.get(code) or (NOT_WRITABLE.get(code) if write else None)


def check_room(path, needed: int) -> None:
    """Raise :class:`DiskFull` if the file system of ``path`` has less than ``needed`` bytes
    (plus :data:`MARGIN` and :data:`MARGIN_SHARE` of it) free."""
    free = free_bytes(path)
    if free is not None and free < needed * (1 + MARGIN_SHARE) + MARGIN:
        raise DiskFull(path, needed, free, "not enough free space")


@contextmanager
def writing(path, needed: int | None = None) -> Iterator[None]:
    """Inside the block ``path`` is written; ``needed`` [bytes] is checked first (module doc)
    and a failure for lack of room comes out as :class:`DiskFull`."""
    if needed is not None:
        check_room(path, needed)
    try:
        yield
    except DiskFull:
        raise
    except (OSError, RuntimeError) as exc:
        reason = no_room_reason(exc, write=True)
        if reason is None:
            raise
        raise DiskFull(path, needed, free_bytes(path), reason) from None


def sync_file(path) -> None:
    """Flush ``path``'s written bytes to the disk (``fsync``), where the file system allows it."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if no_room_reason(exc):
            raise DiskFull(path, None, free_bytes(path), no_room_reason(exc)) from None
    finally:
        os.close(fd)
