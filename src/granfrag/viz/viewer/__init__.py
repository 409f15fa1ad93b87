"""The run in a browser (``granfrag view``): one self-contained HTML page (:func:`write_viewer`)
or a local server for runs too large for one file (:func:`serve`); the page's scripts and style
are package data in this folder (docs/outputs.md)."""
from __future__ import annotations

from .encode import ViewerData, encode_frame, read_viewer_data
from .page import render_page, write_viewer

__all__ = ["ViewerData", "read_viewer_data", "encode_frame", "render_page", "write_viewer"]
