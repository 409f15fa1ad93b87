"""Where numba keeps granfrag's compiled kernels between runs.

numba's on-disk cache (``cache=True``) checks only the source file of the function it caches.  A
kernel that calls kernels of another file (``advance`` calls ``bond_pass.py``, which calls the laws
of ``physics/``) keeps its stale machine code when only the other file changes, and then runs the
old physics without a word.  granfrag therefore caches its kernels in a folder named after
a fingerprint of all its own sources, ``~/.cache/granfrag/kernels-<fingerprint>`` (or under an
absolute ``$XDG_CACHE_HOME``, :func:`granfrag.cache_files.cache_root`): any edit gives a new
folder and a clean compile.  A ``NUMBA_CACHE_DIR`` set by the user keeps the kernels where the
user wants them, in this version's folder inside it (``$NUMBA_CACHE_DIR/kernels-<fingerprint>``;
a process that inherits a granfrag folder, a worker of this one or a process of another version
it starts, takes this version's folder beside it): before, it was taken as it was, and after an
update an old caller could run without a word (and, where the state's layout changed, as with the
column-major bond records of issue 33, read the state out of bounds).  Like granfrag's own
folder, it then holds the cache of every numba function of the process and of the processes it
starts.  The folders of other versions beside the one in use are removed once unused for 30 days
or beyond the :data:`KEEP_FOLDERS` most recently used (:mod:`granfrag.cache_files`).

The step's shared loops run over a number of workers frozen into their machine code
(:func:`shared_workers`, engine/work_queue.py), which numba's cache does not check: the folder is
named after the sources and that count, so a process with more threads than :data:`MIN_WORKERS`
compiles its own kernels.

:func:`configure` must run before the first ``@njit(cache=True)`` of the package is decorated;
``granfrag/__init__.py`` calls it first.
"""
from __future__ import annotations

import functools
import hashlib
import os
import re
from pathlib import Path

from .cache_files import cache_root, mark_used, prune

PACKAGE = Path(__file__).resolve().parent
#: Sub-packages that hold compiled kernels, or constants frozen into them (editing the CLI, the
#: output code or geometry/, which only calls kernels and is imported by none, keeps the cache;
#: the one constant of this module frozen into them, the worker count, is in the folder's name).
KERNEL_PACKAGES = ("engine", "physics", "analysis")
#: Kernel folders kept, the most recently used (each an installed version of the sources, or
#: one of a worker count of its own, 4-8 MB;
#: :mod:`granfrag.cache_files`): older ones are removed when the package is imported.
KEEP_FOLDERS = 8
#: The name of a kernel folder: "kernels-" and a fingerprint of 16 hex digits.
FOLDER_NAME = re.compile(r"kernels-[0-9a-f]{16}")
#: The fewest workers of the step's shared parallel loops (engine/work_queue.py): more than the
#: thread counts granfrag usually runs on.
MIN_WORKERS = 64


@functools.cache
def shared_workers() -> int:
    """The workers of the step's shared parallel loops (engine/work_queue.py): :data:`MIN_WORKERS`,
    or the size of numba's thread pool (``NUMBA_NUM_THREADS`` when numba was imported, fixed for
    the process) where it is larger, so that each thread has a worker to take items with however
    many it is given.  Read once a process, so that the kernels and their folder agree."""
    from numba.np.ufunc.parallel import NUM_THREADS

    return max(MIN_WORKERS, int(NUM_THREADS))


def source_fingerprint(package: Path = PACKAGE, parts=KERNEL_PACKAGES) -> str:
    """SHA-1 of the paths and contents of the sources of ``parts``, sub-packages of ``package``
    (the kernel sources by default; 16 hex digits)."""
    digest = hashlib.sha1()
    files = sorted(p for sub in parts for p in (package / sub).rglob("*.py"))
    for path in files:
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def folder_name() -> str:
    """The name of the kernel folder of this exact version of the sources and of the worker
    count frozen into the kernels (:func:`shared_workers`)."""
    key = f"{source_fingerprint()} workers {shared_workers()}"
    return f"kernels-{hashlib.sha1(key.encode()).hexdigest()[:16]}"


def cache_dir() -> Path:
    """The folder for this exact version of the sources, under the user cache."""
    return kernel_dir()


def kernel_dir(numba_cache_dir: str | None = None, name: str | None = None) -> Path:
    """Where this version's kernels go: :func:`cache_dir`, or with a ``NUMBA_CACHE_DIR`` (made
    absolute, so that the processes it is handed to find the same folder) this version's folder
    inside it, or beside it when it is a kernel folder already (inherited from a granfrag
    process, of this version or another).  ``name``: :func:`folder_name`, if the caller has it
    (it hashes the sources)."""
    name = folder_name() if name is None else name
    if not numba_cache_dir:
        return cache_root() / name
    base = Path(numba_cache_dir).expanduser().absolute()
    if FOLDER_NAME.fullmatch(base.name):
        base = base.parent
    return base / name


def configure() -> None:
    """Point numba's cache at :func:`kernel_dir` (of the user's ``NUMBA_CACHE_DIR``, if set)."""
    folder = kernel_dir(os.environ.get("NUMBA_CACHE_DIR"))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # unwritable home or NUMBA_CACHE_DIR: numba falls back to its own locations
    mark_used(folder)
    prune((p for p in folder.parent.glob("kernels-*") if FOLDER_NAME.fullmatch(p.name)), folder,
          keep=KEEP_FOLDERS)
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # numba re-reads its config from the environment
    import numba

    numba.config.CACHE_DIR = str(folder)
