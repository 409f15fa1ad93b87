"""The viewer (``granfrag view``, the ``viewer`` output) in a real headless Chromium (tests/browser.py):
the page a small run writes opens from file:// without a console error or any request beyond the
file itself, draws the bed (pixels read back from screenshots), shows a damaged and an intact
element in their damage colours where they are projected, follows the time slider (frame, image and
the curves' cursor), plays, hides the front half when cut, moves its camera by mouse, describes a
clicked element, and is served from 127.0.0.1 with the frames read on demand.

The run is tests/viewer/conftest.py's (7 frames of the tiny crushing bed).
"""
from __future__ import annotations

import threading

import numpy as np
import pytest

from browser import NO_WEBGL, Watched, launch, pixels
from granfrag.analysis.damage import element_bond_counts, element_damage
from granfrag.io import results_read as rr
from granfrag.viz.style import DAMAGE_CMAP

BACKGROUND = np.array([0.955, 0.96, 0.97])  # the view's clear colour (render.js)
CURSOR = np.array([214, 0, 120]) / 255  # the curves' cursor (curves.js)


@pytest.fixture(scope="module")
def playwright():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def context(playwright, tmp_path_factory):
    ctx = launch(playwright, tmp_path_factory.mktemp("profile"))
    yield ctx
    ctx.close()


@pytest.fixture()
def opened(run, context):
    """The run's viewer.html open in a fresh page (the run wrote it: the ``viewer`` output)."""
    w = Watched(context)
    w.open((run / "viewer.html").as_uri())
    yield w
    w.page.close()


def _frame_truth(run, k: int):
    """Positions [m] and damage of frame k, read from results.h5 as the run wrote it."""
    h5 = run / "results.h5"
    g = rr.read_geometry(h5)
    f = rr.read_frame(h5, k)
    return f.x, element_damage(f.intact_bonds, element_bond_counts(g["bond_i"], g["bond_j"], len(f.x)))


def _visible(page, points, indices):
    """{element: (x, y) page pixel} of the elements in ``indices`` whose centre is drawn at its
    projection (the pick buffer holds the element itself there, not one in front of it)."""
    out = {}
    for i in indices:
        p = page.evaluate("([x, y, z]) => viewer.project(x, y, z)", list(map(float, points[i])))
        if 0 <= p["x"] < 1280 and 0 <= p["y"] < 760 and page.evaluate(
                "([x, y]) => viewer.pick(x, y)", [p["x"], p["y"]]) == i:
            out[int(i)] = (p["x"], p["y"])
    return out


def test_the_page_opens_offline_and_draws_the_bed(opened, run):
    page = opened.page
    assert opened.errors == []
    beyond = [u for u in opened.requests if not u.startswith(("file:", "data:", "blob:"))]
    assert beyond == []
    assert opened.requests == [(run / "viewer.html").as_uri()]  # the file, nothing else
    meta = page.evaluate("viewer.meta")
    assert meta["elements"] == 52 and meta["grains"] == 4 and meta["bonds"] == 144
    assert meta["times"] == pytest.approx(rr.frame_times(run / "results.h5").tolist())
    img = pixels(page, "#gl")
    drawn = np.abs(img - BACKGROUND).max(axis=2) > 0.05
    assert 0.05 < drawn.mean() < 0.9  # the bed, the floor and the cylinder, not a blank canvas
    assert len(np.unique(np.round(img[drawn] * 32), axis=0)) > 50  # shaded, not flat fills
    legend = page.inner_text("#legend")
    assert "damage" in legend and "0.5" in legend


