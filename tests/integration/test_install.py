"""`pip install .` (not editable) into a clean virtual environment gives a working granfrag.

The package is built and installed as a user would, outside the Makefile, into a fresh venv (no
system site packages); only its dependencies, which pip would fetch from the package index, are
lent from the environment running the tests (a path file), so that the test needs neither the
network for them nor minutes.  The installed package must hold every module of the source tree,
run from a folder outside the checkout (``granfrag`` and ``python -m granfrag``), read every
example scenario with the files it names (a study's base scenario, the lab's targets) found next
to it, and report where its kernels are cached.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import venv
from pathlib import Path

import numpy
import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "src" / "granfrag"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    base = tmp_path_factory.mktemp("install")
    env_dir = base / "venv"
    venv.EnvBuilder(with_pip=True, system_site_packages=False, clear=True).create(env_dir)
    python = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], capture_output=True, text=True,
                               check=True).stdout.strip())
    # the dependencies only, not granfrag: the folder that holds numpy, and nothing more
    (site / "_granfrag_test_deps.pth").write_text(str(Path(numpy.__file__).resolve().parents[1]))
    res = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps",
                          "--disable-pip-version-check", str(ROOT)], capture_output=True,
                         text=True, env=_clean_environment())
    if res.returncode != 0 and "Could not find a version" in res.stderr + res.stdout:
        pytest.skip("no package index reachable for the build backend (setuptools)")
    assert res.returncode == 0, res.stderr[-3000:]
    work = base / "elsewhere"  # a folder outside the checkout, with a copy of the examples
    shutil.copytree(ROOT / "examples", work / "examples")
    return env_dir, site, work


def _clean_environment() -> dict:
    """The environment without what would point Python at the checkout or at other packages."""
    return {k: v for k, v in os.environ.items()
            if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "NUMBA_CACHE_DIR")}


def _run(env_dir, work, *args):
    return subprocess.run([str(env_dir / "bin" / args[0]), *args[1:]], cwd=work,
                          capture_output=True, text=True, timeout=600, env=_clean_environment())


def test_the_installed_package_is_complete_and_not_the_checkout(installed):
    env_dir, site, work = installed
    res = _run(env_dir, work, "python", "-c", "import granfrag; print(granfrag.__file__)")
    assert res.returncode == 0, res.stderr
    package = Path(res.stdout.strip()).parent
    assert package == site / "granfrag"  # a copy in the venv, not the source tree
    want = {p.relative_to(SOURCE) for p in SOURCE.rglob("*.py") if "__pycache__" not in p.parts}
    have = {p.relative_to(package) for p in package.rglob("*.py") if "__pycache__" not in p.parts}
    assert want - have == set(), sorted(map(str, want - have))
    assert len(want) > 100  # the whole tree was compared


def test_granfrag_and_python_m_granfrag_run(installed):
    env_dir, _, work = installed
    from granfrag import __version__

    for command in (("granfrag", "--version"), ("python", "-m", "granfrag", "--version")):
        res = _run(env_dir, work, *command)
        assert res.returncode == 0, res.stderr
        assert res.stdout.strip() == f"granfrag {__version__}"
    info = _run(env_dir, work, "granfrag", "info")
    assert info.returncode == 0, info.stderr
    from granfrag.kernel_cache import folder_name

    # the installed sources are the checkout's: the same kernel fingerprint
    assert folder_name() in info.stdout, info.stdout


def test_every_example_is_read_with_the_files_it_names(installed):
    """Every scenario of examples/ validates; each study is read with its base scenario (named
    relative to the study file) and each targets file with its own keys, in the copy outside
    the checkout."""
    env_dir, _, work = installed
    scenarios, studies, targets = [], [], []
    for path in sorted((work / "examples").glob("*.toml")):
        text = path.read_text()
        if path.name.startswith("targets"):
            targets.append(path)
        elif "scenario =" in text:
            studies.append(path)
        else:
            scenarios.append(path)
    assert len(scenarios) >= 4 and studies and targets
    for path in scenarios:
        res = _run(env_dir, work, "granfrag", "validate", str(path.relative_to(work)))
        assert res.returncode == 0, (path.name, res.stdout[-2000:], res.stderr[-2000:])
    code = ("import sys\nfrom granfrag.studies.schema import load_study\n"
            "from granfrag.studies.expand import expand\nfrom granfrag.lab.targets import "
            "load_targets\nfor p in sys.argv[1:]:\n"
            "    print(p, len(expand(load_study(p))) if 'study' in p else load_targets(p))\n")
    res = _run(env_dir, work, "python", "-c", code,
               *[str(p.relative_to(work)) for p in studies + targets])
    assert res.returncode == 0, res.stderr[-3000:]
    assert len(res.stdout.strip().splitlines()) == len(studies) + len(targets)
