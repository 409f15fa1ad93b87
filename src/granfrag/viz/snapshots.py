"""Snapshots of the bed (Jiang 2014 Fig. 7): a 3-D view and a cut through the axis, to scale.

Both panels are orthographic renders of the elements as shaded spheres (:mod:`.render`), coloured
by damage (the fraction of an element's bonds that are broken).  Left: the bed seen from
azimuth -60 deg and elevation 20 deg, with the cylinder's outline, the bottom and the piston.
Right: the slab |y| < 2 r seen from -y, with the cylinder wall, the bottom and the piston drawn as
solid bands.  The axes of every snapshot of a run are the same (they follow from the container:
its radius R and the piston's initial height H), so the snapshots can be compared side by side.
"""
from __future__ import annotations

import numpy as np
from matplotlib.patches import Ellipse, Rectangle

from .render import downsample, render_spheres, view_basis
from .save import DPI, save_figure
from .style import DAMAGE_CMAP, ms_label

import matplotlib.pyplot as plt  # noqa: E402  (the Agg backend is chosen in .save)
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

AZIMUTH, ELEVATION = -60.0, 20.0
SUPERSAMPLE = 2
MAX_HEIGHT_IN, MAX_WIDTH_IN = 5.2, 9.5  # the two panels' largest height, and their width together
BAND_IN = 0.15  # least thickness of the walls drawn in the cut [in]
WALL_GREY, PISTON_GREY = "0.55", "0.35"


def snapshot_name(requested_time: float) -> str:
    """File name of the snapshot asked for at ``requested_time`` [s]: snapshot_1.0ms.png."""
    return f"snapshot_{ms_label(requested_time)}ms.png"


