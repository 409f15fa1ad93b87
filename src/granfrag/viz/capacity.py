"""The capacity figure: the bed's reaction against piston travel in a quasi-static crush, one curve
per piston speed, with the loads at the first broken bond and at 0.1 %, 1 % and 10 % of the bonds
broken (the legend names the levels that some curve reached); a seating phase (the plate faster, up
to a small load) is drawn dotted."""
from __future__ import annotations

import numpy as np

from .save import save_figure

import matplotlib.pyplot as plt  # noqa: E402  (the Agg backend is chosen in .save)

MARKERS = {"first break": "o", "0.1 % broken": "D", "1 % broken": "s", "10 % broken": "^"}


def reached_levels(curves) -> list[str]:
    """The names of :data:`MARKERS`, in order, whose load some curve reached (finite in its
    ``loads``): a crush stopped at 1 % of the bonds broken has no 10 % point to name."""
    return [name for name in MARKERS
            if any(np.isfinite(c.loads.get(name, np.nan)) for c in curves)]


def plot_capacity(curves, path, title: str = "") -> None:
    """Reaction [N] and broken-bond fraction [%] against piston travel [mm]; written atomically."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for c in curves:
        # the seating samples dotted, the line of the test proper from the last of them on
        seat = c.seat_samples
        start = max(seat - 1, 0)
        line, = a.plot(c.travel[start:] * 1e3, c.reaction[start:], lw=1.2,
                       label=f"piston at {c.speed:g} m/s")
        b.plot(c.travel * 1e3, c.broken_fraction * 100.0, lw=1.2, color=line.get_color())
        if seat:
            a.plot(c.travel[:seat] * 1e3, c.reaction[:seat], ":", lw=1.2, color=line.get_color(),
                   label=f"seated at {c.seat_speed:g} m/s to {c.seat_load:g} N")
        for name, marker in MARKERS.items():
            if np.isfinite(c.loads.get(name, np.nan)):
                a.plot(c.travels[name] * 1e3, c.loads[name], marker, color=line.get_color(),
                       mfc="white", ms=7)
    for name in reached_levels(curves):
        a.plot([], [], MARKERS[name], color="0.3", mfc="white", label=name)
    a.set_ylabel("bed reaction on the piston [N]")
    a.set_title(("bed capacity" + (f": {title}" if title else "")), fontsize="medium")
    a.legend(fontsize="small")
    a.grid(alpha=0.3)
    b.set_ylabel("bonds broken [%]")
    b.set_xlabel("piston travel [mm]")
    b.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
