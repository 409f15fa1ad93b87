"""Time histories of a run: the load (Jiang 2014 Fig. 5), broken bonds, and per-grain fragmentation
(Fig. 8).  Every time axis spans the scenario's duration; a run that stopped early is marked
(:func:`.style.mark_stop`)."""
from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator

from .save import save_figure
from .style import MODE_COLOURS, THIRD_COLOURS, mark_stop

import matplotlib.pyplot as plt  # noqa: E402  (the Agg backend is chosen in .save)


def plot_load(series: dict, path, duration: float, drive: str = "force",
              overlap_limit: float | None = None, stop: float | None = None) -> None:
    """Drive (load [kN]), the bed's reaction on the piston and the floor's push on the bed (what
    the bed passes down), the piston displacement [mm] and
    the largest contact overlap [r] vs time [ms]; the overlap panel marks 0.3 r (beyond which
    Hertz theory is a poor model) and the run's stopping bound."""
    t = np.asarray(series["time"]) * 1e3
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    if drive != "velocity":
        a.plot(t, np.asarray(series["load"]) / 1e3, color="k", label="applied load")
    a.plot(t, np.asarray(series["reaction"]) / 1e3, color="tab:blue",
           label="bed's reaction on the piston")
    if "floor" in series:  # runs written before the column existed have none
        a.plot(t, np.asarray(series["floor"]) / 1e3, color="tab:orange",
               label="floor's push on the bed (the load that has come through)")
    a.set_ylabel("force [kN]")
    a.set_title("load on the piston and the bed's reaction" if drive != "velocity" else
                "the bed's reaction on the piston (driven at a prescribed velocity)", fontsize=10)
    b.plot(t, np.asarray(series["piston_displacement"]) * 1e3, color="k")
    b.set_ylabel("piston displacement [mm]")
    c.plot(t, np.asarray(series["max_overlap"]), color="tab:red", label="largest contact overlap")
    c.axhline(0.3, color="0.4", ls="--", lw=1, label="0.3 r: limit of Hertz theory")
    if overlap_limit is not None:
        c.axhline(overlap_limit, color="k", ls=":", lw=1, label=f"{overlap_limit:g} r: run stops")
    c.set_ylabel("overlap / element radius r")
    c.set_xlabel("time [ms]")
    for k, ax in enumerate((a, b, c)):
        mark_stop(ax, stop, duration, label=k != 1)
        ax.grid(alpha=0.3)
    a.legend(fontsize=8, loc="best")
    c.legend(fontsize=8, loc="best")
    fig.align_ylabels()
    fig.tight_layout()
    save_figure(fig, path)


