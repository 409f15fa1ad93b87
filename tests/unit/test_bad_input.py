"""A corpus of malformed scenarios: each is refused with exit status 2 and a short plain line
naming the key, before any work starts, and nothing is written.

"Before any work" is checked on what the command does, never on the clock (a cold numba cache or
a busy machine makes any time limit wrong): the scenario loader refuses the file, so the command
calls none of its later steps (derived quantities, packing, output-folder check, building the
bed), no Simulation is made, the Python allocations stay far below what the astronomic sizes
would need, and the folder holds the same files.  A real process must also run no numba kernel at
all (in a fresh process every kernel's first call goes through numba's dispatcher compile path,
cached or not, so a spy there sees any kernel run).

Every case runs through ``granfrag validate`` (CliRunner, in process); a few run through
``granfrag run`` too (the output folder must not appear), and a handful through a real process.
The cases cover wrong types, out-of-range and non-finite values, impossible geometry, files that
are missing, empty, binary, not UTF-8 or malformed, magnitudes that overflow or would need
billions of elements, and huge strings (which must not be echoed in full).
"""
from __future__ import annotations

import copy
import math
import subprocess
import sys
import tracemalloc

import pytest
from typer.testing import CliRunner

import granfrag.engine.simulation
import granfrag.io.outdir
import granfrag.scenario
from granfrag.cli import app

BASE = {
    "title": "bad input",
    "material": {"young_modulus": 1e9, "poisson_ratio": 0.2, "density": 2500.0},
    "bond": {"stiffness": "elastic", "tensile_strength": 12.0, "compressive_strength": 36.0,
             "cohesion": 18.0},
    "grains": {"count": 4, "radius": 3e-3, "element_radius": 1e-3},
    "packing": {"kind": "lattice"},
    "container": {"diameter": 14e-3},
    "piston": {"mass": 0.01, "drive": "velocity", "table": [[0.0, 10.0]]},
    "run": {"duration": 3e-4},
}
HUGE = "x" * 1_000_000


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)


