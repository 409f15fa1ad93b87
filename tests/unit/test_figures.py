"""The figure helpers: atomic files, spheres rendered to scale with the nearest in front, the choice
of the grains drawn per third, the mark of a stopped run, and the snapshot file names."""
from __future__ import annotations

import os

import numpy as np
import pytest

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from granfrag.viz.render import render_spheres, view_basis
from granfrag.viz.save import save_figure
from granfrag.viz.snapshots import snapshot_name
from granfrag.viz.style import mark_stop
from granfrag.viz.timeseries import representative_grains


def _figure():
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    return fig


def test_save_figure_replaces_the_file(tmp_path):
    path = tmp_path / "a.png"
    path.write_bytes(b"old")
    save_figure(_figure(), path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png"]
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # as any file the run writes


def test_failed_savefig_leaves_the_old_file(tmp_path, monkeypatch):
    """savefig writes half a file into the temporary and raises: the old file is intact, no
    temporary file remains, the error propagates, and the figure is closed."""
    path = tmp_path / "load.png"
    save_figure(_figure(), path)
    old = path.read_bytes()

    def broken(self, fname, **kw):
        with open(fname, "wb") as fh:
            fh.write(b"\x89PNG\r\n half")
        raise OSError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    fig = _figure()
    with pytest.raises(OSError, match="disk full"):
        save_figure(fig, path)
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["load.png"]
    assert not plt.fignum_exists(fig.number)


def test_sphere_drawn_to_scale():
    """A sphere of radius r = 1 mm on a 0.02 mm grid covers pi (r/p)^2 = 7854 pixels (within
    1 %), centred where its centre projects; the shading is brightest towards the light."""
    r, p = 1e-3, 2e-5
    x = np.array([[0.3e-3, 5.0, -0.2e-3]])  # y is the depth seen from -y: irrelevant to the disc
    img = render_spheres(x, r, np.array([[0.5, 0.5, 0.5]]), view_basis(-90.0, 0.0),
                         (-2e-3, 2e-3, -2e-3, 2e-3), p)
    assert img.shape == (200, 200, 4)
    covered = img[..., 3] > 0
    assert covered.sum() == pytest.approx(np.pi * (r / p) ** 2, rel=0.01)
    rows, cols = np.nonzero(covered)
    u = -2e-3 + (cols.mean() + 0.5) * p
    w = 2e-3 - (rows.mean() + 0.5) * p
    assert u == pytest.approx(0.3e-3, abs=p) and w == pytest.approx(-0.2e-3, abs=p)
    lum = img[..., 0]
    assert lum[rows.min() + 15, cols.min() + 30] > lum[rows.max() - 15, cols.max() - 30]


def test_nearer_sphere_in_front():
    """Two equal spheres overlapping on screen: the one nearer the viewer (seen from -y, the one
    with smaller y) colours the pixels they share, whatever their order in the input."""
    r, p = 1e-3, 5e-5
    basis = view_basis(-90.0, 0.0)
    ext = (-3e-3, 3e-3, -2e-3, 2e-3)
    red, blue = [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]
    for order in (slice(None), slice(None, None, -1)):
        x = np.array([[-0.5e-3, -1e-3, 0.0], [0.5e-3, 1e-3, 0.0]])[order]
        rgb = np.array([red, blue])[order]
        img = render_spheres(x, r, rgb, basis, ext, p)
        mid = img[40, 60]  # screen (0, 0): covered by both discs
        assert mid[3] == 1.0 and mid[0] > 0.3 and mid[2] < 0.01  # red, bar the white highlight


def test_raster_agrees_with_every_sphere_tried_at_every_pixel():
    """The compiled raster against the definition, pixel by pixel: 90 overlapping spheres of
    three sizes, some cut by the image's edges; at each pixel centre, of the spheres whose disc holds it, the one whose surface
    is nearest the viewer gives the shade (render.py's docstring), and pixels no disc holds stay
    transparent.  Same pixels covered, shades within 1e-12."""
    from granfrag.viz import render

    rng = np.random.default_rng(7)
    n, p = 90, 1e-4
    x = rng.uniform(-4e-3, 4e-3, (n, 3))  # some across the image's edges, some beyond them
    r = rng.choice([2e-4, 3.5e-4, 6e-4], n)
    rgb = rng.uniform(0.0, 1.0, (n, 3))
    basis = view_basis(-60.0, 20.0)
    ext = (-3e-3, 3e-3, -2.5e-3, 2.5e-3)
    img = render_spheres(x, r, rgb, basis, ext, p)
    q = x @ basis.T
    hei, wid = img.shape[:2]
    u = ext[0] + (np.arange(wid) + 0.5) * p  # pixel centres [m]
    w = ext[3] - (np.arange(hei) + 0.5) * p
    shape = (n, len(w), len(u))
    a = np.broadcast_to((u[None, None, :] - q[:, 0, None, None]) / r[:, None, None], shape)
    b = np.broadcast_to((w[None, :, None] - q[:, 1, None, None]) / r[:, None, None], shape)
    inside = a * a + b * b < 1.0
    c = np.sqrt(np.clip(1.0 - a * a - b * b, 0.0, None))
    depth = np.where(inside, q[:, 2, None, None] + r[:, None, None] * c, -np.inf)
    near = np.argmax(depth, axis=0)
    covered = inside.any(axis=0)
    assert np.array_equal(img[..., 3] > 0, covered)
    rows, cols = np.nonzero(covered)
    k = near[rows, cols]
    na, nb, nc = a[k, rows, cols], b[k, rows, cols], c[k, rows, cols]
    light = render.LIGHT / np.linalg.norm(render.LIGHT)
    half = light + np.array([0.0, 0.0, 1.0])
    half /= np.linalg.norm(half)
    lam = np.clip(na * light[0] + nb * light[1] + nc * light[2], 0.0, None)
    spec = render.SPECULAR * np.clip(na * half[0] + nb * half[1] + nc * half[2], 0.0,
                                     None) ** render.SHININESS
    shade = np.clip(rgb[k] * (render.AMBIENT + render.DIFFUSE * lam)[:, None] + spec[:, None],
                    0.0, 1.0)
    np.testing.assert_allclose(img[rows, cols, :3], shade, rtol=0, atol=1e-12)
    assert covered.sum() > 0.3 * covered.size  # the spheres overlap on a good part of it
    for edge in (covered[0], covered[-1], covered[:, 0], covered[:, -1]):
        assert edge.any() and not edge.all()  # discs cut by every edge of the image
    empty = render_spheres(np.zeros((0, 3)), 1e-3, np.zeros((0, 3)), basis, ext, p)
    assert empty.shape == img.shape and not empty.any()


def test_downsample_weights_colours_by_alpha():
    """A 2 x 2 block with one opaque red and three transparent pixels gives red at alpha 1/4; an
    empty block gives transparent white; a full block the mean colour."""
    from granfrag.viz.render import downsample

    img = np.zeros((2, 4, 4))
    img[0, 0] = [1.0, 0.0, 0.0, 1.0]
    img[:, 2:] = [[[0.2, 0.4, 0.6, 1.0], [0.4, 0.0, 0.2, 1.0]]] * 2
    out = downsample(img, 2)
    np.testing.assert_allclose(out[0, 0], [1.0, 0.0, 0.0, 0.25])
    np.testing.assert_allclose(out[0, 1], [0.3, 0.2, 0.4, 1.0])
    img[0, 0] = 0.0
    np.testing.assert_allclose(downsample(img, 2)[0, 0], [1.0, 1.0, 1.0, 0.0])


def test_representative_grains_prefers_fragmented_grains():
    """Per third: the fragmented grain nearest the axis, else the most damaged one."""
    c = np.array([[0.0, 0.0, 1.0], [3.0, 4.0, 1.0], [6.0, 0.0, 1.0],   # bottom
                  [0.0, 1.0, 5.0], [0.0, 2.0, 5.0]])                    # top
    layers = np.array(["bottom"] * 3 + ["top"] * 2)
    fragments = np.array([1, 2, 3, 1, 1])
    damage = np.array([0.0, 0.3, 0.4, 0.1, 0.6])
    assert representative_grains(c, layers, fragments, damage) == {"bottom": (1, True),
                                                                   "top": (4, False)}


def test_mark_stop():
    """Time axis 0 .. duration in ms; the stop is a line at the stop time."""
    fig, ax = plt.subplots()
    mark_stop(ax, 1.2e-3, 3e-3)
    assert ax.get_xlim() == pytest.approx((0.0, 3.0))
    assert [line.get_xdata()[0] for line in ax.get_lines()] == pytest.approx([1.2])
    assert ax.get_legend_handles_labels()[1] == ["run stopped at 1.2 ms"]
    fig2, ax2 = plt.subplots()
    mark_stop(ax2, None, 3e-3)
    assert not ax2.get_lines()
    plt.close("all")


@pytest.mark.parametrize("t, name", [(0.0, "snapshot_0.0ms.png"), (1e-3, "snapshot_1.0ms.png"),
                                     (1.5e-3, "snapshot_1.5ms.png"),
                                     (2.5e-4, "snapshot_0.25ms.png")])
def test_snapshot_name_uses_the_requested_time(t, name):
    assert snapshot_name(t) == name


def test_capacity_legend_names_only_the_levels_reached(tmp_path, monkeypatch):
    """A crush stopped at 1 % of the bonds broken (the README's --until 0.01) has no 10 % point:
    the capacity figure's legend names the first break, 0.1 % and 1 %, not 10 %; a level that
    one curve of two reached is named."""
    from types import SimpleNamespace

    from granfrag.viz import capacity

    nan = float("nan")

    def curve(loads, speed):
        n = 5
        return SimpleNamespace(
            speed=speed, seat_samples=0, seat_speed=0.1, seat_load=0.0,
            travel=np.linspace(0.0, 1e-3, n), reaction=np.linspace(0.0, 400.0, n),
            broken_fraction=np.linspace(0.0, 0.011, n), loads=loads,
            travels={name: 5e-4 for name in loads})

    slow = curve({"first break": 61.0, "0.1 % broken": 221.0, "1 % broken": nan,
                  "10 % broken": nan}, 0.025)
    fast = curve({"first break": 93.0, "0.1 % broken": 250.0, "1 % broken": 445.0,
                  "10 % broken": nan}, 0.05)
    assert capacity.reached_levels([slow]) == ["first break", "0.1 % broken"]
    assert capacity.reached_levels([slow, fast]) == ["first break", "0.1 % broken",
                                                     "1 % broken"]
    labels = []
    monkeypatch.setattr(capacity, "save_figure", lambda fig, path, dpi=None: labels.extend(
        t.get_text() for t in fig.axes[0].get_legend().get_texts()))
    capacity.plot_capacity([slow, fast], tmp_path / "capacity.png")
    assert labels == ["piston at 0.025 m/s", "piston at 0.05 m/s", "first break",
                      "0.1 % broken", "1 % broken"]