def plot_broken_bonds(break_time, break_mode, total_bonds: int, duration: float, path,
                      stop: float | None = None) -> None:
    """Cumulative broken bonds vs time [ms], in all and by mode (names in ``break_mode``)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    bt = np.asarray(break_time, dtype=float)
    bm = np.asarray(break_mode)
    end = duration if stop is None else stop
    for mode, colour in MODE_COLOURS.items():
        tm = np.sort(bt[bm == mode])
        ax.step(np.r_[0.0, tm, end] * 1e3, np.r_[0, np.arange(1, len(tm) + 1), len(tm)],
                where="post", color=colour, label=f"{mode} ({len(tm)})")
    ts = np.sort(bt)
    ax.step(np.r_[0.0, ts, end] * 1e3, np.r_[0, np.arange(1, len(ts) + 1), len(ts)],
            where="post", color="k", label=f"all ({len(ts)} of {total_bonds} bonds)")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("broken bonds")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.set_ylim(0, 1.04 * max(len(ts), 1))  # integer ticks, also when nothing broke
    mark_stop(ax, stop, duration)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def representative_grains(centres: np.ndarray, layers: np.ndarray, fragments_end: np.ndarray,
                          damage_end: np.ndarray) -> dict[str, tuple[int, bool]]:
    """Row of the grain drawn for each third of the bed (Jiang 2014 Fig. 8), and whether it broke.

    In each third (``layers``: 'bottom', 'middle', 'top'), the grain nearest the axis among those
    in more than one fragment at the end (``fragments_end`` > 1); if none did, the grain of that
    third with the largest final damage (broken-bond fraction, ``damage_end``), nearest the axis
    among equals.  Returns {third: (row, fragmented)}; an empty third is left out.

    >>> c = np.array([[0.0, 0, 1], [5.0, 0, 1], [0.0, 0, 2], [1.0, 0, 2], [2.0, 0, 3]])
    >>> layers = np.array(["bottom", "bottom", "middle", "middle", "top"])
    >>> representative_grains(c, layers, np.array([1, 3, 1, 1, 1]), np.array([0, .5, .1, .2, 0]))
    {'bottom': (1, True), 'middle': (3, False), 'top': (4, False)}
    """
    rr = np.hypot(centres[:, 0], centres[:, 1])
    out = {}
    for name in ("bottom", "middle", "top"):
        rows = np.flatnonzero(layers == name)
        if not len(rows):
            continue
        broke = rows[fragments_end[rows] > 1]
        if len(broke):
            out[name] = (int(broke[np.argmin(rr[broke])]), True)
        else:
            order = np.lexsort((rr[rows], -np.asarray(damage_end, float)[rows]))
            out[name] = (int(rows[order[0]]), False)
    return out


def plot_grain_fragmentation(times, intact_fraction, fragment_count, centres, layers, path,
                             duration: float, grain_ids=None, stop: float | None = None) -> dict:
    """Fragmentation of a bottom, a middle and a top grain (Jiang 2014 Fig. 8), and the thirds.

    Panels: broken-bond fraction of the three grains (:func:`representative_grains`), their
    fragment counts, and the mean broken-bond fraction of each third of the bed, vs time [ms].
    ``intact_fraction`` and ``fragment_count`` are (samples, grains).  Returns the choice."""
    t = np.asarray(times) * 1e3
    damage = 1.0 - np.asarray(intact_fraction, float)
    fc = np.asarray(fragment_count)
    ids = np.arange(fc.shape[1]) if grain_ids is None else np.asarray(grain_ids)
    reps = representative_grains(centres, layers, fc[-1], damage[-1])
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6))
    fallback = []
    for name, (row, broke) in reps.items():
        zc, rc = centres[row, 2] * 1e3, np.hypot(*centres[row, :2]) * 1e3
        lab = f"{name}: grain {ids[row]} (z0 = {zc:.1f} mm, {rc:.1f} mm off axis)"
        if not broke:
            lab += " *"
            fallback.append(name)
        axes[0].plot(t, damage[:, row], color=THIRD_COLOURS[name], label=lab)
        axes[1].plot(t, fc[:, row], color=THIRD_COLOURS[name], drawstyle="steps-post",
                     label=f"{name}: grain {ids[row]}" + (" *" if not broke else ""))
    for name in ("bottom", "middle", "top"):
        sel = layers == name
        if sel.any():
            axes[2].plot(t, np.nanmean(damage[:, sel], axis=1), color=THIRD_COLOURS[name],
                         label=f"{name} third ({sel.sum()} grains)")
    axes[0].set_title("a grain of each third: the one nearest the axis\namong those that "
                      "fragment by the end", fontsize=10)
    axes[1].set_title("fragments of that grain", fontsize=10)
    axes[2].set_title("mean over each third of the bed", fontsize=10)
    axes[0].set_ylabel("broken-bond fraction of the grain")
    axes[1].set_ylabel("fragments in the grain")
    axes[2].set_ylabel("mean broken-bond fraction")
    axes[1].yaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    drawn = [row for row, _ in reps.values()]
    axes[1].set_ylim(0.0, (fc[:, drawn].max() if fc.size and drawn else 1) + 0.6)
    for k, a in enumerate(axes):
        if k != 1:
            a.set_ylim(-0.02, 1.02)
        a.set_xlabel("time [ms]")
        mark_stop(a, stop, duration, label=k == 2)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper left")
    caption = ("z0: the grain centre's initial height.  The thirds are by initial height.")
    if fallback:
        which = (fallback[0] if len(fallback) == 1 else
                 ", ".join(fallback[:-1]) + " or " + fallback[-1])
        caption += (f"  * No grain of the {which} third fragments by the end: the third's most "
                    "damaged grain is drawn (nearest the axis among equals).")
    fig.text(0.5, 0.01, caption, ha="center", va="bottom", fontsize=8.5, color="0.2")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    save_figure(fig, path)
    return reps
