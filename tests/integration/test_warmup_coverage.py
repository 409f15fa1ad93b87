"""The warm-up compiles every kernel the step calls, with the argument types the step passes.

numba finds a kernel in its on-disk cache by the exact argument types only: a warm-up part that
compiled a kernel for other types (``bond_pass.lane_item`` is compiled from a signature, the tiny
system having no lane item to call it on) would leave the step to compile it again, after the
phase "compiling the kernels" (granfrag/warmup.py).  And a part that calls a kernel of a part
it does not wait for compiles that kernel again whenever it starts first (the step's part, not
waiting for the small kernels, compiled them a second time: about 6 s of a cold compile).

So each part runs in a process of its own, scheduled by the warm-up's own scheduler two at a
time, with a kernel cache that holds the kernels of the parts it waits for and nothing else, as
it may find the cache at the worst: no kernel may be compiled by two parts, but for the laws of
``physics/`` (functions of scalars, a fraction of a second each, which every process that links
them compiles for itself), and those with the same argument types in every part (two workers
then write the same cache entry).  Then, after a cold ``ensure_kernels`` in an empty cache, a
fresh process builds the warm-up system, evaluates its forces, steps it, runs the outputs'
kernels (largest overlap, energies, fragments) and draws a snapshot (the figures' raster), and
numba reports no granfrag kernel compiled (its ``numba:compile`` event fires on a compile, not
on a load from the cache)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[2] / "src")

LISTENER = """
import json

from numba.core import event, types

compiled = []
laws = []


class Listener(event.Listener):
    def on_start(self, ev):
        pass

    def on_end(self, ev):
        func = ev.data["dispatcher"].py_func
        if func.__module__.startswith("granfrag"):
            name = f"{func.__module__}.{func.__qualname__}"
            args = ev.data["args"]
            compiled.append(name)
            if name.startswith("granfrag.physics.") and all(
                    isinstance(a, (types.Number, types.Boolean)) for a in args):
                laws.append([name, str(args)])


event.register("numba:compile", Listener())
"""

PART = LISTENER + """
import sys

from granfrag import warmup

warmup._compile_part(sys.argv[1])
print(json.dumps({"compiled": compiled, "laws": laws}))
"""

AFTER = LISTENER + """
import sys

import numpy as np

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


def _kernel_folder(cache_home: Path) -> Path:
    folders = list((cache_home / "granfrag").glob("kernels-*"))
    assert len(folders) == 1, folders
    return folders[0]


def _waits_for(name: str, parts: dict) -> set:
    """The parts that part ``name`` waits for, directly or through others."""
    found, todo = set(), list(parts[name][1])
    while todo:
        dep = todo.pop()
        if dep not in found:
            found.add(dep)
            todo.extend(parts[dep][1])
    return found


class _IsolatedParts:
    """A stand-in for the warm-up's process pool (``warmup._schedule``): each part in a process
    of its own, in a kernel cache of its own that holds the kernels of the parts it waits for."""

    def __init__(self, root: Path, parts: dict, executor: ThreadPoolExecutor):
        self.root, self.parts, self.executor = root, parts, executor
        self.folder, self.result = {}, {}

    def _run(self, name: str) -> tuple[str, float]:
        from granfrag.kernel_cache import cache_dir

        home = self.root / name.replace(" ", "_")
        # (the scheduler starts a part once those it waits for are done)
        for dep in _waits_for(name, self.parts):  # into the folder the part's process will use
            shutil.copytree(self.folder[dep], home / "granfrag" / cache_dir().name,
                            dirs_exist_ok=True)
        run = subprocess.run([sys.executable, "-c", PART, name], env=_env(home),
                             capture_output=True, text=True, timeout=900)
        assert run.returncode == 0, run.stderr[-3000:]
        self.result[name] = json.loads(run.stdout.strip().splitlines()[-1])
        self.folder[name] = _kernel_folder(home)
        return name, 0.0

    def apply_async(self, func, args):
        return _Pending(self.executor.submit(self._run, args[0]))


class _Pending:
    """A submitted part, as ``warmup._schedule`` polls a pool's result: ``ready()``, ``get()``."""

    def __init__(self, future):
        self.future = future

    def ready(self) -> bool:
        return self.future.done()

    def get(self):
        return self.future.result()


def test_each_kernel_is_compiled_by_one_part_and_a_step_after_a_cold_warm_up_compiles_nothing(
        tmp_path):
    from granfrag.warmup import _PARTS, _schedule

    with ThreadPoolExecutor(2) as executor:
        isolated = _IsolatedParts(tmp_path / "parts", _PARTS, executor)
        _schedule(isolated, 2, lambda name, cpu: None)
    assert set(isolated.result) == set(_PARTS)
    owners, law_types = {}, {}
    for name, result in isolated.result.items():
        assert result["compiled"], f"part {name!r} compiled nothing"
        for kernel in result["compiled"]:
            owners.setdefault(kernel, []).append(name)
        for kernel, args in result["laws"]:
            law_types.setdefault(kernel, set()).add(args)
    twice = {k: v for k, v in owners.items() if len(v) > 1 and k not in law_types}
    assert twice == {}, "\n".join(f"{k}: {v}" for k, v in sorted(twice.items()))
    retyped = {k: sorted(v) for k, v in law_types.items() if len(v) > 1}
    assert retyped == {}, retyped
    assert law_types, "no law of physics/ compiled on its own"

    env = _env(tmp_path / "cold")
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