def to_toml(data: dict) -> str:
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, body in data.items():
        if isinstance(body, dict):
            lines.append(f"[{table}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in body.items()]
    return "\n".join(lines) + "\n"


def edit(**changes):
    """BASE with dotted keys set (``grains__count=...``); a value None removes the key."""
    data = copy.deepcopy(BASE)
    for dotted, value in changes.items():
        *tables, key = dotted.split("__")
        d = data
        for t in tables:
            d = d.setdefault(t, {})
        if value is None:
            d.pop(key, None)
        else:
            d[key] = value
    return to_toml(data).encode()


#: (case id, scenario bytes or None for no file, extra files {name: bytes}, text the message names)
CASES = [
    # wrong types
    ("young_modulus_text", edit(material__young_modulus="hard"), {}, "material.young_modulus"),
    ("count_float", edit(grains__count=4.5), {}, "grains.count"),
    ("count_bool", edit(grains__count=True), {}, "grains.count"),
    ("duration_text", edit(run__duration="1 s"), {}, "run.duration"),
    ("rate_dependent_text", edit(bond__rate_dependent="yes"), {}, "bond.rate_dependent"),
    ("outputs_not_list", edit(output__outputs="csv"), {}, "output.outputs"),
    ("outputs_unknown", edit(output__outputs=["png"]), {}, "output.outputs"),
    ("gravity_two", edit(run__gravity=[0.0, 0.0]), {}, "run.gravity"),
    ("table_text", edit(piston__table="x"), {}, "piston.table"),
    ("lattice_unknown", edit(grains__lattice="bcc"), {}, "grains.lattice"),
    ("unknown_table_key", edit(grains__colour="red"), {}, "grains.colour"),
    ("unknown_top_key", edit(colour="red"), {}, "colour"),
    # out of range
    ("poisson_half", edit(material__poisson_ratio=0.5), {}, "material.poisson_ratio"),
    ("density_negative", edit(material__density=-1.0), {}, "material.density"),
    ("count_zero", edit(grains__count=0), {}, "grains.count"),
    ("restitution_zero", edit(contact__restitution=0.0), {}, "contact.restitution"),
    ("damping_one", edit(run__local_damping=1.0), {}, "run.local_damping"),
    ("threads_negative", edit(run__threads=-1), {}, "run.threads"),
    ("fraction_high", edit(packing__fraction=0.9), {}, "packing.fraction"),
    ("table_decreasing", edit(piston__table=[[1e-4, 1.0], [0.0, 2.0]]), {}, "piston.table"),
    ("table_row_three", edit(piston__table=[[0.0, 1.0, 2.0]]), {}, "piston.table"),
    # non-finite
    ("young_modulus_inf", edit(material__young_modulus=math.inf), {}, "material.young_modulus"),
    ("duration_nan", edit(run__duration=math.nan), {}, "run.duration"),
    ("radius_inf", edit(grains__radius=math.inf), {}, "grains.radius"),
    ("table_nan", edit(piston__table=[[0.0, math.nan]]), {}, "piston.table"),
    ("dt_inf", edit(run__dt=math.inf), {}, "run.dt"),
    # impossible geometry
    ("element_as_big_as_grain", edit(grains__element_radius=3e-3), {}, "grains.element_radius"),
    ("cylinder_too_narrow", edit(container__diameter=5e-3), {}, "container.diameter"),
    ("random_region_too_low", edit(packing__kind="random", packing__height=1e-3), {},
     "packing.height"),
    ("random_too_many", edit(packing__kind="random", grains__count=400, packing__height=7e-3), {},
     "packing.height"),
    # extreme magnitudes
    ("count_astronomic_lattice", edit(grains__count=10 ** 15), {}, "grains.count"),
    ("count_astronomic_random", edit(grains__count=2 ** 62, packing__kind="random"), {},
     "grains.count"),
    ("count_beyond_int64", edit(grains__count=2 ** 63 - 1, packing__kind="poured"), {},
     "grains.count"),
    ("element_radius_tiny", edit(grains__element_radius=1e-9), {}, "grains.element_radius"),
    ("young_modulus_huge", edit(material__young_modulus=1e300), {}, "material.young_modulus"),
    ("density_tiny", edit(material__density=1e-300), {}, "material.density"),
    ("steps_astronomic", edit(material__young_modulus=1e15, material__density=1e-3,
                              run__duration=1e6), {}, "run.duration"),
    ("settle_astronomic", edit(packing__kind="poured", packing__settle_time=1e6,
                               material__young_modulus=1e15, material__density=1e-3), {},
     "packing.settle_time"),
    ("gravity_huge", edit(run__gravity=[0.0, 0.0, -1e300]), {}, "run.gravity"),
    ("duration_huge", edit(run__duration=1e300), {}, "run.duration"),
    ("lengths_huge", edit(grains__radius=1e300, grains__element_radius=3e299,
                          container__diameter=1e301), {}, "grains.radius"),
    ("lengths_tiny", edit(grains__radius=3e-300, grains__element_radius=1e-300,
                          container__diameter=1.4e-299), {}, "grains.radius"),
    ("interval_tiny", edit(output__interval=1e-300), {}, "output.interval"),
    ("interval_below_dt", edit(output__interval=1e-8), {}, "output.interval"),
    ("interval_too_many", edit(output__interval=1e-12), {}, "output.interval"),
    ("history_too_big", edit(grains__count=200_000, grains__element_radius=3e-3 / 1.2,
                             container__diameter=1.0, run__duration=3e-2, output__interval=1e-6), {},
     "output.interval"),
    ("checkpoint_below_interval", edit(output__checkpoint_interval=1e-9), {},
     "output.checkpoint_interval"),
    ("piston_mass_subnormal", edit(piston__mass=1e-320), {}, "piston.mass"),
    ("strength_huge", edit(bond__tensile_strength=1e308), {}, "bond.tensile_strength"),
    ("gap_huge", edit(packing__gap=1e300), {}, "packing.gap"),
    ("piston_gap_huge", edit(piston__gap=1e300), {}, "piston.gap"),
    ("skin_huge", edit(run__skin=1e300), {}, "run.skin"),
    ("snapshots_many", edit(output__snapshot_times=[0.0] * 100_000), {}, "output.snapshot_times"),
    ("velocity_huge", edit(piston__table=[[0.0, 1e300]]), {}, "piston.table"),
    # huge strings
    ("lattice_huge", edit(grains__lattice=HUGE), {}, "grains.lattice"),
    ("key_huge", edit(**{"grains__" + HUGE: 1}), {}, "grains.xxxx"),
    ("file_name_huge", edit(piston__table=None, piston__file=HUGE), {}, "piston.file"),
    ("drive_huge", edit(piston__drive=HUGE), {}, "piston.drive"),
    # files
    ("scenario_missing", None, {}, "file"),
    ("scenario_empty", b"", {}, "material"),
    ("scenario_binary", bytes(range(256)) * 8, {}, "file"),
    ("scenario_not_utf8", edit(title="caf\xe9").replace(b"caf\xc3\xa9", b"caf\xe9"), {},
     "UTF-8"),
    ("scenario_malformed", b"[material\nyoung_modulus = 1e9\n", {}, "not valid TOML"),
    ("scenario_is_folder", "folder", {}, "file"),
    ("load_file_missing", edit(piston__table=None, piston__file="load.csv"), {}, "piston.file"),
    ("load_file_empty", edit(piston__table=None, piston__file="load.csv"), {"load.csv": b""},
     "piston.file"),
    ("load_file_binary", edit(piston__table=None, piston__file="load.csv"),
     {"load.csv": bytes(range(256)) * 4}, "piston.file"),
    ("load_file_not_utf8", edit(piston__table=None, piston__file="load.csv"),
     {"load.csv": b"t,v\n0,1\n# caf\xe9\n"}, "piston.file"),
    ("load_file_malformed", edit(piston__table=None, piston__file="load.csv"),
     {"load.csv": b"0,1\n1e-4,abc\n"}, "piston.file"),
    ("load_file_folder", edit(piston__table=None, piston__file="."), {}, "piston.file"),
]


def _write(tmp_path, case):
    _, text, files, _ = case
    path = tmp_path / "bad.toml"
    if text == "folder":
        path.mkdir()
    elif text is not None:
        path.write_bytes(text)
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    return path


def _check(output: str, key: str) -> None:
    assert key in output, output[:2000]
    assert len(output) < 3000, f"{len(output)} characters of message"
    assert "Traceback" not in output


#: What the commands do once the scenario is loaded, ``(module, name)`` as the CLI looks them up
#: (the loader's own checks call its own bindings): none may run for a refusal.
WORK = [(granfrag.scenario, "derived_quantities"), (granfrag.scenario, "grain_centres"),
        (granfrag.scenario, "build_simulation"), (granfrag.io.outdir, "check_output_dir")]
#: Peak of the Python allocations of a refusal [B]: the largest case (a cold compile of the
#: packing kernels of a dry random packing) takes about 30 MiB; the astronomic cases would need
#: gigabytes at the least if anything were sized by them.
PEAK_BYTES = 256 * 2 ** 20


class WorkStarted(Exception):
    """Raised by a spy: a step that must not run for a refused scenario was called."""


@pytest.fixture
def work(monkeypatch):
    """The list of the later steps called (each spy records its name and stops the command)."""
    called = []

    def spy(name):
        def step(*args, **kwargs):
            called.append(name)
            raise WorkStarted(name)
        return step

    for module, name in WORK:
        monkeypatch.setattr(module, name, spy(name))
    monkeypatch.setattr(granfrag.engine.simulation.Simulation, "__init__", spy("Simulation"))
    return called


def _invoke(args):
    """Run the CLI in process; returns (result, peak of the Python allocations [B])."""
    tracemalloc.start()
    try:
        res = CliRunner().invoke(app, args)
        return res, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def _listing(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_validate_refuses(tmp_path, case, work):
    path = _write(tmp_path, case)
    before = _listing(tmp_path)
    res, peak = _invoke(["validate", str(path)])
    assert work == [], f"refused only after {work} ran"
    assert res.exit_code == 2, res.output[:2000]
    _check(res.output, case[3])
    assert peak < PEAK_BYTES, f"{peak / 2 ** 20:.0f} MiB allocated for a refusal"
    assert _listing(tmp_path) == before


RUN_CASES = ["count_astronomic_lattice", "element_radius_tiny", "interval_tiny", "duration_huge",
             "scenario_not_utf8", "load_file_binary", "lengths_tiny", "skin_huge"]


@pytest.mark.parametrize("name", RUN_CASES)
def test_run_refuses_and_writes_nothing(tmp_path, name, work):
    case = next(c for c in CASES if c[0] == name)
    path = _write(tmp_path, case)
    before = _listing(tmp_path)
    res, peak = _invoke(["run", str(path), "-o", str(tmp_path / "out"), "-q"])
    assert work == [], f"refused only after {work} ran"
    assert res.exit_code == 2, res.output[:2000]
    _check(res.output, case[3])
    assert peak < PEAK_BYTES, f"{peak / 2 ** 20:.0f} MiB allocated for a refusal"
    assert _listing(tmp_path) == before


#: ``granfrag run`` in a fresh process (the console entry point, ``granfrag.cli.main``) with a spy
#: on numba's compile path and on the bed's build; the spies report on stderr as the process ends.
DRIVER = """
import os, sys
import numba.core.dispatcher as dispatcher
kernels, built = [], []
compile_for_args = dispatcher.Dispatcher._compile_for_args
def spy(self, *args, **kwargs):
    kernels.append(self.py_func.__qualname__)
    return compile_for_args(self, *args, **kwargs)
dispatcher.Dispatcher._compile_for_args = spy
import granfrag.scenario
build_simulation = granfrag.scenario.build_simulation
def build(*args, **kwargs):
    built.append(1)
    return build_simulation(*args, **kwargs)
granfrag.scenario.build_simulation = build
exit_now = os._exit
def report_and_exit(code):
    print(f"\\nkernels run: {kernels}; beds built: {len(built)}", file=sys.stderr, flush=True)
    exit_now(code)
os._exit = report_and_exit
from granfrag.cli import main
sys.argv[0] = "granfrag"
main()
"""


@pytest.mark.parametrize("name", ["scenario_binary", "count_astronomic_random", "lattice_huge"])
def test_process_refuses(tmp_path, name):
    case = next(c for c in CASES if c[0] == name)
    path = _write(tmp_path, case)
    # the timeout only guards against a hang; the assertions are on what the process did
    proc = subprocess.run([sys.executable, "-c", DRIVER, "run", str(path), "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2, proc.stderr[-2000:]
    report = proc.stderr.rstrip().rsplit("\n", 1)[-1]
    assert report == "kernels run: []; beds built: 0", proc.stderr[-2000:]
    _check(proc.stdout + proc.stderr.replace(report, ""), case[3])
    assert not (tmp_path / "out").exists()


def test_messages_are_plain_text(tmp_path):
    """Text that rich would turn into an emoji or a style comes out as written."""
    (tmp_path / "bad.toml").write_bytes(edit(grains__lattice=":x: [bold]b[/bold]"))
    res = CliRunner().invoke(app, ["validate", str(tmp_path / "bad.toml")])
    assert res.exit_code == 2
    assert "grains.lattice = ':x: [bold]b[/bold]'" in res.output and "\u274c" not in res.output
    (tmp_path / "ok.toml").write_bytes(edit(title=":x: [red]t[/red]"))
    res = CliRunner().invoke(app, ["validate", str(tmp_path / "ok.toml")])
    assert res.exit_code == 0 and ":x: [red]t[/red]" in res.output
