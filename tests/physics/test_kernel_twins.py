"""The sampling loop is written twice, once per model module (numba caches a loop that calls its
kernels by name, not one that takes them as arguments): the two copies must stay the same loop.
Their bodies, past the docstring and each model's own row-width check, are compared line for line."""

import ast
import inspect
import textwrap

from tether_env.physics import dumbbell, lumped_kernels


def _loop_body(fn) -> list[str]:
    src = textwrap.dedent(inspect.getsource(fn.py_func))
    func = ast.parse(src).body[0]
    body = func.body
    if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:]  # the docstring
    first = body[0]
    assert isinstance(first, ast.If) and "rows.shape[1]" in ast.unparse(first.test), \
        f"{fn.__module__}.sample_lane: the loop starts with its model's row-width check"
    return [ast.unparse(node) for node in body[1:]]


def test_the_two_sampling_loops_are_the_same_loop():
    a, b = _loop_body(dumbbell.sample_lane), _loop_body(lumped_kernels.sample_lane)
    assert len(a) > 10
    assert a == b, "dumbbell.sample_lane and lumped_kernels.sample_lane drifted apart: change both"


def test_the_twin_check_sees_a_change():
    body = _loop_body(dumbbell.sample_lane)
    changed = [line.replace("k % ctrl_every == 0", "k % ctrl_every == 1") for line in body]
    assert changed != body
