"""Stopping a real `granfrag run` process with SIGTERM and with SIGINT (as a batch scheduler or a
user would): the process ends promptly with 143 or 130 (and within seconds of its last output), run.json and results.h5 say
"terminated"/"interrupted" alike, the breaks table, figures and a loadable checkpoint are there.

The SIGINT case starts the process with SIGINT ignored, as a shell does for a job started with
``&`` from a script; granfrag must still stop on it.
"""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import h5py
import pytest

import granfrag as gf
from scenarios import TINY_BED

LONG = 'title = "long"\n' + TINY_BED + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 2.0]]
[run]
duration = 5e-3
[output]
interval = 1e-5
frame_interval = 5e-5
snapshot_times = [0.0]
"""


def _start(tmp_path, ignore_sigint=False, figures=True):
    outputs = '' if figures else 'outputs = ["hdf5", "csv", "vtk"]\n'
    (tmp_path / "long.toml").write_text(LONG + outputs)
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    proc = subprocess.Popen([sys.executable, "-m", "granfrag.cli", "run", "long.toml", "-o", "out",
                             "-q"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=pre)
    deadline = time.time() + 120
    while not (tmp_path / "out" / "frames" / "bed_00001.vtp").exists():
        assert proc.poll() is None, proc.communicate()[0]
        assert time.time() < deadline, "the run never reached its second frame"
        time.sleep(0.2)
    return proc


@pytest.mark.parametrize("sig, status, code", [(signal.SIGTERM, "terminated", 143),
                                               (signal.SIGINT, "interrupted", 130)])
def test_stop_signal(tmp_path, sig, status, code):
    proc = _start(tmp_path, ignore_sigint=sig == signal.SIGINT, figures=sig == signal.SIGTERM)
    sent = time.time()
    proc.send_signal(sig)
    output, _ = proc.communicate(timeout=120)
    ended = time.time()
    waited = ended - sent
    assert proc.returncode == code, output
    assert waited < 60, f"{waited:.1f} s from the signal to the end of the process"
    out = tmp_path / "out"
    lag = ended - (out / "run.json").stat().st_mtime
    assert lag < 10.0, f"the process lived {lag:.1f} s after its last output"  # os._exit
    info = json.loads((out / "run.json").read_text())
    with h5py.File(out / "results.h5") as f:
        assert f.attrs["status"] == info["status"] == status
        assert "breaks" in f and len(f["series/time"]) >= 5
    assert "granfrag resume" in info["message"] and "granfrag resume" in output
    if sig == signal.SIGTERM:  # the figures are drawn after a stop (left out of the SIGINT run)
        assert (out / "figures" / "load_piston.png").stat().st_size > 0
    sim = gf.Simulation.load(out / "checkpoint.h5")
    assert sim.time == pytest.approx(info["simulated_time_s"]) and sim.time >= 5e-5
    assert not list(out.rglob("*.tmp"))


def test_kill_leaves_every_file_whole(tmp_path):
    """kill -9 in the middle of the run (just after the second frame, while the next samples and
    frames are being written): every output file left is complete and readable (results.h5 and
    run.json still say "running"); only temporary files may be left beside them."""
    import xml.etree.ElementTree as ET

    from granfrag.io.csv import read_csv

    proc = _start(tmp_path, figures=False)
    time.sleep(0.7)
    proc.kill()
    proc.communicate(timeout=60)
    out = tmp_path / "out"
    files = [p for p in out.rglob("*") if p.is_file() and not p.name.endswith(".tmp")]
    assert {"results.h5", "run.json", "timeseries.csv", "bed.pvd"} <= {p.name for p in files}
    for p in files:
        if p.suffix == ".h5":
            with h5py.File(p) as f:
                assert f.attrs["status"] == "running" and len(f["frames"]) >= 2
                f.visititems(lambda name, obj: obj[()] if isinstance(obj, h5py.Dataset) else None)
        elif p.suffix == ".json":
            assert json.loads(p.read_text())["status"] == "running"
        elif p.suffix == ".csv":
            header, rows = read_csv(p)
            assert rows and all(len(r) == len(header) for r in rows)
        elif p.suffix in (".vtp", ".pvd"):
            ET.parse(p)
        elif p.suffix == ".png":
            assert p.read_bytes()[-8:] == b"IEND\xaeB`\x82"


def test_stop_during_the_figures_keeps_the_files_agreeing(tmp_path, monkeypatch):
    """A second Ctrl-C while the figures are drawn (the first one set the flag): the run had
    finished, so run.json and results.h5 both say "finished", run.json says the figures were cut
    short, and the exit status is 130."""
    from typer.testing import CliRunner

    from granfrag.cli import app
    from granfrag.io.recorder import Recorder

    def figures(self):
        self.stop.request("SIGINT")
        raise KeyboardInterrupt

    monkeypatch.setattr(Recorder, "figures", figures)
    (tmp_path / "short.toml").write_text(LONG.replace("duration = 5e-3", "duration = 2e-5"))
    res = CliRunner().invoke(app, ["run", str(tmp_path / "short.toml"), "-o",
                                   str(tmp_path / "out"), "-q"])
    assert res.exit_code == 130, res.output
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    with h5py.File(tmp_path / "out" / "results.h5") as f:
        assert f.attrs["status"] == info["status"] == "finished"
    assert "figures cut short" in info["message"] and "outputs are complete" in res.output
