"""Stopping a real `granfrag run` process with SIGTERM and with SIGINT (as a batch scheduler or a
user would): the process stops before the run's end with 143 or 130 and ends at once after its
last output (``os._exit``), run.json and results.h5 say "terminated"/"interrupted" alike, the
breaks table, figures and a loadable checkpoint are there.

The SIGINT case starts the process with SIGINT ignored, as a shell does for a job started with
``&`` from a script; granfrag must still stop on it.

Nothing here depends on the machine's speed: a signal is sent once the run is seen stepping (its
second frame written), the kill once layers.csv has its first row; the time limits only turn a hang
into a failure.  That the process ends at once is shown without a clock: it is started with a
thread that never ends, which would keep an interpreter that shuts down normally alive for ever.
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
from granfrag.io.results_read import frame_count, read_attributes
from granfrag.io.swmr import open_read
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


#: Seconds after which a wait that should end counts as a hang (a failure guard, never a delay).
GUARD = 300.0
#: ``python -m granfrag.cli`` with one more, non-daemon, thread that waits for ever: a process
#: that ended through the interpreter's shutdown (instead of ``os._exit``) would wait for it.
HELD_OPEN = ("import runpy, threading\n"
             "threading.Thread(target=threading.Event().wait, name='held open').start()\n"
             "runpy.run_module('granfrag.cli', run_name='__main__', alter_sys=True)\n")


def _wait_for(proc, ready, what):
    """Poll until ``ready()``; fail if the process ends first or after GUARD seconds."""
    deadline = time.monotonic() + GUARD
    while not ready():
        assert proc.poll() is None, proc.communicate()[0]
        assert time.monotonic() < deadline, f"{what}: not seen in {GUARD:g} s"
        time.sleep(0.05)


def _end(proc):
    """The output of a process that must end by itself (killed after GUARD seconds: a failure)."""
    try:
        return proc.communicate(timeout=GUARD)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        output = proc.communicate()[0]
        pytest.fail(f"the process did not end (held open by its thread?):\n{output[-2000:]}")


def _start(tmp_path, ignore_sigint=False, figures=True):
    outputs = '' if figures else 'outputs = ["hdf5", "csv", "vtk"]\n'
    (tmp_path / "long.toml").write_text(LONG + outputs)
    pre = (lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignore_sigint else None
    proc = subprocess.Popen([sys.executable, "-c", HELD_OPEN, "run", "long.toml", "-o", "out",
                             "-q"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=pre)
    _wait_for(proc, (tmp_path / "out" / "frames" / "bed_00001.vtp").exists,
              "the run's second frame")
    return proc


@pytest.mark.parametrize("sig, status, code", [(signal.SIGTERM, "terminated", 143),
                                               (signal.SIGINT, "interrupted", 130)])
def test_stop_signal(tmp_path, sig, status, code):
    proc = _start(tmp_path, ignore_sigint=sig == signal.SIGINT, figures=sig == signal.SIGTERM)
    proc.send_signal(sig)
    output = _end(proc)  # ends although a thread holds it open: os._exit after the last output
    assert proc.returncode == code, output
    out = tmp_path / "out"
    info = json.loads((out / "run.json").read_text())
    assert 5e-5 <= info["simulated_time_s"] < 5e-3  # stopped by the signal, not by the run's end
    assert read_attributes(out / "results.h5")["status"] == info["status"] == status
    with h5py.File(out / "results.h5") as f:
        assert "breaks" in f and len(f["series/time"]) >= 5
    assert "granfrag resume" in info["message"] and "granfrag resume" in output
    if sig == signal.SIGTERM:  # the figures are drawn after a stop (left out of the SIGINT run)
        assert (out / "figures" / "load_piston.png").stat().st_size > 0
    sim = gf.Simulation.load(out / "checkpoint.h5")
    assert sim.time == pytest.approx(info["simulated_time_s"]) and sim.time >= 5e-5
    assert not list(out.rglob("*.tmp"))


def test_kill_leaves_every_file_whole(tmp_path):
    """kill -9 in the middle of the run (as soon as layers.csv shows a sixth of the duration done,
    while that frame's other files and the next samples are being written): every output file
    left is complete and readable (results.h5 and run.json still say "running"); only temporary
    files may be left beside them."""
    import xml.etree.ElementTree as ET

    from granfrag.io.csv import read_csv

    proc = _start(tmp_path, figures=False)
    out = tmp_path / "out"
    layers = out / "layers.csv"  # rewritten whole at each frame, its first row at duration / 6
    _wait_for(proc, lambda: layers.is_file() and read_csv(layers)[1], "layers.csv's first row")
    proc.kill()  # that frame's other files, or the next samples, are being written
    proc.communicate(timeout=GUARD)
    files = [p for p in out.rglob("*") if p.is_file() and not p.name.endswith(".tmp")]
    assert {"results.h5", "run.json", "timeseries.csv", "bed.pvd"} <= {p.name for p in files}
    for p in files:
        if p.suffix == ".h5":
            assert read_attributes(p)["status"] == "running" and frame_count(p) >= 2
            with open_read(p) as f:  # SWMR: also if the kill came during a flush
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
    from granfrag.io.reporters.figures import Figures

    def draw(self, moment, stop):
        self.run.stop.request("SIGINT")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figures, "draw", draw)
    (tmp_path / "short.toml").write_text(LONG.replace("duration = 5e-3", "duration = 2e-5"))
    res = CliRunner().invoke(app, ["run", str(tmp_path / "short.toml"), "-o",
                                   str(tmp_path / "out"), "-q"])
    assert res.exit_code == 130, res.output
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert read_attributes(tmp_path / "out" / "results.h5")["status"] == info["status"] == "finished"
    assert "figures cut short" in info["message"] and "outputs are complete" in res.output
