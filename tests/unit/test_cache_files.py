"""Old entries of the user caches are removed (granfrag/cache_files.py): entries last used more
than MAX_AGE_DAYS ago, and kernel folders beyond the KEEP_FOLDERS most recently used; never the
entry in use.  The kernel cache's pruning runs at import, so it is checked in a fresh interpreter
with its own cache folder."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from granfrag import kernel_cache
from granfrag.cache_files import GRACE_DAYS, MAX_AGE_DAYS, cache_root, mark_used, prune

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


def test_beyond_keep_the_least_recently_used_go_after_a_day(tmp_path):
    now = time.time()
    entries = [_entry(tmp_path, f"kernels-{k}", 2 + k, now, is_dir=True) for k in range(6)]
    fresh = _entry(tmp_path, "kernels-fresh", 0.5, now, is_dir=True)  # beyond, but used today
    current = entries[5]  # the oldest by date, but the one in use
    removed = prune(entries + [fresh], current, keep=3, now=now)
    # the current one, the two most recently used others and the one used within GRACE_DAYS
    assert GRACE_DAYS >= 1.0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kernels-0", "kernels-5",
                                                           "kernels-fresh"]
    assert sorted(removed) == sorted(entries[1:5])


def test_mark_used_sets_the_last_use_to_now(tmp_path):
    now = time.time()
    entry = _entry(tmp_path, "bed-a.h5", 100, now)
    mark_used(entry)
    assert abs(entry.stat().st_mtime - time.time()) < 60
    assert prune([entry], tmp_path / "other", now=time.time()) == []
    mark_used(tmp_path / "missing")  # nothing to mark: no error


def _import_granfrag(cache_home, numba_cache_dir=None) -> str:
    """Import granfrag in a fresh interpreter with ``XDG_CACHE_HOME = cache_home`` (and
    ``NUMBA_CACHE_DIR``, if given); returns numba's cache folder there."""
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_home))
    env.pop("NUMBA_CACHE_DIR", None)
    if numba_cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(numba_cache_dir)
    out = subprocess.run([sys.executable, "-c", "import granfrag, numba; "
                          "print(numba.config.CACHE_DIR)"],
                         env=env, capture_output=True, text=True, check=True)
    return out.stdout.strip()


def _kernel_folders(base, ages, now):
    base.mkdir(parents=True, exist_ok=True)
    for k, age in enumerate(ages):
        _entry(base, f"kernels-{k:016x}", age, now, is_dir=True)


def test_importing_granfrag_removes_kernel_folders_unused_for_30_days(tmp_path):
    """Fewer folders than KEEP_FOLDERS: only the age rule applies, and the process's own folder,
    last used 100 days ago, is kept and marked used now."""
    base, now = tmp_path / "granfrag", time.time()
    _kernel_folders(base, [2, 3, 29, MAX_AGE_DAYS + 1, 90], now)
    own = base / kernel_cache.cache_dir().name  # the same sources: the same folder
    own.mkdir()
    os.utime(own, (now - 100 * DAY, now - 100 * DAY))
    assert _import_granfrag(tmp_path) == str(own)
    assert sorted(p.name for p in base.iterdir()) == sorted(
        [own.name] + [f"kernels-{k:016x}" for k in range(3)])
    assert abs(own.stat().st_mtime - time.time()) < 60


def test_importing_granfrag_keeps_the_most_recently_used_kernel_folders(tmp_path):
    """Of 12 other folders (none used within GRACE_DAYS), those unused for 30 days go, and of
    the rest the KEEP_FOLDERS - 1 most recently used stay beside the process's own."""
    base, now = tmp_path / "granfrag", time.time()
    _kernel_folders(base, [1.5, 2, 3, 4, 5, 6, 7, 8, 9, 10, 40, 41], now)
    own = Path(_import_granfrag(tmp_path)).name
    keep = kernel_cache.KEEP_FOLDERS
    assert sorted(p.name for p in base.iterdir()) == sorted(
        [own] + [f"kernels-{k:016x}" for k in range(keep - 1)])


def test_a_numba_cache_dir_of_the_user_holds_a_folder_for_this_version(tmp_path):
    """With NUMBA_CACHE_DIR set, the kernels go to this version's folder inside it (so that an
    update never runs an old kernel), the user cache's folders are left alone, a process that
    inherits the folder (a worker) keeps it, and of granfrag's folders inside it the stale ones
    go as they do in the user cache; the user's other files there stay."""
    base, now = tmp_path / "granfrag", time.time()
    _kernel_folders(base, [1.5, 2, 3, 4, 5, 6, 7, 8, 9, 10, 40, 41], now)
    user = tmp_path / "numba"
    _kernel_folders(user, [2, MAX_AGE_DAYS + 1], now)
    (user / "their_module-12.py312.nbi").write_text("")
    _entry(user, "kernels-theirs", 90, now, is_dir=True)  # not a granfrag folder: not pruned
    own = user / kernel_cache.folder_name()
    assert _import_granfrag(tmp_path, user) == str(own)
    assert len(list(base.iterdir())) == 12
    assert sorted(p.name for p in user.iterdir()) == sorted(
        [own.name, "kernels-0000000000000000", "kernels-theirs", "their_module-12.py312.nbi"])
    assert _import_granfrag(tmp_path, own) == str(own)  # inherited: not nested
    other = user / "kernels-0000000000000000"  # inherited from another version: beside it
    assert kernel_cache.kernel_dir(str(own)) == own == kernel_cache.kernel_dir(str(other))
    assert kernel_cache.kernel_dir(str(user) + os.sep) == own
    assert kernel_cache.kernel_dir(None) == kernel_cache.cache_dir()


def test_a_relative_numba_cache_dir_is_made_absolute(tmp_path, monkeypatch):
    """A relative NUMBA_CACHE_DIR is taken from the working directory once, so that the
    processes it is handed to, started elsewhere, find the same folder."""
    monkeypatch.chdir(tmp_path)
    assert kernel_cache.kernel_dir("cache") == tmp_path / "cache" / kernel_cache.folder_name()


def test_cache_root_takes_an_absolute_xdg_cache_home_only(tmp_path, monkeypatch):
    """$XDG_CACHE_HOME/granfrag when the variable is an absolute path; a relative or empty one is
    ignored (XDG Base Directory Specification), so the caches do not move with the working
    directory: both the kernel folder and the bed cache then lie under ~/.cache/granfrag."""
    import tomllib

    from granfrag.scenario import parse_scenario
    from granfrag.scenario.bed import cache_path
    from scenarios import prepared_bed

    scn = parse_scenario(tomllib.loads(prepared_bed(count=1)))
    home = tmp_path / "home"
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "granfrag"
    assert cache_path(scn).parent == tmp_path / "xdg" / "granfrag" / "beds"
    for value in ("relative/cache", ""):
        monkeypatch.setenv("XDG_CACHE_HOME", value)
        assert cache_root() == home / ".cache" / "granfrag"
        assert kernel_cache.cache_dir().parent == home / ".cache" / "granfrag"
        assert cache_path(scn).parent == home / ".cache" / "granfrag" / "beds"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_root() == home / ".cache" / "granfrag"
