"""The viewer's one HTML page: the page, its style and its scripts (package data beside this
module, the project's own WebGL code), the run's description as JSON and, for a self-contained
page, every frame as base64 text, all in one file that needs no network and no server.

The scripts find a blob (``grain``, ``radius``, ``frame-<k>``) in the page's
``<script type="application/octet-stream" id="gf-blob-NAME">`` element, or, when the page is served
(``granfrag view --serve``), at the URL ``data/NAME``.
"""
from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from ...atomic import write_text
from .encode import ViewerData, encode_frame, static_arrays

ASSETS = Path(__file__).resolve().parent
#: The scripts, in the order they run (each one job: maths, data, camera, renderer, curves, app).
SCRIPTS = ("math.js", "data.js", "camera.js", "render.js", "curves.js", "app.js")


def asset(name: str) -> str:
    """The text of the package data file ``name`` (a script, the style, the page)."""
    return (ASSETS / name).read_text(encoding="utf-8")


def _json_script(value) -> str:
    """JSON that cannot end its <script> element early."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")


def render_page(meta: dict, blobs: dict[str, bytes]) -> str:
    """The page with ``meta`` and the ``blobs`` embedded (none: the page fetches them)."""
    blob_tags = "\n".join(
        f'<script type="application/octet-stream" id="gf-blob-{name}">'
        f'{base64.b64encode(data).decode("ascii")}</script>' for name, data in blobs.items())
    script = "\n".join(f"// ---- {name}\n{asset(name)}" for name in SCRIPTS)
    page = asset("page.html")
    for key, value in (("{{TITLE}}", html.escape(meta["title"])), ("{{CSS}}", asset("viewer.css")),
                       ("{{META}}", _json_script(meta)), ("{{BLOBS}}", blob_tags),
                       ("{{SCRIPT}}", script.replace("</script", "<\\/script"))):
        page = page.replace(key, value)
    return page


def write_viewer(data: ViewerData, html_path, progress=None) -> int:
    """Write the self-contained page of ``data`` to ``html_path`` (atomically); returns its size
    [bytes].  ``progress(k, count)`` is called after each frame is encoded."""
    blobs = dict(static_arrays(data))
    for k in range(len(data.frames)):
        blobs[f"frame-{k}"] = encode_frame(data, k)
        if progress is not None:
            progress(k + 1, len(data.frames))
    text = render_page(dict(data.meta, served=False), blobs)
    write_text(Path(html_path), text)
    return len(text.encode("utf-8"))
