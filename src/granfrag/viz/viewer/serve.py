"""``granfrag view RUN_DIR --serve``: the viewer's page from a local web server (127.0.0.1 only),
each frame read from results.h5 and encoded when the page asks for it, for runs too large for one
self-contained file.  The page is the one :func:`~.page.write_viewer` writes, without its blobs:
it fetches ``data/grain``, ``data/radius`` and ``data/frame-<k>`` (the bytes of
:func:`~.encode.encode_frame`).
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from .encode import ViewerData, encode_frame, static_arrays
from .page import render_page

#: Encoded frames kept in memory (the page asks for the next frame ahead of playing it).
FRAMES_KEPT = 8
HOST = "127.0.0.1"


class FrameStore:
    """The page and the blobs of one run, each frame encoded once while it is among the
    :data:`FRAMES_KEPT` last asked for; ``encoded`` counts the frames encoded (each read from
    results.h5)."""

    def __init__(self, data: ViewerData):
        self.data = data
        self.page = render_page(dict(data.meta, served=True), {}).encode("utf-8")
        self.static = static_arrays(data)
        self.frames: OrderedDict[int, bytes] = OrderedDict()
        self.encoded = 0
        self.lock = threading.Lock()

    def blob(self, name: str) -> bytes | None:
        if name in self.static:
            return self.static[name]
        head, _, number = name.partition("-")
        if head != "frame" or not number.isdigit() or int(number) >= len(self.data.frames):
            return None
        k = int(number)
        with self.lock:
            if k in self.frames:
                self.frames.move_to_end(k)
                return self.frames[k]
            out = self.frames[k] = encode_frame(self.data, k)
            self.encoded += 1
            while len(self.frames) > FRAMES_KEPT:
                self.frames.popitem(last=False)
            return out


def _handler(store: FrameStore, log):
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (the name http.server calls)
            path = self.path.split("?")[0]
            if path in ("/", "/index.html", "/viewer.html"):
                body, kind = store.page, "text/html; charset=utf-8"
            elif path.startswith("/data/"):
                body, kind = store.blob(path[len("/data/"):]), "application/octet-stream"
            else:
                body = None
            if body is None:
                self.send_error(404, "not part of this viewer")
                return
            self.send_response(200)
            self.send_header("Content-Type", kind)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, fmt, *args):
            if log is not None:
                log(fmt % args)

    return Handler


def make_server(data: ViewerData, port: int = 8000, log=None) -> ThreadingHTTPServer:
    """A server of ``data``'s viewer on 127.0.0.1:``port`` (0: a free port; the bound one is
    ``server.server_address[1]``), not yet serving (call ``serve_forever``)."""
    store = FrameStore(data)
    server = ThreadingHTTPServer((HOST, port), _handler(store, log))
    server.daemon_threads = True
    server.store = store
    return server
