"""The operation sets of grasp_common.arrays and the float versions of core methods.

FLOAT_OPS must compute what the module's dual functions compute on scalars, DUAL_OPS is
those functions, and a method compiled by float_methods must return what the method as
written returns with FLOAT_OPS, to the bit (signed zeros, NaN, infinities, the result's
type), evaluating each operand once and in the same order.
"""

from __future__ import annotations

import itertools
import math
import traceback

import numpy as np
import pytest

from grasp_common import arrays
from grasp_common.arrays import DUAL_OPS, FLOAT_OPS, float_methods, ops

NAN, INF = math.nan, math.inf
SCALARS = (0.0, -0.0, 1.5, -2.25, 3, True, False, NAN, INF, -INF, np.float64(0.5))


def same(a, b) -> bool:
    """Bit-equal scalars of the same type (NaN equals NaN, 0.0 differs from -0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or (
            a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
        )
    return a == b


def test_ops_picks_the_float_set_for_none_and_the_dual_set_for_arrays():
    assert ops(None) is FLOAT_OPS
    assert ops(1) is ops(1000) is DUAL_OPS
    assert all(getattr(DUAL_OPS, name) is getattr(arrays, name) for name in arrays.Ops.__slots__)


@pytest.mark.parametrize("name", [n for n in arrays.Ops.__slots__ if n != "take"])
def test_float_ops_equal_the_dual_functions_on_scalars(name):
    dual, fast = getattr(arrays, name), getattr(FLOAT_OPS, name)
    arity = {"where": 3, "clamp": 3, "maximum": 2, "minimum": 2, "finite_or": 2}.get(name, 1)
    checked = 0
    for args in itertools.product(SCALARS, repeat=arity):
        if name == "clamp" and not args[1] <= args[2]:
            continue  # clamp needs lo <= hi
        try:
            expected = dual(*args)
        except (ValueError, OverflowError, TypeError) as e:  # raised alike by both
            with pytest.raises(type(e)):
                fast(*args)
            continue
        assert same(fast(*args), expected), (name, args)
        checked += 1
    assert checked > 0


def test_take_on_floats():
    assert FLOAT_OPS.take(2.0, True) == arrays.take(2.0, True) == [2.0]
    assert FLOAT_OPS.take(2.0, False) == arrays.take(2.0, False) == []


class _Core:
    """A method with every inlined operation, nested, with operands that count their use."""

    def __init__(self, n: int | None) -> None:
        self._op = ops(n)
        self.calls: list[str] = []
        float_methods(self, n, "step")

    def f(self, tag: str, x):
        self.calls.append(tag)
        return x

    def step(self, c, a, b, lo, hi):
        op, f = self._op, self.f
        w = op.where(c, f("wa", a) * 2.0, b)
        mx = op.maximum(f("ma", a), f("mb", b))
        mn = op.minimum(a, f("nb", b))
        cl = op.clamp(f("cx", a + b), f("cl", lo), f("ch", hi))
        nested = op.clamp(op.maximum(a, op.where(op.not_(c), b, a)), lo, hi)
        flags = (op.not_(c), op.isnan(f("in", a - b)), op.any_(c), op.all_(a > b), op.isfinite(a))
        if op.isfinite(a):
            flags += (op.rint(a * 0.5),)
        logic = (a > b) & c | (a != a) & op.not_(c)
        logic |= f("lg", b) > 0.0
        flags += (logic,)
        return w, mx, mn, cl, nested, op.copy(a), flags, op.finite_or(f("fa", a), b), op.cos(0.0)


def test_float_methods_installs_a_compiled_method_in_scalar_mode_only():
    scalar, array = _Core(None), _Core(3)
    assert "step" in vars(scalar) and "step" not in vars(array)
    assert scalar.step.__func__ is not _Core.step
    assert scalar.step.__doc__ == _Core.step.__doc__


def test_a_float_method_equals_the_method_as_written_and_evaluates_operands_once():
    values = (0.0, -0.0, 1.0, -3.5, NAN, INF, -INF)
    bounds = ((0.0, 1.0), (-0.0, 0.0), (-INF, INF), (2.0, 2.0))
    fast, slow = _Core(None), _Core(None)
    slow_step = _Core.step.__get__(slow)  # the method as written, on FLOAT_OPS
    for c, a, b, (lo, hi) in itertools.product((True, False), values, values, bounds):
        fast.calls.clear()
        slow.calls.clear()
        got, expected = fast.step(c, a, b, lo, hi), slow_step(c, a, b, lo, hi)
        flat_got, flat_expected = (
            got[:6] + got[6] + got[7:],
            expected[:6] + expected[6] + expected[7:],
        )
        for g, e in zip(flat_got, flat_expected, strict=True):
            assert same(g, e), (c, a, b, lo, hi, got, expected)
        # every operand once, in the same order; what where, clamp and | do not need, never
        expected_calls = [t for t in slow.calls if not (t == "wa" and not c)]
        clamp_hi_used = not (a + b < lo)  # hi is only read when x is not below lo
        if not clamp_hi_used:
            expected_calls.remove("ch")
        if (a > b and c) or (a != a and not c):  # logic |= ... reads nothing more
            expected_calls.remove("lg")
        assert fast.calls == expected_calls, (c, a, b, lo, hi)


def test_a_float_method_raises_at_the_lines_of_its_source():
    core = _Core(None)
    with pytest.raises(TypeError) as info:
        core.step(True, "text", 1.0, 0.0, 1.0)  # "text" * 2.0 fails on its line
    frame = traceback.extract_tb(info.tb)[-1]
    assert frame.filename == __file__
    assert 'f("wa", a) * 2.0' in frame.line


def test_methods_without_inlined_operations_or_source_stay_as_they_are():
    class Plain:
        def step(self, x):
            return (x & 1) | 2  # no op.NAME call: & and | stay bitwise

    namespace: dict = {}
    exec(
        "class NoSource:\n    def step(self, x):\n        op = self._op\n        return x",
        namespace,
    )
    plain, no_source = Plain(), namespace["NoSource"]()
    float_methods(plain, None, "step")
    float_methods(no_source, None, "step")
    assert "step" not in vars(plain) and "step" not in vars(no_source)
    assert plain.step(5) == 3


class _Decorated:
    def __init__(self) -> None:
        self._op = FLOAT_OPS
        float_methods(self, None, "step")

    @arrays.compiled_for_floats
    def step(
        self,
        x,  # a signature over several lines, a closing bracket at the def's indentation
    ):
        op = self._op
        return op.where(x > 0.0, x, op.maximum(-x, 0.5))


def test_a_decorated_method_is_compiled_at_its_definition_and_bound_as_its_float_version():
    assert arrays._float_version.cache_info().currsize > 0
    core = _Decorated()
    assert "step" in vars(core)
    for x in (2.0, -3.0, -0.25, 0.0, NAN):
        assert same(core.step(x), _Decorated.step(core, x))
