"""The force evaluation is compiled once, not once for each caller's argument types.

``integrator.advance`` (the steps, and with no step the forces at t = 0) calls
``_evaluate_forces`` twice, with a run-time ``bool`` for ``drift``.  A literal ``True``
or ``False`` has numba's type ``Literal[bool]``, not ``bool``, and would compile
``_evaluate_forces`` and the gather a second time (about 45 s of a 200 s cold start,
docs/speed.md, "Compile time").  Numba's own record of the specialisations is no help here: a
kernel loaded from the cache lists none of its callees', so the calls are read in the source."""
import ast
import inspect

from granfrag.engine import integrator


def _calls_of(function, callee):
    tree = ast.parse(inspect.getsource(function.py_func))
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name) and node.func.id == callee]


def test_no_caller_of_the_force_evaluation_passes_it_a_literal_bool():
    calls = _calls_of(integrator.advance, "_evaluate_forces")
    assert len(calls) == 2  # resuming a step, and in the loop
    assert not hasattr(integrator, "evaluate_forces")  # one caller of the passes (docs/speed.md)
    for call in calls:
        literal = [a for a in call.args if isinstance(a, ast.Constant) and isinstance(a.value, bool)]
        assert not literal, ast.unparse(call)
