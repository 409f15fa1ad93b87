"""A laboratory test of a scenario's material: N samples at one or more platen speeds, run on Dask
as studies are (:mod:`granfrag.studies.cluster`; ``workers=0`` runs them in this process), their
statistics, and the quasi-static check (the results at two speeds agree within 5 %, otherwise the
speed is too fast for a quasi-static test).  :func:`run_lab` returns the result as plain data;
:func:`granfrag.lab.report.write_lab` writes it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..protocols.loop import time_step_problem
from .statistics import fit_weibull, speeds_agree, summary
from .tests import MAIN, SAMPLERS, TESTS

#: Results at two speeds that differ by more than this are not quasi-static.
SPEED_TOLERANCE = 0.05
#: Default samples and speeds [m/s] of each test.
DEFAULT_SAMPLES = {"crush": 30, "compression": 3, "tension": 3}
DEFAULT_SPEEDS = (0.05, 0.1)


@dataclass
class LabSettings:
    """How a test is run: ``samples`` per speed, the platen ``speeds`` [m/s], the platens'
    Coulomb ``platen_friction``, the specimen's element diameters ``across`` (compression, tension)
    and the Dask ``workers`` (0: this process) or ``scheduler`` address."""

    test: str
    samples: int | None = None
    speeds: tuple = DEFAULT_SPEEDS
    platen_friction: float = 0.3
    across: int = 12
    workers: int | None = None
    scheduler: str | None = None
    first_sample: int = 0
    extra: dict = field(default_factory=dict)
    time_step: float = 1.0

    def __post_init__(self):
        if self.test not in TESTS:
            raise ValueError(f"test = {self.test!r}: must be one of {', '.join(TESTS)}")
        self.samples = int(DEFAULT_SAMPLES[self.test] if self.samples is None else self.samples)
        if self.samples < 1:
            raise ValueError(f"samples = {self.samples}: must be >= 1")
        if not self.speeds or any(not (0 < v < 1e3) for v in self.speeds):
            raise ValueError(f"speeds = {self.speeds}: each must be in (0, 1000) m/s")
        if len(set(map(float, self.speeds))) != len(self.speeds):
            raise ValueError(f"speeds = {self.speeds}: each speed once (the quasi-static check "
                             "compares different speeds)")
        if not 0 <= self.platen_friction <= 10:
            raise ValueError(f"platen_friction = {self.platen_friction}: must be in [0, 10]")
        problem = time_step_problem(self.time_step)
        if problem is not None:
            key, value, rule = problem
            raise ValueError(f"{key} = {value}: {rule}")
        if self.across < 4:
            raise ValueError(f"across = {self.across}: a specimen needs at least 4 elements "
                             "across")


def _sample(raw: dict, source, test: str, sample: int, speed: float, friction: float,
            across: int, time_step: float = 1.0, threads: int | None = None) -> dict:
    """One sample (the Dask task, on ``threads`` numba threads): the scenario rebuilt from its
    tables in the worker, loaded at ``time_step`` times the largest stable step."""
    from ..scenario import parse_scenario

    if threads is not None:
        import numba

        numba.set_num_threads(threads)
    scn = parse_scenario(raw, source, check_geometry=False)
    kw = {} if test == "crush" else {"across": across}
    out = SAMPLERS[test](scn, sample, speed, friction, time_step=time_step, **kw)
    out.update({"sample": sample, "speed_m_s": speed})
    return out


class SampleRunner:
    """Where lab samples run: in this process (``workers=0``), on a local Dask cluster of
    ``workers`` 1-thread processes (None: one per core, up to one per sample of a map, ``runs``
    where given, else the first map's count; :func:`~granfrag.studies.cluster.plan_local`; with
    ``runs=1`` in this process, on all its threads) or on the workers of the Dask ``scheduler`` at
    an address.  A context manager: the cluster is started on the first :meth:`map` and kept
    for the next ones (a calibration maps many evaluations), and closed on exit.  Each sample is
    ``_sample(*task)``: the same numbers wherever it runs."""

    def __init__(self, workers: int | None = None, scheduler: str | None = None,
                 runs: int | None = None):
        self.workers, self.scheduler, self.runs = workers, scheduler or None, runs
        self._client = None

    def __enter__(self) -> "SampleRunner":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def in_process(self) -> bool:
        """No Dask: ``workers=0``, or one sample a map (``runs=1``) with nothing asked for."""
        if self.scheduler is not None:
            return False
        return self.workers == 0 or (self.workers is None and self.runs == 1)

    def _connect(self, runs: int):
        if self._client is None:
            from ..studies.cluster import local_client, plan_local, remote_client

            if self.scheduler is not None:
                self._client, _ = remote_client(self.scheduler, 1)
            else:
                self._client = local_client(plan_local(self.runs or runs, self.workers, 1))
        return self._client

    def map(self, tasks: list[tuple], progress=None) -> list[dict]:
        """``_sample(*task)`` of every task, in order; ``progress(done, total)`` as they end."""
        if self.in_process:
            out = []
            for k, task in enumerate(tasks):
                out.append(_sample(*task))
                if progress is not None:
                    progress(k + 1, len(tasks))
            return out
        from distributed import as_completed

        client = self._connect(len(tasks))
        futures = [client.submit(_sample, *t, threads=1, pure=False) for t in tasks]
        for k, _ in enumerate(as_completed(futures)):
            if progress is not None:
                progress(k + 1, len(tasks))
        return [f.result() for f in futures]

    def close(self) -> None:
        if self._client is None:
            return
        client, self._client = self._client, None
        cluster = getattr(client, "cluster", None)
        try:
            client.close()
        finally:
            if cluster is not None and self.scheduler is None:
                cluster.close()


def _map(tasks: list[tuple], settings: LabSettings, progress=None) -> list[dict]:
    with SampleRunner(settings.workers, settings.scheduler) as runner:
        return runner.map(tasks, progress)


def _statistics(test: str, rows: list[dict]) -> dict:
    main = MAIN[test]
    values = np.array([r[main] for r in rows], dtype=float)
    out = {"samples": len(rows), "failed": int(sum(bool(r["failed"]) for r in rows))}
    for key in rows[0]:
        v = rows[0][key]
        if key in ("sample", "speed_m_s", "curve", "failed") or not isinstance(v, (int, float)):
            continue
        col = np.array([r[key] for r in rows], dtype=float)
        if np.any(np.isfinite(col)):  # over the samples that have it (n says how many)
            out[key] = summary(col[np.isfinite(col)])
    failed = np.array([bool(r["failed"]) for r in rows])
    good = values[failed & np.isfinite(values) & (values > 0)]  # strengths of failed samples
    if len(good) >= 3 and np.ptp(good) > 0:
        fit = fit_weibull(good)
        out["weibull"] = {"modulus": fit.modulus, "modulus_interval": list(fit.modulus_interval),
                          "unbiased_modulus": fit.unbiased_modulus,
                          "characteristic_Pa": fit.characteristic_strength,
                          "characteristic_interval_Pa": list(fit.characteristic_strength_interval),
                          "n": fit.n}
    return out


def run_lab(scn, settings: LabSettings, progress=None) -> dict:
    """Run the test of ``settings`` on the material of ``scn`` (module doc); returns
    {"test", "settings", "rows" (one per sample and speed), "by_speed" (statistics per speed),
    "quasi_static" (the speeds' agreement), "main" (the headline key), "wall_time_s"}."""
    clock = time.perf_counter()
    source = str(scn.source) if scn.source else None
    tasks = [(scn.raw, source, settings.test, settings.first_sample + k, float(v),
              settings.platen_friction, settings.across, settings.time_step)
             for v in settings.speeds for k in range(settings.samples)]
    rows = _map(tasks, settings, progress)
    main = MAIN[settings.test]
    by_speed = {}
    for v in settings.speeds:
        mine = [r for r in rows if r["speed_m_s"] == float(v)]
        by_speed[f"{float(v):g}"] = _statistics(settings.test, mine)
    means = {float(v): by_speed[f"{float(v):g}"][main]["mean"] for v in settings.speeds
             if main in by_speed[f"{float(v):g}"]}
    quasi = (speeds_agree(means, SPEED_TOLERANCE) if len(means) >= 2
             else {"agree": None, "spread": math.nan, "tolerance": SPEED_TOLERANCE})
    extra = {}
    if settings.test == "crush":
        from .fragments import fragment_fits

        extra["fragment_fits"] = fragment_fits(rows, settings.speeds)
    return {"test": settings.test, "main": main, **extra,
            "settings": {"samples": settings.samples,
                         "speeds_m_s": [float(v) for v in settings.speeds],
                         "platen_friction": settings.platen_friction, "across": settings.across,
                         "first_sample": settings.first_sample,
                         "time_step": settings.time_step},
            "scenario": scn.raw, "scenario_file": source,
            "rows": rows, "by_speed": by_speed, "quasi_static": quasi,
            "wall_time_s": time.perf_counter() - clock}
