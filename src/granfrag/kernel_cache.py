"""Where numba keeps granfrag's compiled kernels between runs.

numba's on-disk cache (``cache=True``) checks only the source file of the function it caches.  A
kernel that calls kernels of another file (``advance`` calls ``bond_pass.py``, which calls the laws of
``physics/``) keeps its stale machine code when only the other file changes, and then
runs the old physics without a word.  granfrag therefore caches its kernels in a folder named after
a fingerprint of all its own sources, ``~/.cache/granfrag/kernels-<fingerprint>`` (or under an
absolute ``$XDG_CACHE_HOME``, :func:`granfrag.cache_files.cache_root`): any edit gives a new
folder and a clean compile.  A ``NUMBA_CACHE_DIR`` set by the user is respected as it is, with
numba's hazard: after an update it must be emptied, or an old caller may run (and, where the
state's layout changed, as with the column-major bond records of issue 33, read it out of
bounds).  The
folders of other versions are removed once unused for 30 days or beyond the :data:`KEEP_FOLDERS`
most recently used (:mod:`granfrag.cache_files`).

:func:`configure` must run before the first ``@njit(cache=True)`` of the package is decorated;
``granfrag/__init__.py`` calls it first.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

from .cache_files import cache_root, mark_used, prune

PACKAGE = Path(__file__).resolve().parent
#: Sub-packages that hold compiled kernels, or constants frozen into them (editing the CLI, the
#: output code or geometry/, which only calls kernels and is imported by none, keeps the cache).
KERNEL_PACKAGES = ("engine", "physics", "analysis")
#: Kernel folders kept, the most recently used (each an installed version of the sources, 4-8 MB;
#: :mod:`granfrag.cache_files`): older ones are removed when the package is imported.
KEEP_FOLDERS = 8


def source_fingerprint(package: Path = PACKAGE, parts=KERNEL_PACKAGES) -> str:
    """SHA-1 of the paths and contents of the sources of ``parts``, sub-packages of ``package``
    (the kernel sources by default; 16 hex digits)."""
    digest = hashlib.sha1()
    files = sorted(p for sub in parts for p in (package / sub).rglob("*.py"))
    for path in files:
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """The folder for this exact version of the sources."""
    return cache_root() / f"kernels-{source_fingerprint()}"


def configure() -> None:
    """Point numba's cache at :func:`cache_dir` unless ``NUMBA_CACHE_DIR`` is already set."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # unwritable home: numba falls back to its own locations
    mark_used(folder)
    prune(folder.parent.glob("kernels-*"), folder, keep=KEEP_FOLDERS)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba re-reads its config from the environment
    import numba

    numba.config.CACHE_DIR = str(folder)
