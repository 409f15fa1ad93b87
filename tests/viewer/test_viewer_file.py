"""The viewer's file without a browser: ``granfrag view`` writes one page whose embedded frames
decode back to results.h5's frames within the encoding's steps (positions to half a quantum of the
box, damage to 1/510, fragments exactly), keeps every K-th frame and the last, refuses bad
arguments with one line each, serves the page and its frames from 127.0.0.1 (--serve); the
``viewer`` output is on by default and needs ``hdf5``; the page's files are package data."""
from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
import tomllib
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.analysis.damage import element_bond_counts, element_damage
from granfrag.cli import app
from granfrag.io import results_read as rr
from granfrag.scenario import OUTPUT_KINDS, ScenarioError, load_scenario
from scenarios import crushed_tiny_bed

ROOT = Path(__file__).resolve().parents[2]


def _page(path: Path) -> tuple[dict, dict[str, bytes]]:
    text = path.read_text(encoding="utf-8")
    meta = json.loads(re.search(r'<script type="application/json" id="gf-meta">(.*?)</script>',
                                text, re.S).group(1))
    blobs = {m.group(1): base64.b64decode(m.group(2)) for m in re.finditer(
        r'<script type="application/octet-stream" id="gf-blob-([\w-]+)">(.*?)</script>', text, re.S)}
    return meta, blobs


def _decode(meta: dict, blob: bytes) -> dict[str, np.ndarray]:
    out = {}
    for name in ("fragment", "position", "damage", "speed"):
        offset, dtype, count = meta["layout"][name]
        out[name] = np.frombuffer(blob, dtype=dtype, count=count, offset=offset)
    assert len(blob) == meta["layout"]["bytes"]
    return out


def test_the_embedded_frames_decode_to_the_run(run, tmp_path):
    res = CliRunner().invoke(app, ["view", str(run), "--html", str(tmp_path / "v.html"),
                                   "--every", "4", "--color", "speed"])
    assert res.exit_code == 0, res.output
    meta, blobs = _page(tmp_path / "v.html")
    h5 = run / "results.h5"
    assert meta["frame_numbers"] == [0, 4, 6]  # every 4th of 7, and the last
    assert meta["colour"] == "speed" and meta["served"] is False
    assert sorted(blobs) == ["frame-0", "frame-1", "frame-2", "grain"]
    g = rr.read_geometry(h5)
    n = len(g["element_radius"])
    lo, hi = np.array(meta["box"]["lo"]), np.array(meta["box"]["hi"])
    assert np.all(lo[:2] <= -g["cylinder_radius"]) and lo[2] <= 0 and hi[2] >= g["piston_start"]
    bonds = element_bond_counts(g["bond_i"], g["bond_j"], n)
    series = rr.read_series(h5)
    for shown, k in enumerate(meta["frame_numbers"]):
        f, d = rr.read_frame(h5, k), _decode(meta, blobs[f"frame-{shown}"])
        x = lo + d["position"].reshape(n, 3) / 65535 * (hi - lo)
        assert np.abs(x - f.x).max() <= 0.5 * (hi - lo).max() / 65535 * 1.001
        assert np.abs(d["damage"] / 255 - element_damage(f.intact_bonds, bonds)).max() <= 0.5 / 255 + 1e-12
        assert np.array_equal(d["fragment"].astype(np.int64) - 1, f.fragment)
        speed = np.minimum(np.linalg.norm(f.v, axis=1) / meta["speed_scale"], 1.0)
        assert np.abs(d["speed"] / 255 - speed).max() <= 0.5 / 255 + 1e-9
        assert meta["times"][shown] == rr.frame_times(h5)[k]
        assert meta["piston_z"][shown] == pytest.approx(
            np.interp(meta["times"][shown], series["time"], series["piston_z"]), abs=1e-12)
    grain = np.frombuffer(blobs["grain"], dtype=meta["layout"]["fragment"][1])
    assert np.array_equal(np.unique(grain), np.arange(4)) and len(grain) == n
    # the curves: every sample of the series, in SI units
    curves = {c["key"]: c["values"] for c in meta["curves"]["columns"]}
    assert meta["curves"]["time"] == pytest.approx(series["time"].tolist())
    assert curves["broken_bonds"] == pytest.approx(series["broken_bonds"].tolist())
    assert "load" not in curves  # a velocity drive has no load column (all NaN)
    # the size: the frames (base64) and the page's own text
    size = (tmp_path / "v.html").stat().st_size
    frames = 4 / 3 * (len(blobs) - 1) * meta["layout"]["bytes"]
    assert frames < size < frames + 120_000


