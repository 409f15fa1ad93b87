"""The warm-up compiles every kernel the step calls, with the argument types the step passes.

numba finds a kernel in its on-disk cache by the exact argument types only: a warm-up part that
compiled a kernel for other types (``bond_pass.lane_item`` is compiled from a signature, the tiny
system having no lane item to call it on) would leave the step to compile it again, after the
phase "compiling the kernels" (granfrag/warmup.py).  Here, in an empty kernel cache,
``ensure_kernels`` runs its parts in its two worker processes; then a fresh process builds the
warm-up system, evaluates its forces, steps it, runs the outputs' kernels (largest overlap,
energies, fragments) and draws a snapshot (the figures' raster), and numba reports no granfrag
kernel compiled (its ``numba:compile`` event
fires on a compile, not on a load from the cache)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[2] / "src")

AFTER = """
import json
import sys

import numpy as np
from numba.core import event

compiled = []


class Listener(event.Listener):
    def on_start(self, ev):
        pass

    def on_end(self, ev):
        func = ev.data["dispatcher"].py_func
        if func.__module__.startswith("granfrag"):
            compiled.append(f"{func.__module__}.{func.__qualname__}")


event.register("numba:compile", Listener())
from granfrag import warmup
from granfrag.analysis.fragments import analyse_fragments
from granfrag.viz.snapshots import plot_snapshot

cached = warmup.kernels_cached()
sim = warmup.warmup_system(first_forces=True)
sim.step(3)
sim.largest_overlap()
sim.energies()
analyse_fragments(sim)
x = sim.elements.x
plot_snapshot(x, sim.elements.radius, np.linspace(0.0, 1.0, len(x)), 0.0, 5e-3, 12.5e-3,
              12.5e-3, sys.argv[1])
print(json.dumps({"cached": cached, "compiled": compiled}))
"""


def _env(tmp_path: Path) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path), PYTHONPATH=SRC)
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("GRANFRAG_WARMUP", None)
    return env


def test_a_step_after_the_warm_up_compiles_nothing(tmp_path):
    env = _env(tmp_path)
    warm = subprocess.run([sys.executable, "-c", "from granfrag.warmup import ensure_kernels; "
                           "print(ensure_kernels())"], env=env, capture_output=True, text=True,
                          timeout=900)
    assert warm.returncode == 0, warm.stderr[-3000:]
    assert float(warm.stdout.split()[-1]) > 0  # it compiled (the cache was empty)
    snapshot = tmp_path / "snapshot.png"
    after = subprocess.run([sys.executable, "-c", AFTER, str(snapshot)], env=env,
                           capture_output=True, text=True, timeout=600)
    assert after.returncode == 0, after.stderr[-3000:]
    result = json.loads(after.stdout.strip().splitlines()[-1])
    assert result["cached"] is True
    assert result["compiled"] == []
    assert snapshot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the figures' raster ran


def test_the_bond_pass_stand_ins_have_the_step_s_types():
    """The bond pass's parts are compiled from zero-size stand-ins (``warmup.pass_arguments``),
    so that they need not wait for the builder's kernels: their numba types must be those of a
    built system's arguments, tuple by tuple and array by array."""
    from numba import typeof

    from granfrag.warmup import pass_arguments, warmup_system

    sim = warmup_system()
    built = (sim.elements.kernel_args(), sim.bonds.kernel_args(), sim.clusters.kernel_args(),
             sim._contact_args(), sim._pair_args())
    for stand_in, real in zip(pass_arguments(), built, strict=True):
        assert [str(typeof(a)) for a in stand_in] == [str(typeof(a)) for a in real]
        # a row at most, and the bonds' (3, b) transposed records (state.Bonds.kernel_args)
        # with no column
        shapes = [getattr(a, "shape", (0,)) for a in stand_in]
        assert all(s == (3, 0) or s[0] <= 1 for s in shapes)
    bond_records = [pass_arguments()[1][k].shape for k in (6, 12)]  # shear.T, force.T
    assert bond_records == [(3, 0), (3, 0)]
