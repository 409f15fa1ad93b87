"""The package's layers import one way only (docs/architecture.md), and no modules import in a circle.

    physics (laws) <- engine (state, kernels, loop) <- geometry, analysis, protocols <- scenario
    <- io, viz, studies <- cli <- granfrag (the top-level names)

Every ``import`` statement of every module is read from its source (those inside functions too, which
Python runs late but which still tie the layers), so a lazy import that runs against the layers fails
here as surely as one at the top of a file.  There are no exceptions (the deprecated re-exports that
were went with issue 28).
"""
from __future__ import annotations

import ast
from pathlib import Path

import granfrag

PACKAGE = Path(granfrag.__file__).resolve().parent

#: Layer of each top-level module or sub-package; a module may import only its own layer or lower.
LAYERS = {
    "_version": 0, "atomic": 0, "cache_files": 0, "diskspace": 0, "kernel_cache": 0, "threads": 0,
    "physics": 0,
    "engine": 1,
    "geometry": 2, "analysis": 2, "protocols": 2,
    "scenario": 3,
    "io": 4, "viz": 4, "studies": 4, "lab": 4, "warmup": 4,
    "cli": 5,
    "__init__": 6, "__main__": 6,
}

#: No module of the package is longer than this (issue 28: small modules with one job each).
MAX_LINES = 450


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_package(name: str) -> bool:
    return (PACKAGE.parent / Path(*name.split(".")) / "__init__.py").exists()


def _imports(path: Path) -> list[tuple[str, int]]:
    """(imported granfrag module, line) for every import in ``path``."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    source = path.read_text()
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                root = ".".join(base + ([node.module] if node.module else []))
            else:
                root = node.module or ""
            # "from X import Y" imports the module X.Y when Y is one, else X
            targets = []
            for alias in node.names:
                sub = f"{root}.{alias.name}"
                is_module = (PACKAGE.parent / Path(*sub.split("."))).with_suffix(".py").exists() \
                    or _is_package(sub)
                targets.append(sub if is_module else root)
        else:
            continue
        found += [(t, node.lineno) for t in targets if t.split(".")[0] == "granfrag"]
    return found


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS["__init__"] if len(parts) == 1 else LAYERS[parts[1]]


def _graph() -> dict[str, list[tuple[str, int]]]:
    return {_module_name(p): _imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_module_has_a_layer():
    unknown = {m.split(".")[1] for m in _graph() if "." in m} - set(LAYERS)
    assert not unknown, f"add these to LAYERS (and docs/architecture.md): {sorted(unknown)}"


def test_imports_run_down_the_layers():
    wrong = []
    for module, imports in _graph().items():
        for target, line in imports:
            if _layer(target) > _layer(module):
                wrong.append(f"{module}:{line} imports {target}")
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_engine_knows_nothing_above_it():
    """The engine imports only physics, its own modules and libraries (DESIGN.md, issue 8)."""
    above = ("granfrag.scenario", "granfrag.analysis", "granfrag.io",
             "granfrag.viz", "granfrag.geometry", "granfrag.cli", "granfrag.studies",
             "granfrag.protocols")
    hits = [f"{m}:{line} imports {t}" for m, imports in _graph().items()
            if m.startswith("granfrag.engine") for t, line in imports if t.startswith(above)
            or t == "granfrag"]
    assert not hits, "\n".join(hits)


def test_no_import_cycles():
    """Tarjan's strongly connected components over all imports: none larger than one module, and no
    module importing itself."""
    graph = {m: sorted({t for t, _ in imps if t != m}) for m, imps in _graph().items()}
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, []):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_a_wrong_import(tmp_path):
    """The checker is not blind: an engine module importing the scenario layer is reported."""
    fake = tmp_path / "granfrag"
    (fake / "engine").mkdir(parents=True)
    (fake / "scenario").mkdir()
    (fake / "__init__.py").write_text("")
    (fake / "engine" / "__init__.py").write_text("")
    (fake / "scenario" / "__init__.py").write_text("")
    (fake / "scenario" / "schema.py").write_text("X = 1\n")
    (fake / "engine" / "loop.py").write_text("def f():\n    from ..scenario import schema\n")
    globals()["PACKAGE"] = fake
    try:
        imports = _imports(fake / "engine" / "loop.py")
        assert imports == [("granfrag.scenario.schema", 2)]
        assert _layer(imports[0][0]) > _layer("granfrag.engine.loop")
    finally:
        globals()["PACKAGE"] = Path(granfrag.__file__).resolve().parent


def test_no_module_is_long():
    long = {str(p.relative_to(PACKAGE)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_nothing_is_imported_by_a_computed_name():
    """No ``importlib`` or ``__import__`` in the package: every import is a statement this test
    (and a reader) can see, and no file or setting names a module to load."""
    hits = []
    for p in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(p.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            elif isinstance(node, ast.Name) and node.id == "__import__":
                names = ["__import__"]
            if any(n.split(".")[0] in ("importlib", "__import__") for n in names):
                hits.append(f"{p.relative_to(PACKAGE)}:{node.lineno}")
    assert not hits, hits
