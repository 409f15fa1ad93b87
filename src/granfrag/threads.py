"""The threading layer numba runs granfrag's parallel kernels on, chosen before the first one runs.

numba picks its layer the first time a parallel region launches, in the order TBB, OpenMP,
workqueue, from whatever the machine happens to have.  Where Intel TBB is installed (Debian's
libtbb12, the ``tbb`` wheel, conda beside numba) it therefore switches to TBB without a word, and
granfrag's many short parallel regions (several per time step) then run many times slower, worst
of all on a busy machine (benchmarks/bench_threading.py, benchmarks/README.md).  granfrag instead
asks for the layer it was measured fastest on:

1. ``GRANFRAG_THREADING_LAYER`` (``omp``, ``tbb`` or ``workqueue``), when set;
2. else ``NUMBA_THREADING_LAYER``, when the user set it;
3. else the first available of :data:`PREFERENCE`: OpenMP, then TBB, then workqueue (which
   cannot run a region in the calling thread, so a small system pays a hand-off to a worker
   thread at every stage: 11 times slower on the 30-sphere settle).

For OpenMP it also sets ``OMP_WAIT_POLICY=passive`` unless the user set it: an idle worker
thread ends by sleeping instead of spinning on, so a machine shared with other jobs is not burnt
on busy-waiting (docs/speed.md, "Threads on a busy machine").  With it, unless the user set either,
``GOMP_SPINCOUNT=300000``: a worker spins about 10 ms (32 ns a spin on the 2-core test VM) before
it sleeps, so it catches the next parallel region of a running simulation.  A sleeping worker is
woken at the cost of the host's wake-up latency, which varies from host to host and hour to hour:
on the test VM of 2026-12-20 a 3000-spin wait (0.1 ms) left two threads no faster than one
(docs/speed.md, "Threads on a busy machine": 5.9e6 against 1.13e7 element-steps per second
on the paper's bed).  On a busy machine the governor (engine/governor.py) moves a run to one
thread, whose regions wake nobody, so the long spin costs a busy run nothing measurable.
:func:`configure` must run before numba launches its threads; ``granfrag/__init__.py`` calls it.
"""
from __future__ import annotations

import os

ENV = "GRANFRAG_THREADING_LAYER"
#: Layers numba knows by name.
LAYERS = ("omp", "tbb", "workqueue")
#: granfrag's choice, best first (measured in benchmarks/bench_threading.py).
PREFERENCE = ("omp", "tbb", "workqueue")
#: OpenMP settings granfrag gives when the user has set neither: sleep after about 10 ms of
#: spinning (the count libgomp itself spins when no wait policy is set).
OMP_DEFAULTS = {"OMP_WAIT_POLICY": "passive", "GOMP_SPINCOUNT": "300000"}

_choice: dict = {}


class ThreadingLayerError(ValueError):
    """A threading layer was asked for that is unknown or cannot be loaded here."""


def _load_omp() -> None:
    from numba.np.ufunc import omppool  # noqa: F401


def _load_tbb() -> None:
    from numba.np.ufunc import tbbpool  # noqa: F401


def _load_workqueue() -> None:
    from numba.np.ufunc import workqueue  # noqa: F401


#: Each layer's pool module: importing it loads the layer's library (each import written out).
_LOADERS = {"omp": _load_omp, "tbb": _load_tbb, "workqueue": _load_workqueue}


def available(layer: str) -> bool:
    """True if numba can load ``layer`` on this machine (importing its pool loads the library)."""
    try:
        _LOADERS[layer]()
    except ImportError:
        return False
    return True


def _launched() -> str | None:
    """The layer numba already runs on, or None while no parallel region has launched."""
    from numba.np.ufunc import parallel

    return parallel._threading_layer if parallel._is_initialized else None


def choose() -> tuple[str, str]:
    """(layer, where the choice came from) under the rules of the module docstring."""
    for var in (ENV, "NUMBA_THREADING_LAYER"):
        value = os.environ.get(var, "").strip().lower()
        if not value or (var == "NUMBA_THREADING_LAYER" and value == "default"):
            continue
        if value not in LAYERS:
            raise ThreadingLayerError(f"{var} = {value!r}: must be one of {', '.join(LAYERS)}")
        if not available(value):
            raise ThreadingLayerError(f"{var} = {value!r}: numba cannot load this threading layer "
                                      "here (its library is missing)")
        return value, var
    for layer in PREFERENCE:
        if available(layer):
            return layer, "granfrag default"
    return "workqueue", "granfrag default"


def configure() -> None:
    """Set numba's threading layer (and the OpenMP defaults) before its threads launch.

    Does nothing to a numba that has already launched its threads (a parallel kernel ran before
    granfrag was imported): :func:`describe` then reports the layer actually in use."""
    if _launched() is not None:
        _choice.update(layer=_launched(), source="already running when granfrag was imported")
        return
    if not any(key in os.environ for key in OMP_DEFAULTS):  # a user's own setting is kept whole
        os.environ.update(OMP_DEFAULTS)  # read by libgomp when it loads, so before available()
    layer, source = choose()
    import numba

    os.environ["NUMBA_THREADING_LAYER"] = layer  # numba may re-read its config from here
    numba.config.THREADING_LAYER = layer
    _choice.update(layer=layer, source=source)


def wait_advice(environ=None) -> str | None:
    """A note for ``granfrag info`` and run.json when ``OMP_WAIT_POLICY=active`` is set without
    ``GOMP_SPINCOUNT`` (``environ``: the process environment by default), else None.  Workers
    that spin without end ran the step's shared loops (engine/work_queue.py) 0.64-0.70 times as
    fast on the paper's bed on 2 threads with an older code in the same process, and as fast as
    the default wait with the code alone in its process; a 300,000-spin count beside it ran 1.25
    times the even split (docs/speed.md, "Work shared at run time")."""
    env = os.environ if environ is None else environ
    if env.get("OMP_WAIT_POLICY", "").strip().lower() == "active" and "GOMP_SPINCOUNT" not in env:
        return ("OMP_WAIT_POLICY=active without GOMP_SPINCOUNT: workers that spin without end "
                "once ran the step 0.64-0.70 times as fast on 2 threads (as fast as granfrag's "
                "default in other runs); GOMP_SPINCOUNT=300000 beside it is the measured choice "
                "(docs/speed.md, \"Work shared at run time\")")
    return None


def describe() -> dict:
    """The layer chosen, where the choice came from, the one in use (None before the first
    parallel kernel ran), the thread count, the OpenMP wait policy and spin count, and
    :func:`wait_advice` (None where there is none): for ``granfrag info`` and run.json."""
    import numba

    return {"threading_layer": _choice.get("layer"), "chosen_by": _choice.get("source"),
            "in_use": _launched(), "threads": numba.get_num_threads(),
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
            "gomp_spincount": os.environ.get("GOMP_SPINCOUNT"), "wait_advice": wait_advice()}
