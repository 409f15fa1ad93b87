"""The outputs of ``granfrag capacity``: capacity.csv (a row a recorded point of each curve: speed
[m/s], piston travel [m], the bed's reaction [N], the share of bonds broken, time [s], and 1 where
the plate was seating, else 0), capacity.json (the levels of each curve, its seating phase and
the levels' spread over the speeds) and capacity.png."""
from __future__ import annotations

from pathlib import Path

from ..atomic import write_json
from .csv import write_table

COLUMNS = ["speed_m_s", "travel_m", "reaction_N", "broken_fraction", "time_s", "seating"]


def write_capacity(out: Path, scenario_file, curves, spread: dict, title: str) -> None:
    """Write the three files of the capacity ``curves`` into ``out``."""
    from ..viz.capacity import plot_capacity

    rows = [[c.speed, a, b, f, t, int(s)] for c in curves
            for a, b, f, t, s in zip(c.travel, c.reaction, c.broken_fraction, c.time,
                                     c.seating)]
    write_table(out / "capacity.csv", COLUMNS, rows)
    write_json(out / "capacity.json", {"scenario": str(scenario_file),
                                       "curves": [c.summary() for c in curves],
                                       "speed_spread": spread})
    plot_capacity(curves, out / "capacity.png", title=title)
