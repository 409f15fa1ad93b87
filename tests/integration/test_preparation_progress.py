"""What a user sees while a bed is prepared and while the kernels first compile (issue 31): each
stage of the preparation its own phase, in order, the settling stages with the numbers of their
stop test; the compile its own phase, saying it happens once per installed version and how long
it usually takes, and nothing at all once the kernels are cached."""
import io
import sys
from pathlib import Path

from rich.console import Console
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "physics"))
from test_bed_preparation import REDUCED  # noqa: E402

from granfrag import warmup  # noqa: E402
from granfrag.cli import app  # noqa: E402
from granfrag.io.progress import ProgressDisplay  # noqa: E402

STAGES = ("separate", "drop", "compact", "settle rigid", "settle")


def test_each_stage_of_the_preparation_is_its_own_phase(tmp_path):
    """`granfrag prepare --log-interval 0` of the reduced bed (a lattice packing: no pour) prints a
    start and an end line for each stage, in the order the preparation runs them; the settling
    stages' lines show the root-mean-square speed against the rest speed, and the fraction of a
    settling stage grows from its first line to its last."""
    scenario = tmp_path / "bed.toml"
    scenario.write_text(REDUCED)
    res = CliRunner().invoke(app, ["prepare", str(scenario), "-o", str(tmp_path / "bed.h5"),
                                   "--log-interval", "0"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    starts = [lines.index(f"preparing the bed: {name}: started") for name in STAGES]
    assert starts == sorted(starts)
    for name in STAGES:
        assert any(s.startswith(f"preparing the bed: {name}: done in ") for s in lines), name
    settle = [s for s in lines if s.startswith("preparing the bed: settle rigid: ") and "%" in s]
    assert settle and all("(at rest below 0.0005)" in s for s in settle), settle
    fractions = [float(s.split(":")[2].split("%")[0]) for s in settle]
    assert fractions == sorted(fractions) and fractions[-1] > fractions[0]


def test_the_first_compile_is_its_own_phase_and_silent_once_cached(monkeypatch):
    """With the kernels cached (the suite has compiled them), ensure_kernels shows nothing and
    returns None.  Told the cache is empty, it compiles in its two worker processes (which find
    the kernels cached and finish quickly) and shows the phase, its end line included."""
    out = io.StringIO()
    display = ProgressDisplay(console=Console(file=out, width=200), terminal=False)
    warmup.warmup_system(first_forces=True).step(2)  # the kernels are cached from here on
    assert warmup.kernels_cached()
    assert warmup.ensure_kernels(display) is None and out.getvalue() == ""
    monkeypatch.setattr(warmup, "kernels_cached", lambda: False)
    seconds = warmup.ensure_kernels(display)
    text = out.getvalue()
    assert seconds is not None and seconds > 0
    assert (f"compiling the kernels (once per installed version; usually about "
            f"{warmup.USUAL_SECONDS} s on 2 cores): started") in text
    assert "compiling the kernels" in text and ": done in " in text
    monkeypatch.setenv(warmup.ENV, "0")
    assert warmup.ensure_kernels(display) is None
