"""Old entries of granfrag's user caches removed, so that the caches do not grow without end.

Two caches live under :func:`cache_root` (``~/.cache/granfrag``, or ``$XDG_CACHE_HOME/granfrag``
where that is an absolute path): a folder of compiled kernels per version of the kernel sources
(:mod:`granfrag.kernel_cache`, 4-8 MB each) and a prepared bed per scenario and version of the
preparation code (``beds/``, :func:`granfrag.scenario.bed.cache_path`, up to hundreds of MB for a
large bed).  Every new version or scenario adds an entry and none was ever removed: a day of
development left 60 kernel folders and 99 MB of beds, 549 MB in all, on the project's machine
(2026-12-24).

An entry is marked as used (its modification time set to now, :func:`mark_used`) whenever granfrag
uses it; :func:`prune` then removes the entries, other than the one in use, last used more than
:data:`MAX_AGE_DAYS` ago, and those beyond the ``keep`` most recently used that were last used
more than :data:`GRACE_DAYS` ago.  Temporary files left by a write that was killed go after
:data:`GRACE_DAYS` too.  A cache only saves time: a removed entry is compiled or prepared again when
it is next needed.  Entries are removed one by one and every error is ignored (another process may
be removing the same entry, or using one this process counts as old), so pruning never stops a
run.
"""
from __future__ import annotations

import os
import shutil
import time
from pathlib import Path
from typing import Iterable, Optional

#: Entries last used longer ago than this are removed [days].
MAX_AGE_DAYS = 30.0
#: An entry used more recently than this [days] is kept even beyond ``keep``: a long run marks its
#: kernel folder only when it starts, and its numba may still write there.
GRACE_DAYS = 1.0


def cache_root() -> Path:
    """granfrag's user cache folder: ``$XDG_CACHE_HOME/granfrag`` where that variable is an
    absolute path, else ``~/.cache/granfrag``.  A relative or empty ``XDG_CACHE_HOME`` is ignored,
    as the XDG Base Directory Specification asks (it would name a different folder from every
    working directory)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
    return root / "granfrag"


def mark_used(path: Path) -> None:
    """Set the modification time of the cache entry ``path`` (a file or folder) to now."""
    try:
        os.utime(path)
    except OSError:
        pass  # an unwritable cache keeps working, unpruned


def _last_used(path: Path) -> Optional[float]:
    try:
        return path.stat().st_mtime
    except OSError:
        return None  # already gone


def prune(entries: Iterable[Path], current: Optional[Path], keep: Optional[int] = None,
          max_age_days: float = MAX_AGE_DAYS, now: Optional[float] = None) -> list[Path]:
    """Remove the cache ``entries`` (files or folders) other than ``current`` that were last used
    more than ``max_age_days`` ago, or that are not among the ``keep`` most recently used
    (``current`` counted among them; None: no limit) and were last used more than
    :data:`GRACE_DAYS` ago.  ``now``: the time to count from [s since the epoch; default now].
    Returns the entries removed."""
    now = time.time() if now is None else now
    dated = []  # (last use [s since the epoch], entry), the entry in use left out
    for entry in map(Path, entries):
        used = _last_used(entry)
        if used is not None and (current is None or entry != Path(current)):
            dated.append((used, entry))
    dated.sort(reverse=True)  # most recently used first
    others_kept = None if keep is None else max(int(keep) - 1, 0)
    removed = []
    for rank, (used, path) in enumerate(dated):
        age_days = (now - used) / 86400.0
        too_old = age_days > max_age_days
        beyond = others_kept is not None and rank >= others_kept and age_days > GRACE_DAYS
        if too_old or beyond:
            try:
                if path.is_dir():
                    shutil.rmtree(path)
                else:
                    path.unlink()
            except OSError:
                continue
            removed.append(path)
    return removed


__all__ = ["GRACE_DAYS", "MAX_AGE_DAYS", "cache_root", "mark_used", "prune"]