def test_a_damaged_and_an_intact_element_show_their_colours(opened, run):
    """At a frame with both, the pixel at the projected centre of a visible element is its damage
    colour (DAMAGE_CMAP) times the shading there: the fit p = k c leaves under 0.06 in every
    channel, and it fits the other element's colour worse.  The walls are hidden (the glass of
    the cylinder and the piston tint what is seen through them)."""
    page = opened.page
    page.uncheck("#walls")
    found = None
    for k in range(len(rr.frame_times(run / "results.h5"))):
        x, damage = _frame_truth(run, k)
        page.evaluate("k => viewer.setFrame(k)", k)
        page.evaluate("viewer.render()")
        seen = _visible(page, x, np.argsort(-damage))
        broken = [i for i in seen if damage[i] >= 0.5]
        intact = [i for i in seen if damage[i] == 0.0]
        if broken and intact:
            found = (k, broken[0], intact[0], seen, damage)
            break
    assert found, "no frame with a visible damaged and a visible intact element"
    k, broken, intact, seen, damage = found
    img = pixels(page)

    def residual(i, colour):
        x, y = seen[i]
        p = img[int(y) - 1:int(y) + 2, int(x) - 1:int(x) + 2].reshape(-1, 3).mean(axis=0)
        c = np.asarray(colour[:3])
        s = float(p @ c / (c @ c))
        return float(np.abs(p - s * c).max()), s

    own_b, s_b = residual(broken, DAMAGE_CMAP(damage[broken]))
    own_i, s_i = residual(intact, DAMAGE_CMAP(0.0))
    assert own_b < 0.06 and own_i < 0.06, (own_b, own_i)
    assert 0.6 < s_b < 1.2 and 0.6 < s_i < 1.2  # lit: neither black nor washed out
    assert residual(broken, DAMAGE_CMAP(0.0))[0] > 2 * own_b + 0.05
    assert residual(intact, DAMAGE_CMAP(damage[broken]))[0] > 2 * own_i + 0.05


def test_the_slider_moves_the_frame_the_image_and_the_cursor(opened, run):
    page = opened.page
    times = rr.frame_times(run / "results.h5")
    before, cursor0 = pixels(page, "#gl"), page.evaluate("viewer.cursorX()")
    strip0 = pixels(page)[:, int(round(cursor0))]
    page.focus("#frame")
    page.keyboard.press("End")  # the slider's own keys: to the last frame
    page.wait_for_function(f"viewer.state.frame === {len(times) - 1}")
    assert f"t = {times[-1] * 1e3:.3f} ms" in page.inner_text("#time")
    after, cursor1 = pixels(page, "#gl"), page.evaluate("viewer.cursorX()")
    changed = np.abs(after - before).max(axis=2) > 0.05
    assert changed.mean() > 0.01  # the bed crushed, the piston lower
    # the cursor moves by the time between the frames over the plots' span
    box = page.locator("#curves").bounding_box()
    span = box["width"] - 52 - 10  # the plots' left and right margins (curves.js)
    assert cursor1 - cursor0 == pytest.approx(span * (times[-1] - times[0]) / (times[-1] - times[0]), abs=1.0)
    img = pixels(page)
    top, bottom = int(box["y"]) + 20, int(box["y"] + box["height"]) - 40
    on_cursor = np.abs(img[top:bottom, int(round(cursor1)) - 1] - CURSOR).max(axis=1) < 0.1
    left_cursor = np.abs(img[top:bottom, int(round(cursor0))] - CURSOR).max(axis=1) < 0.1
    assert on_cursor.mean() > 0.8 and left_cursor.mean() < 0.2
    assert np.abs(strip0[top:bottom] - CURSOR).max(axis=1).min() < 0.1  # it was there before
    page.keyboard.press("Home")
    page.keyboard.press("ArrowRight")
    page.wait_for_function("viewer.state.frame === 1")
    assert page.evaluate("viewer.cursorX()") - cursor0 == pytest.approx(
        span * (times[1] - times[0]) / (times[-1] - times[0]), abs=1.0)


