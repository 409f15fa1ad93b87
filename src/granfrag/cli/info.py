"""``granfrag info``: versions, threads and the kernel cache."""
from __future__ import annotations

from .common import _Command, _console, app

@app.command(cls=_Command)
def info() -> None:
    """Versions, threads, numba's threading layer and where the kernels are cached."""
    import os

    import numba

    from .. import threads
    from ..io.reporters import versions
    from ..kernel_cache import folder_name, kernel_dir

    out = _console()
    for k, v in versions().items():
        out.print(f"{k}: {v}", highlight=False)
    folder = numba.config.CACHE_DIR or os.environ.get("NUMBA_CACHE_DIR") or "numba's default"
    name = folder_name()  # (hashes the kernel sources: once)
    own = kernel_dir(None, name=name)  # granfrag's own folder, without NUMBA_CACHE_DIR
    if str(folder) == str(own):
        note = ""
    elif str(folder) == str(kernel_dir(os.environ.get("NUMBA_CACHE_DIR"), name=name)):
        note = f" (this version's folder in NUMBA_CACHE_DIR; without it: {own})"
    else:
        note = f" (granfrag's own, {own}, could not be made)"
    out.print(f"kernel cache: {folder}{note}", highlight=False)
    configured = numba.config.THREADING_LAYER
    t = threads.describe()
    out.print(f"numba threads: {numba.get_num_threads()} (of {numba.config.NUMBA_NUM_THREADS}); "
              f"threading layer: {threading_layer()} (configured: {configured!r}) by "
              f"{t['chosen_by']}, override with {threads.ENV}=omp|tbb|workqueue; "
              f"OMP_WAIT_POLICY={t['omp_wait_policy']}, GOMP_SPINCOUNT={t['gomp_spincount']}",
              highlight=False)
    if t["wait_advice"]:
        out.print(f"note: {t['wait_advice']}", highlight=False)


def threading_layer() -> str:
    """The threading layer numba uses for parallel kernels ("tbb", "omp" or "workqueue").

    numba picks it when the first parallel kernel runs, so this first runs the engine's (parallel)
    neighbour search on two elements."""
    import numba
    import numpy as np

    from ..engine.neighbours import bond_partners, build_pair_list

    none = np.zeros(0, dtype=np.int64)
    build_pair_list(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), np.full(2, 0.6), 0.1,
                    bond_partners(2, none, none))
    return numba.threading_layer()


