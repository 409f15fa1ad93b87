"""The figures of a crushing run, drawn from recorded arrays (so they can be redrawn from results.h5).

* ``load_piston.png``: the piston drive and the bed's reaction, and the piston displacement, vs time;
* ``broken_bonds.png``: broken bonds vs time by failure mode (tension, compression, shear);
* ``grain_fragmentation.png``: intact-bond fraction and fragment count vs time of a bottom, a middle
  and a top grain (the grain nearest the axis in each third of the bed, as in Jiang 2014 Fig. 8),
  and the mean damage of each third;
* ``fragment_sizes.png``: fragment mass distribution and sieve curve at the end;
* ``snapshot_<t>.png``: the bed in 3-D and a central slice, elements coloured by damage (the
  fraction of their bonds broken), as in Jiang 2014 Fig. 7.
"""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.layers import layer_of  # noqa: E402

MODE_COLOURS = {"tension": "tab:red", "compression": "tab:blue", "shear": "tab:green"}


def _save(fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_load(series: dict, path, drive: str = "force", overlap_limit: float | None = None) -> None:
    """Drive (load [N] or velocity), reaction [N], piston displacement [mm] and the largest contact
    overlap [r] vs time [ms]; the overlap panel marks 0.3 r (where Hertz theory stops being a fair
    model) and the run's stopping bound."""
    t = np.asarray(series["time"]) * 1e3
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    if drive == "velocity":
        a.plot(t, np.asarray(series["reaction"]) / 1e3, label="bed reaction on the piston")
    else:
        a.plot(t, np.asarray(series["load"]) / 1e3, label="applied load")
        a.plot(t, np.asarray(series["reaction"]) / 1e3, label="bed reaction on the piston")
    a.set_ylabel("force [kN]")
    a.legend()
    a.grid(alpha=0.3)
    b.plot(t, np.asarray(series["piston_displacement"]) * 1e3, color="k")
    b.set_ylabel("piston displacement [mm]")
    b.grid(alpha=0.3)
    c.plot(t, np.asarray(series["max_overlap"]), color="tab:red", label="largest contact overlap")
    c.axhline(0.3, color="0.4", ls="--", lw=1, label="0.3 r: limit of Hertz theory")
    if overlap_limit is not None:
        c.axhline(overlap_limit, color="k", ls=":", lw=1, label=f"{overlap_limit:g} r: run stops")
    c.set_ylabel("overlap / r")
    c.set_xlabel("time [ms]")
    c.legend(fontsize="small")
    c.grid(alpha=0.3)
    _save(fig, path)


def plot_broken_bonds(break_time, break_mode, total_bonds: int, duration: float, path) -> None:
    """Cumulative broken bonds vs time [ms] for each mode (names in ``break_mode``)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    bt = np.asarray(break_time, dtype=float)
    bm = np.asarray(break_mode)
    for mode, colour in MODE_COLOURS.items():
        tm = np.sort(bt[bm == mode])
        ax.step(np.r_[0.0, tm, duration] * 1e3, np.r_[0, np.arange(1, len(tm) + 1), len(tm)],
                where="post", color=colour, label=f"{mode} ({len(tm)})")
    ts = np.sort(bt)
    ax.step(np.r_[0.0, ts, duration] * 1e3, np.r_[0, np.arange(1, len(ts) + 1), len(ts)],
            where="post", color="k", label=f"all ({len(ts)} of {total_bonds})")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("broken bonds")
    ax.set_xlim(0, duration * 1e3)
    ax.legend()
    ax.grid(alpha=0.3)
    _save(fig, path)


def representative_grains(centres: np.ndarray) -> dict[str, int]:
    """Row of the grain nearest the axis in the bottom, middle and top third of the bed (by z)."""
    z = centres[:, 2]
    lo, hi = np.quantile(z, [1 / 3, 2 / 3])
    rr = np.hypot(centres[:, 0], centres[:, 1])
    out = {}
    for name, mask in (("bottom", z <= lo), ("middle", (z > lo) & (z <= hi)), ("top", z > hi)):
        rows = np.flatnonzero(mask) if mask.any() else np.arange(len(z))
        out[name] = int(rows[np.argmin(rr[rows] + 1e-9 * z[rows])])
    return out


def plot_grain_fragmentation(times, intact_fraction, fragment_count, centres, path) -> None:
    """Per-grain fragmentation of a bottom, middle and top grain, and each third's mean damage."""
    t = np.asarray(times) * 1e3
    fi = np.asarray(intact_fraction)
    fc = np.asarray(fragment_count)
    reps = representative_grains(centres)
    layers = layer_of(centres)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    colours = {"bottom": "tab:brown", "middle": "tab:orange", "top": "tab:purple"}
    for name, row in reps.items():
        axes[0].plot(t, fi[:, row], color=colours[name], label=f"{name} grain #{row}")
        axes[1].plot(t, fc[:, row], color=colours[name], label=f"{name} grain #{row}")
        sel = layers == name
        if not sel.any():
            continue
        axes[2].plot(t, 1.0 - np.nanmean(fi[:, sel], axis=1), color=colours[name],
                     label=f"{name} third ({sel.sum()} grains)")
    axes[0].set_ylabel("intact-bond fraction")
    axes[1].set_ylabel("fragments in the grain")
    axes[2].set_ylabel("mean broken-bond fraction")
    for a in axes:
        a.set_xlabel("time [ms]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    _save(fig, path)


def plot_fragment_sizes(report, path) -> None:
    """Histogram of fragment mass / grain mass, and the sieve curve (mass passing vs size d/D)."""
    rel = report.fragment_masses(relative=True)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    k = report.element_count.max() if report.grain_count else 1
    bins = np.arange(0.5, k + 1.5) / k
    a.hist(rel, bins=bins, weights=report.fragment_masses(), color="tab:gray")
    a.set_xlabel("fragment mass / grain mass")
    a.set_ylabel("mass in fragments of that size [kg]")
    a.set_yscale("log")
    a.grid(alpha=0.3)
    s, p = report.sieve_curve()
    b.step(np.r_[0.0, s], np.r_[0.0, p], where="post", color="k")
    smin = report.smallest_resolvable_size()
    b.axvline(smin, ls="--", color="tab:red", label=f"one element: d/D = {smin:.2f}")
    t2, t3 = report.t_n(2), report.t_n(3)
    b.set_title(f"t2 = {t2 if t2 is None else round(t2, 4)}, t3 = {t3 if t3 is None else round(t3, 4)}"
                " (t10 not resolvable)" if not report.resolvable(10) else "")
    b.set_xlabel("equivalent size d/D = (m/M)^(1/3)")
    b.set_ylabel("mass fraction passing")
    b.set_xlim(0, 1.05)
    b.legend()
    b.grid(alpha=0.3)
    _save(fig, path)


def plot_snapshot(x, damage, time: float, cylinder_radius: float, piston_z: float, path,
                  slab: float | None = None) -> None:
    """The bed at ``time`` [s]: 3-D view and the slice |y| < slab [m], coloured by damage [0, 1]."""
    x = np.asarray(x)
    damage = np.asarray(damage)
    fig = plt.figure(figsize=(11, 5))
    a = fig.add_subplot(1, 2, 1, projection="3d")
    size = max(0.5, min(12.0, 4000.0 / max(len(x), 1)))
    sc = a.scatter(x[:, 0] * 1e3, x[:, 1] * 1e3, x[:, 2] * 1e3, c=damage, cmap="inferno_r",
                   vmin=0, vmax=1, s=size, depthshade=False)
    a.set_xlabel("x [mm]")
    a.set_ylabel("y [mm]")
    a.set_zlabel("z [mm]")
    a.set_title(f"t = {time * 1e3:.3f} ms")
    rc = cylinder_radius * 1e3
    a.set_xlim(-rc, rc)
    a.set_ylim(-rc, rc)
    a.set_zlim(0, max(piston_z * 1e3, 1e-3))
    b = fig.add_subplot(1, 2, 2)
    slab = slab if slab is not None else 0.15 * cylinder_radius
    sel = np.abs(x[:, 1]) < slab
    b.scatter(x[sel, 0] * 1e3, x[sel, 2] * 1e3, c=damage[sel], cmap="inferno_r", vmin=0, vmax=1,
              s=3 * size)
    b.axhline(piston_z * 1e3, color="k", lw=2)
    b.axvline(-rc, color="gray")
    b.axvline(rc, color="gray")
    b.set_aspect("equal")
    b.set_xlabel("x [mm]")
    b.set_ylabel("z [mm]")
    b.set_title(f"slice |y| < {slab * 1e3:.1f} mm")
    fig.colorbar(sc, ax=[a, b], shrink=0.8, label="element damage (broken-bond fraction)")
    fig.savefig(path, dpi=110)
    plt.close(fig)