def test_the_cut_hides_the_front_half(opened, run):
    """With the cut on, no element whose centre lies in front of the plane through the axis
    (facing the camera; by more than the positions' quantisation step) is drawn anywhere, the
    elements behind it still are, and every one is drawn again when the cut is off."""
    page = opened.page
    x, _ = _frame_truth(run, 0)
    meta = page.evaluate("viewer.meta")
    step = max(np.subtract(meta["box"]["hi"], meta["box"]["lo"])) / 65535
    n = np.array(page.evaluate("viewer.camera.cutNormal()"))
    side = x[:, :2] @ n
    front, behind = side > step, side < -step
    assert front.sum() > 5 and behind.sum() > 5

    whole = set(page.evaluate("viewer.drawn()"))
    assert any(front[i] for i in whole) and any(behind[i] for i in whole)
    before = pixels(page, "#gl")
    page.check("#cut")
    cut = set(page.evaluate("viewer.drawn()"))
    assert cut and not any(front[i] for i in cut), sorted(i for i in cut if front[i])
    assert {i for i in whole if behind[i]} <= cut  # nothing behind the cut was hidden by the front
    assert np.abs(pixels(page, "#gl") - before).max(axis=2).mean() > 0.005
    page.uncheck("#cut")
    assert set(page.evaluate("viewer.drawn()")) == whole


def test_a_click_on_an_element_inspects_it_through_the_frames(opened, run):
    """A click at an element's projected centre names it, its grain, fragment and damage (as
    results.h5 has them), marks it, and the note follows it to the next frame."""
    page = opened.page
    h5 = run / "results.h5"
    x, damage = _frame_truth(run, 0)
    grain = rr.read_geometry(h5)["element_grain"]
    i, (px, py) = next(iter(_visible(page, x, range(len(x))).items()))
    before = pixels(page)[int(py) - 8:int(py) + 9, int(px) - 8:int(px) + 9]
    page.mouse.click(px, py)
    page.wait_for_function("!document.getElementById('info').hidden")
    text = page.inner_text("#info")
    f = rr.read_frame(h5, 0)
    assert f"element {i} · grain {grain[i]} · fragment {f.fragment[i]}" in text
    assert f"damage {damage[i]:.2f}" in text
    after = pixels(page)[int(py) - 8:int(py) + 9, int(px) - 8:int(px) + 9]
    assert np.abs(after - before).max() > 0.2  # marked
    page.keyboard.press("ArrowRight")
    page.wait_for_function("viewer.state.frame === 1")
    f1 = rr.read_frame(h5, 1)
    assert f"element {i} · grain {grain[i]} · fragment {f1.fragment[i]}" in page.inner_text("#info")
    page.keyboard.press("Escape")
    page.wait_for_function("document.getElementById('info').hidden")


def test_drag_orbits_shift_drag_pans_and_the_wheel_zooms(opened):
    """Mouse input moves the camera by its stated rates (app.js: 0.008 rad a pixel of drag,
    distance x exp(0.0012 a wheel unit), pan by the view's metres a pixel) and the image with it;
    "reset view" goes back."""
    page = opened.page
    cam = "({a: viewer.camera.azimuth, e: viewer.camera.elevation, d: viewer.camera.distance, t: viewer.camera.target})"
    box = page.locator("#gl").bounding_box()
    cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    c0, img0 = page.evaluate(cam), pixels(page, "#gl")
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 50, cy + 25, steps=5)
    page.mouse.up()
    c1 = page.evaluate(cam)
    assert c1["a"] - c0["a"] == pytest.approx(-50 * 0.008, abs=1e-9)
    assert c1["e"] - c0["e"] == pytest.approx(25 * 0.008, abs=1e-9)
    img1 = pixels(page, "#gl")
    assert np.abs(img1 - img0).max(axis=2).mean() > 0.01
    page.mouse.wheel(0, 200)
    page.wait_for_function(f"viewer.camera.distance > {c1['d'] * 1.01}")
    c2 = page.evaluate(cam)
    assert c2["d"] / c1["d"] == pytest.approx(np.exp(200 * 0.0012), rel=1e-6)
    page.keyboard.down("Shift")
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 40, cy, steps=4)
    page.mouse.up()
    page.keyboard.up("Shift")
    c3 = page.evaluate(cam)
    per_pixel = 2 * c3["d"] * np.tan(np.radians(15)) / box["height"]
    # (the page divides by the canvas's clientHeight, a whole number of pixels: 1e-3 apart)
    assert np.linalg.norm(np.subtract(c3["t"], c2["t"])) == pytest.approx(40 * per_pixel, rel=2e-3)
    assert c3["a"] == c2["a"] and c3["e"] == c2["e"]
    page.click("#reset")
    assert page.evaluate(cam) == c0
    assert np.abs(pixels(page, "#gl") - img0).max() < 0.02


