"""Old entries of the user caches are removed (granfrag/cache_files.py): entries last used more
than MAX_AGE_DAYS ago, and kernel folders beyond the KEEP_FOLDERS most recently used; never the
entry in use.  The kernel cache's pruning runs at import, so it is checked in a fresh interpreter
with its own cache folder."""
from __future__ import annotations

import os
import subprocess
import sys
import time

from granfrag import kernel_cache
from granfrag.cache_files import MAX_AGE_DAYS, mark_used, prune

DAY = 86400.0


def _entry(folder, name, age_days, now, is_dir=False):
    path = folder / name
    if is_dir:
        path.mkdir()
        (path / "index.nbi").write_bytes(b"kernel")
    else:
        path.write_bytes(b"bed")
    os.utime(path, (now - age_days * DAY, now - age_days * DAY))
    return path


def test_entries_unused_for_longer_than_the_age_go_and_the_current_one_stays(tmp_path):
    now = time.time()
    old = _entry(tmp_path, "bed-old.h5", MAX_AGE_DAYS + 1, now)
    recent = _entry(tmp_path, "bed-recent.h5", MAX_AGE_DAYS - 1, now)
    current = _entry(tmp_path, "bed-current.h5", 400, now)  # in use: kept however old
    folder = _entry(tmp_path, "bed-folder.h5", 90, now, is_dir=True)
    gone = tmp_path / "bed-gone.h5"  # listed, then removed by another process: ignored
    removed = prune([old, recent, current, folder, gone], current, now=now)
    assert sorted(removed) == sorted([old, folder])
    assert not old.exists() and not folder.exists()
    assert recent.exists() and current.exists()


def test_beyond_keep_the_least_recently_used_go(tmp_path):
    now = time.time()
    entries = [_entry(tmp_path, f"kernels-{k}", k, now, is_dir=True) for k in range(6)]
    current = entries[5]  # the oldest by date, but the one in use
    removed = prune(entries, current, keep=3, now=now)
    # the current one and the two most recently used others stay
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kernels-0", "kernels-1", "kernels-5"]
    assert sorted(removed) == sorted(entries[2:5])


def test_mark_used_sets_the_last_use_to_now(tmp_path):
    now = time.time()
    entry = _entry(tmp_path, "bed-a.h5", 100, now)
    mark_used(entry)
    assert abs(entry.stat().st_mtime - time.time()) < 60
    assert prune([entry], tmp_path / "other", now=time.time()) == []
    mark_used(tmp_path / "missing")  # nothing to mark: no error


def test_importing_granfrag_prunes_the_kernel_folders(tmp_path):
    """A fresh interpreter with its own cache: of 12 other kernel folders, those unused for 30
    days go, and of the rest the KEEP_FOLDERS - 1 most recently used stay beside its own."""
    base = tmp_path / "granfrag"
    base.mkdir()
    now = time.time()
    ages = [0.5, 1, 2, 3, 4, 5, 6, 7, 8, 9, 40, 41]  # days since last use
    for k, age in enumerate(ages):
        _entry(base, f"kernels-{k:016x}", age, now, is_dir=True)
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", "from granfrag import kernel_cache; "
                          "print(kernel_cache.cache_dir().name)"],
                         env=env, capture_output=True, text=True, check=True)
    own = out.stdout.strip()
    left = sorted(p.name for p in base.iterdir())
    keep = kernel_cache.KEEP_FOLDERS
    expected = sorted([own] + [f"kernels-{k:016x}" for k in range(keep - 1)])
    assert left == expected
    assert abs((base / own).stat().st_mtime - time.time()) < 60
