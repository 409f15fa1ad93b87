"""The one stepping loop, for the protocols: :func:`step_until` and its :class:`LoopResult`.

The loop itself is :mod:`granfrag.engine.loop` (it lives in the engine so that
``Simulation.run`` can be its thin wrapper without importing up the layers); this module is where
protocols and the layers above take it from, with the engine context
:func:`~granfrag.engine.overrides.engine_overrides` that protocols change the engine through.
Times are in seconds, ``done``/``total`` of ``progress`` simulated seconds since the loop started.
"""
from __future__ import annotations

from typing import Optional

from ..engine.loop import STOPPED_BY, LoopResult, step_until, steps_to_nearest
from ..engine.overrides import EngineOverrides, engine_overrides


def time_step_problem(time_step: float) -> Optional[tuple[str, object, str]]:
    """(key, value, rule) when ``time_step`` is not a fraction in (0, 1] of the largest stable
    time step, or None."""
    if not 0.0 < time_step <= 1.0:
        return ("time_step", time_step, "must be in (0, 1], a fraction of the largest stable "
                "time step")
    return None


def stable_step(sim, time_step: float = 1.0) -> float:
    """The step [s] of the quasi-static protocols (the crush, the platen tests): ``time_step``
    times the largest stable step of ``sim`` (engine/timestep.py); a fraction outside (0, 1] is
    refused (ValueError)."""
    problem = time_step_problem(time_step)
    if problem is not None:
        key, value, rule = problem
        raise ValueError(f"{key} = {value!r}: {rule}")
    return time_step * sim.limits.stable_limit


__all__ = ["LoopResult", "STOPPED_BY", "step_until", "steps_to_nearest", "EngineOverrides",
           "engine_overrides", "stable_step", "time_step_problem"]