def _nice_length(target: float) -> float:
    """A round length [m] (1, 2 or 5 x 10^k) not above ``target`` [m]."""
    k = np.floor(np.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10 ** k <= target:
            return m * 10 ** k
    return 10 ** k


def plot_snapshot(x, radius, damage, time: float, cylinder_radius: float, bed_height: float,
                  piston_z: float, path, sample_time: float | None = None, note: str = "",
                  slab: float | None = None, stopped: str = "") -> None:
    """Draw the bed at the requested ``time`` [s] into ``path`` (written atomically).

    Parameters
    ----------
    x : (n, 3) [m] element centres; radius : float or (n,) [m]; damage : (n,) in [0, 1]
    cylinder_radius : R [m]; bed_height : H [m], the piston's initial height (fixes the axes)
    piston_z : the piston face's height at this snapshot [m]
    sample_time : the time of the state drawn [s] (the first sample at or after ``time``)
    note : a line under the title (e.g. how many grains are broken)
    slab : half-width of the cut [m]; default 2 r (r the largest element radius)
    stopped : how the run ended, for the bed drawn where it stopped ("interrupted", "failed")
    """
    x = np.asarray(x, float)
    n = len(x)
    radius = np.broadcast_to(np.asarray(radius, float), (n,))
    damage = np.clip(np.nan_to_num(np.asarray(damage, float)), 0.0, 1.0)
    rgb = DAMAGE_CMAP(damage)[:, :3]
    big_r = cylinder_radius
    r_el = float(radius.max()) if n else 0.0
    slab = slab if slab is not None else 2.0 * r_el
    top = bed_height  # the container is drawn up to the piston's initial height
    el = np.radians(ELEVATION)
    mx = 0.30 * big_r

    def windows(band):  # screen windows [m] of the two panels
        ext3 = (-big_r - mx, big_r + mx, -big_r * np.sin(el) - 0.22 * big_r,
                top * np.cos(el) + big_r * np.sin(el) + 0.06 * big_r)
        m = 0.04 * big_r
        exts = (-big_r - band - m, big_r + band + m, -band - m, top + 1.6 * band + m)
        w3, h3 = ext3[1] - ext3[0], ext3[3] - ext3[2]
        ws, hs = exts[1] - exts[0], exts[3] - exts[2]
        scale = min(MAX_HEIGHT_IN / max(h3, hs), MAX_WIDTH_IN / (w3 + ws))  # inches per metre
        return ext3, exts, w3, h3, ws, hs, scale

    band = 0.09 * big_r  # wall, bottom and piston thickness in the cut [m]
    scale = windows(band)[-1]
    band = max(band, BAND_IN / scale)  # thick enough to carry its label
    ext3, exts, w3, h3, ws, hs, scale = windows(band)
    label_pt = min(7.0, 0.6 * band * scale * 72.0)
    left, gap, cbar_gap, cbar_w, right, top_m, bottom_m = 0.15, 0.95, 0.2, 0.16, 1.05, 1.15, 0.6
    fig_w = left + w3 * scale + gap + ws * scale + cbar_gap + cbar_w + right
    fig_h = bottom_m + max(h3, hs) * scale + top_m
    fig = plt.figure(figsize=(fig_w, fig_h))

    def axes_at(x0_in, w_in, h_in):
        return fig.add_axes([x0_in / fig_w, bottom_m / fig_h, w_in / fig_w, h_in / fig_h])

    pixel = 1.0 / (scale * DPI * SUPERSAMPLE)

    # --- 3-D view ----------------------------------------------------------------------------
    a = axes_at(left, w3 * scale, h3 * scale)
    basis = view_basis(AZIMUTH, ELEVATION)
    img = downsample(render_spheres(x, radius, rgb, basis, ext3, pixel), SUPERSAMPLE)
    phi = np.linspace(0.0, 2.0 * np.pi, 361)
    ring = np.c_[big_r * np.cos(phi), big_r * np.sin(phi), np.zeros_like(phi)]
    ru, rw, rdepth = (ring @ basis.T).T
    back = rdepth < 0
    a.plot(np.where(back, ru, np.nan), np.where(back, rw, np.nan), color=WALL_GREY, lw=1.0,
           ls="--", zorder=1)
    a.imshow(img, extent=ext3, origin="upper", interpolation="bilinear", zorder=2)
    a.plot(np.where(~back, ru, np.nan), np.where(~back, rw, np.nan), color=WALL_GREY, lw=1.2,
           zorder=3)
    zc = np.cos(el)
    a.plot(ru, rw + top * zc, color=WALL_GREY, lw=1.0, zorder=3)  # rim of the cylinder
    for s in (-1.0, 1.0):
        a.plot([s * big_r, s * big_r], [0.0, top * zc], color=WALL_GREY, lw=1.2, zorder=3)
    a.add_patch(Ellipse((0.0, piston_z * zc), 2 * big_r, 2 * big_r * np.sin(el),
                        facecolor=PISTON_GREY, alpha=0.15, edgecolor=PISTON_GREY, lw=1.6, zorder=4))
    a.annotate("piston", xy=(big_r * 0.98, piston_z * zc), xytext=(big_r + 0.06 * big_r,
               piston_z * zc), fontsize=8, va="center", ha="left", color=PISTON_GREY)
    a.text(-big_r - 0.06 * big_r, 0.5 * top * zc, "cylinder wall", rotation=90, fontsize=8,
           va="center", ha="right", color="0.35")
    a.text(0.0, -big_r * np.sin(el) - 0.04 * big_r, "bottom", fontsize=8, ha="center", va="top",
           color="0.35")
    bar = _nice_length(0.6 * big_r)
    y_bar = ext3[2] + 0.07 * big_r
    x_bar = ext3[1] - 0.05 * big_r - bar
    a.plot([x_bar, x_bar + bar], [y_bar, y_bar], color="k", lw=2.0, solid_capstyle="butt")
    a.text(x_bar + bar / 2, y_bar + 0.02 * big_r, f"{bar * 1e3:g} mm", ha="center", va="bottom",
           fontsize=8)
    a.set_xlim(ext3[0], ext3[1])
    a.set_ylim(ext3[2], ext3[3])
    a.set_aspect("equal")
    a.set_axis_off()
    a.set_title(f"3-D view\n(azimuth {AZIMUTH:g}°, elevation {ELEVATION:g}°)", fontsize=9)

    # --- cut through the axis --------------------------------------------------------------
    b = axes_at(left + w3 * scale + gap, ws * scale, hs * scale)
    sel = np.abs(x[:, 1]) < slab
    basis_s = view_basis(-90.0, 0.0)
    img = downsample(render_spheres(x[sel], radius[sel], rgb[sel], basis_s, exts, pixel),
                     SUPERSAMPLE)
    mm = 1e3
    ext_mm = tuple(v * mm for v in exts)
    b.imshow(img, extent=ext_mm, origin="upper", interpolation="bilinear", zorder=2)
    kw = dict(facecolor=WALL_GREY, edgecolor="none", zorder=3)
    b.add_patch(Rectangle(((-big_r - band) * mm, -band * mm), band * mm, (top + band) * mm, **kw))
    b.add_patch(Rectangle((big_r * mm, -band * mm), band * mm, (top + band) * mm, **kw))
    b.add_patch(Rectangle(((-big_r - band) * mm, -band * mm), (2 * big_r + 2 * band) * mm,
                          band * mm, **kw))
    b.add_patch(Rectangle((-big_r * mm, piston_z * mm), 2 * big_r * mm, 1.6 * band * mm,
                          facecolor=PISTON_GREY, edgecolor="none", zorder=3))
    txt = dict(color="white", fontsize=label_pt, ha="center", va="center", zorder=4)
    b.text(0.0, (piston_z + 0.8 * band) * mm, "piston", **txt)
    b.text(0.0, -0.5 * band * mm, "bottom", **txt)
    for s in (-1.0, 1.0):
        b.text(s * (big_r + band / 2) * mm, 0.5 * top * mm, "cylinder wall", rotation=90, **txt)
    b.set_xlim(ext_mm[0], ext_mm[1])
    b.set_ylim(ext_mm[2], ext_mm[3])
    b.set_aspect("equal")
    b.set_xlabel("x [mm]")
    b.set_ylabel("z [mm]")
    b.set_title(f"cut through the axis\n|y| < {slab * mm:.2g} mm, seen from −y", fontsize=9)

    # --- colour bar and titles ---------------------------------------------------------------
    c = axes_at(left + w3 * scale + gap + ws * scale + cbar_gap, cbar_w, hs * scale)
    fig.colorbar(ScalarMappable(Normalize(0.0, 1.0), DAMAGE_CMAP), cax=c,
                 label="element damage (fraction of its bonds broken)")
    head = f"t = {ms_label(time)} ms" + (f": the run stopped here ({stopped})" if stopped else "")
    fig.text(0.5, 1.0 - 0.12 / fig_h, head, ha="center", va="top", fontsize=13, weight="bold")
    sub = []
    if sample_time is not None:
        sub.append(f"state sampled at {sample_time * 1e3:.4f} ms")
    if note:
        sub.append(note)
    if sub:
        fig.text(0.5, 1.0 - 0.42 / fig_h, "; ".join(sub), ha="center", va="top", fontsize=9,
                 color="0.25")
    save_figure(fig, path)
