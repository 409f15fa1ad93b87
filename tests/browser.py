"""A real headless Chromium for the tests (importable as ``browser``, see conftest.py): Debian's
/usr/bin/chromium driven by Playwright (never a browser Playwright downloads), WebGL on the CPU by
SwiftShader, a fresh profile, nothing fetched in the background.  .ci/run installs chromium where
it is missing; here a missing browser skips the tests, on CI (``CI`` set) it fails them."""
from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run", "--disable-quic", "--disable-default-apps", "--mute-audio"]
VIEWPORT = {"width": 1280, "height": 760}
#: A browser without WebGL: no GPU and no software renderer.
NO_WEBGL = [a for a in ARGS if not a.startswith(("--use-gl", "--use-angle", "--enable-unsafe"))] + [
    "--disable-gpu", "--disable-webgl", "--disable-webgl2"]


def launch(playwright, profile: Path, args=ARGS):
    """A persistent headless Chromium context with its own fresh profile folder."""
    if not CHROMIUM.exists():
        message = f"{CHROMIUM} is missing (apt-get install chromium; .ci/run does)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return playwright.chromium.launch_persistent_context(
        str(profile), executable_path=str(CHROMIUM), headless=True, args=args,
        viewport=VIEWPORT, device_scale_factor=1, accept_downloads=False)


class Watched:
    """A page with every console error, page error and request recorded."""

    def __init__(self, context):
        self.page = context.new_page()
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.on("request", lambda r: self.requests.append(r.url))

    def open(self, url: str, timeout_ms: int = 60000):
        self.page.goto(url)
        self.page.wait_for_function("window.viewer && window.viewer.ready === true",
                                    timeout=timeout_ms)
        return self.page


def pixels(page, selector: str | None = None) -> np.ndarray:
    """The page (or the element at ``selector``) as a screenshot, (h, w, 3) floats in [0, 1]."""
    import matplotlib.image

    png = (page.locator(selector).screenshot() if selector else page.screenshot())
    return np.asarray(matplotlib.image.imread(io.BytesIO(png), format="png"))[..., :3]