def test_the_run_writes_the_viewer_by_default(run):
    assert "viewer" in OUTPUT_KINDS
    info = json.loads((run / "run.json").read_text())
    assert info["viewer"] == "viewer.html" and info["viewer_bytes"] == (run / "viewer.html").stat().st_size
    meta, blobs = _page(run / "viewer.html")
    assert meta["frame_numbers"] == list(range(rr.frame_count(run / "results.h5")))


def test_a_run_keeps_its_page_small_by_showing_fewer_frames(run):
    """every_for_size: the frames that fit in the size, the last one always kept."""
    from granfrag.viz.viewer.encode import every_for_size, frame_layout, shown_frames

    per_frame = 4 / 3 * frame_layout(52, "<u2")["bytes"]
    assert every_for_size(run / "results.h5", 100e6) == 1
    assert every_for_size(run / "results.h5", 7.5 * per_frame) == 1  # all 7 fit
    assert every_for_size(run / "results.h5", 4.5 * per_frame) == 2  # 4 fit: 0, 2, 4, 6
    assert shown_frames(7, 2) == [0, 2, 4, 6]
    assert every_for_size(run / "results.h5", 3.5 * per_frame) == 3  # 3 fit: 0, 3, 6
    assert shown_frames(7, every_for_size(run / "results.h5", 1.0)) == [0, 6]  # the ends at least
    assert json.loads((run / "run.json").read_text())["viewer_every"] == 1


def test_a_run_with_its_viewer_can_be_overwritten(run):
    """viewer.html is one of a run's files: ``granfrag run --overwrite`` may clear the folder."""
    from granfrag.io.outdir import foreign_files

    assert (run / "viewer.html").exists() and foreign_files(run) == []


def test_the_viewer_output_needs_hdf5(tmp_path):
    (tmp_path / "s.toml").write_text(crushed_tiny_bed(output='outputs = ["csv", "viewer"]'))
    with pytest.raises(ScenarioError) as e:
        load_scenario(tmp_path / "s.toml")
    assert "output.outputs" in str(e.value) and '"viewer" is written from results.h5' in str(e.value)


def test_bad_arguments_are_refused_one_line_each(run, tmp_path):
    res = CliRunner().invoke(app, ["view", str(tmp_path), "--every", "0", "--color", "red"])
    assert res.exit_code == 2
    out = res.output
    assert "holds no results.h5" in out and "--color = 'red': must be one of damage, fragment, grain, speed" in out
    assert "--every = 0: must be a whole number >= 1" in out
    assert not (tmp_path / "viewer.html").exists()


def test_the_cli_serves_the_page_and_frames(run):
    proc = subprocess.Popen([sys.executable, "-m", "granfrag", "view", str(run), "--serve", "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = proc.stdout.readline()
        url = re.search(r"http://127\.0\.0\.1:\d+/", line).group(0)
        page = urllib.request.urlopen(url, timeout=30).read().decode()
        meta = json.loads(re.search(r'id="gf-meta">(.*?)</script>', page, re.S).group(1))
        assert meta["served"] is True and 'type="application/octet-stream"' not in page
        frame = urllib.request.urlopen(url + "data/frame-6", timeout=30).read()
        assert len(frame) == meta["layout"]["bytes"]
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(url + "data/frame-7", timeout=30)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_the_page_files_are_package_data():
    """A non-editable install ships every file of the page (pyproject's package-data patterns)."""
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"]["granfrag.viz.viewer"]
    folder = ROOT / "src/granfrag/viz/viewer"
    assets = [p for p in folder.iterdir() if p.is_file() and p.suffix != ".py"]
    assert {p.suffix for p in assets} == {".html", ".js", ".css"}
    assert all(any(p.match(pat) for pat in patterns) for p in assets)
    from granfrag.viz.viewer.page import SCRIPTS

    assert set(SCRIPTS) == {p.name for p in assets if p.suffix == ".js"}