def test_play_runs_through_every_frame_and_stops_at_the_last(opened, run):
    page = opened.page
    last = len(rr.frame_times(run / "results.h5")) - 1
    page.evaluate("""() => { window.seen = []; const s = document.getElementById('time');
        new MutationObserver(() => seen.push(viewer.state.frame)).observe(s, {childList: true}); }""")
    page.select_option("#fps", "16")
    page.click("#play")
    page.wait_for_function(f"viewer.state.frame === {last} && !viewer.state.playing", timeout=60000)
    assert page.evaluate("seen") == list(range(1, last + 1))
    page.select_option("#fps", "1")
    page.click("#play")  # from the end: starts again at the first frame
    page.wait_for_function(f"seen.length > {last}", timeout=60000)
    assert page.evaluate("seen")[last] == 0
    page.click("#play")  # pause, within the first second
    frame = page.evaluate("viewer.state.frame")
    page.wait_for_timeout(1500)
    assert page.evaluate("viewer.state.playing") is False and page.evaluate("viewer.state.frame") == frame


def test_every_colouring_draws_with_its_legend(opened):
    page = opened.page
    images = {}
    for mode, word in (("fragment", "fragments"), ("grain", "4 grains"), ("speed", "m/s"),
                       ("damage", "bonds broken")):
        page.select_option("#colour", mode)
        assert word in page.inner_text("#legend")
        images[mode] = pixels(page, "#gl")
    assert np.abs(images["grain"] - images["damage"]).max(axis=2).mean() > 0.01
    assert np.abs(images["speed"] - images["damage"]).max(axis=2).mean() > 0.001
    assert opened.errors == []


def test_per_element_radii_draw_as_the_single_radius(run, context, tmp_path):
    """A run whose elements differ in radius gets a radius blob (float32) instead of one radius:
    the same run's radii given that way draw the same image."""
    from granfrag.viz.viewer import read_viewer_data, write_viewer

    data = read_viewer_data(run / "results.h5")
    assert data.meta["radius"] == pytest.approx(1e-3)
    data.meta["radius"] = None
    write_viewer(data, tmp_path / "radii.html")
    images = []
    for page_file in (run / "viewer.html", tmp_path / "radii.html"):
        w = Watched(context)
        w.open(page_file.as_uri())
        images.append(pixels(w.page, "#gl"))
        assert w.errors == []
        w.page.close()
    assert np.abs(images[0] - images[1]).max() < 0.02


def test_without_webgl_the_page_says_what_to_do(run, playwright, tmp_path):
    ctx = launch(playwright, tmp_path / "profile", args=NO_WEBGL)
    try:
        w = Watched(ctx)
        w.page.goto((run / "viewer.html").as_uri())
        w.page.wait_for_selector("#error:not([hidden])")
        text = w.page.inner_text("#error")
        assert "no WebGL 2" in text and "hardware acceleration" in text
    finally:
        ctx.close()


def test_the_served_page_reads_frames_on_demand(run, context):
    from granfrag.viz.viewer import read_viewer_data
    from granfrag.viz.viewer.serve import make_server

    server = make_server(read_viewer_data(run / "results.h5"), port=0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/"
        w = Watched(context)
        w.open(url)
        assert all(u.startswith(url) for u in w.requests), w.requests
        assert f"{url}data/frame-0" in w.requests and f"{url}data/frame-6" not in w.requests
        assert server.store.encoded <= 2  # the first frame and the one ahead
        drawn = np.abs(pixels(w.page, "#gl") - BACKGROUND).max(axis=2) > 0.05
        assert drawn.mean() > 0.05
        w.page.evaluate("viewer.setFrame(6)")
        w.page.wait_for_function("viewer.state.frame === 6")
        assert f"{url}data/frame-6" in w.requests
        assert w.errors == []
        w.page.close()
    finally:
        server.shutdown()
        server.server_close()
