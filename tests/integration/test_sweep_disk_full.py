"""`granfrag sweep` on a disk that fills (issue 29): the study stops cleanly with exit status 4 and
one plain line, study.csv holds exactly the runs ended before, and the same command carries on
once space is freed.

The disk fills as soon as the first run has ended (its fragments.csv, its last file, written):
from then on the file system of the study's folder shows 100 bytes free to the workers (a preload patches
``granfrag.diskspace.free_bytes`` in each worker process: the runs' writes are checked against it,
as against a real full disk), so the next run stops "disk full" at its first write.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

from granfrag.studies.table import read_table
from scenarios import crushed_tiny_bed

BASE = crushed_tiny_bed(12.0, seed=1, title="tiny sweep", duration="4e-4",
                        output='interval = 2.5e-5\noutputs = ["csv"]')
STUDY = """
title = "2 x 2"
scenario = "base.toml"
seeds = 2
first_seed = 3
[axes]
"grains.R_over_r" = [3, 4]
"""
FULL = '''
import os
import granfrag.diskspace as diskspace

real = getattr(diskspace, "real_free_bytes", diskspace.free_bytes)
diskspace.real_free_bytes = real
out = os.environ["GRANFRAG_FULL_DIR"]


def free_bytes(path):
    runs = os.path.join(out, "runs")
    full = os.path.isdir(runs) and any(os.path.exists(os.path.join(runs, r, "fragments.csv"))
                                       for r in os.listdir(runs))
    return 100 if full and os.path.abspath(path).startswith(out) else real(path)


diskspace.free_bytes = free_bytes
'''
GUARD = 300


def test_a_full_disk_stops_the_study_and_the_same_command_carries_on(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(STUDY)
    (tmp_path / "full.py").write_text(FULL)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "granfrag.cli", "sweep", str(tmp_path / "s.toml"), "-o", str(out),
           "--workers", "1"]
    env = dict(os.environ, GRANFRAG_FULL_DIR=str(out),
               DASK_DISTRIBUTED__WORKER__PRELOAD=json.dumps([str(tmp_path / "full.py")]))
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=GUARD)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("stopped, the disk")]
    assert len(lines) == 1, proc.stderr
    assert "disk full: cannot write" in lines[0] and "100 bytes free there" in lines[0], lines[0]
    assert "rerun the same command" in lines[0]
    _, rows = read_table(out / "study.csv")
    assert len(rows) == 1 and rows[0]["status"] == "finished"  # the disk-full run has no row
    assert not (out / "study.md").exists()
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=GUARD)
    assert again.returncode == 0, again.stdout + again.stderr
    _, rows2 = read_table(out / "study.csv")
    assert len(rows2) == 4 and all(r["status"] == "finished" for r in rows2)
    assert [r for r in rows2 if r["run"] == rows[0]["run"]] == rows  # kept as it was
    assert (out / "study.md").is_file()
