"""Operations that run on Python floats for one object and on NumPy arrays for many.

A core written with these functions and Python's own operators is one implementation for
both uses: a node steps it with floats (about 0.05-0.1 us an operation), the evaluation
harness with arrays of shape ``(n,)`` (about 1 us a ufunc, shared by the n objects).

Rules for a dual-mode core:

* size ``n = None`` means scalar mode: state and outputs are Python floats and bools;
  ``n`` an int means arrays of shape ``(n,)``. Make state with :func:`full` / :func:`falses`.
* arithmetic and comparisons: Python operators (they work on both);
* booleans: ``&``, ``|`` and :func:`not_` (``~`` on a Python bool is an integer);
* no masked assignment (``x[mask] = v``): ``x = where(mask, v, x)``;
* element-wise functions from here (:func:`where`, :func:`maximum`, :func:`clamp`,
  :func:`isfinite`, :func:`cos`, ...); ``abs()`` is Python's (it works on both);
* reductions for control flow: :func:`any_`, :func:`all_`;
* random draws: :class:`Noise` (one seeded stream per object, the same numbers in both
  modes, so a scalar run equals element 0 of an array run).

Any argument that is an ``np.ndarray`` selects the NumPy path; everything else (float, int,
bool, NumPy scalars) the scalar path.

A core stepped every millisecond takes its operation set once instead (``self._op =
ops(n)``; :data:`FLOAT_OPS` for one object, these functions for arrays) and calls
``op.where(...)``, ``op.clamp(...)``, ... in its per-step method. On floats that method
runs as its float version (:func:`compiled_for_floats`, :func:`float_methods`): compiled
once from the same source with those calls written out as Python expressions and ``&``,
``|`` as ``and``, ``or``, the same numbers without the calls. Rules for such a method:
``op`` is a local bound to the core's set, ``&`` and ``|`` act on bools, and the operands
of ``op.where``, ``&`` and ``|`` have no side effects (only the taken branch is evaluated
on floats).
"""

from __future__ import annotations

import ast
import functools
import linecache
import math
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

_ND = np.ndarray

Scalar = float
Value = Any  # float | np.ndarray: what a dual-mode core computes with


def is_array(x: Any) -> bool:
    """Whether ``x`` selects the NumPy path."""
    return isinstance(x, _ND)


def full(n: int | None, value: float) -> Value:
    """Return a float state of size ``n``: ``value`` itself when ``n`` is None, else an array."""
    return float(value) if n is None else np.full(n, value, dtype=float)


def falses(n: int | None) -> Value:
    """Return a boolean state of size ``n`` (``False`` or an all-False array)."""
    return False if n is None else np.zeros(n, dtype=bool)


def values(n: int | None, seq) -> Value:
    """Per-object constants: ``float(seq[0])`` when ``n`` is None, else a float array."""
    if n is None:
        (x,) = seq
        return float(x)
    return np.asarray(seq, dtype=float).reshape(n)


def as_vector(x: Any, n: int) -> np.ndarray:
    """Return ``x`` as a float array of shape (n,).

    No copy when it already is one; a read-only view for other shapes that broadcast.
    """
    if isinstance(x, _ND):
        if x.shape == (n,) and x.dtype == np.float64:
            return x
        return np.broadcast_to(x.astype(float, copy=False), (n,))
    return np.full(n, x, dtype=float)


def as_size(x: Any, n: int | None) -> Value:
    """``x`` in the representation of size ``n`` (a float for None, an (n,) array else)."""
    if n is None:
        return float(x)
    return as_vector(x, n)


def sizer(n: int | None) -> Callable[[Any], Value]:
    """Return ``as_size(., n)`` as a function of one argument: ``float`` itself for None.

    A core keeps it (``self._size = sizer(n)``) and converts each input with one call.
    """
    if n is None:
        return float
    return functools.partial(as_vector, n=n)


def where(cond: Any, a: Any, b: Any) -> Value:
    """Return ``a`` where ``cond`` else ``b`` (``np.where`` on arrays)."""
    if isinstance(cond, _ND) or isinstance(a, _ND) or isinstance(b, _ND):
        return np.where(cond, a, b)
    return a if cond else b


def maximum(a: Any, b: Any) -> Value:
    """Element-wise maximum; NaN propagates as in ``np.maximum``."""
    if isinstance(a, _ND) or isinstance(b, _ND):
        return np.maximum(a, b)
    return a if (a >= b or a != a) else b


def minimum(a: Any, b: Any) -> Value:
    """Element-wise minimum; NaN propagates as in ``np.minimum``."""
    if isinstance(a, _ND) or isinstance(b, _ND):
        return np.minimum(a, b)
    return a if (a <= b or a != a) else b


def clamp(x: Any, lo: Any, hi: Any) -> Value:
    """``np.clip(x, lo, hi)`` for lo <= hi (NaN stays NaN), cheap on floats and small arrays."""
    if isinstance(x, _ND) or isinstance(lo, _ND) or isinstance(hi, _ND):
        return np.minimum(np.maximum(x, lo), hi)
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def not_(x: Any) -> Any:
    """Logical not (``np.logical_not`` on arrays)."""
    if isinstance(x, _ND):
        return ~x
    return not x


def any_(x: Any) -> bool:
    """Whether any element is true."""
    return bool(x.any()) if isinstance(x, _ND) else bool(x)


def all_(x: Any) -> bool:
    """Whether every element is true."""
    return bool(x.all()) if isinstance(x, _ND) else bool(x)


def isfinite(x: Any) -> Any:
    """Element-wise finiteness."""
    return np.isfinite(x) if isinstance(x, _ND) else math.isfinite(x)


def isnan(x: Any) -> Any:
    """Element-wise NaN test."""
    return np.isnan(x) if isinstance(x, _ND) else x != x


def finite_or(x: Any, fallback: Any) -> Value:
    """``x`` where it is finite, else ``fallback``."""
    if isinstance(x, _ND) or isinstance(fallback, _ND):
        return np.where(np.isfinite(x), x, fallback)
    return x if math.isfinite(x) else fallback


def sqrt(x: Any) -> Value:
    """``np.sqrt`` on arrays, ``math.sqrt`` on floats."""
    return np.sqrt(x) if isinstance(x, _ND) else math.sqrt(x)


def exp(x: Any) -> Value:
    """``np.exp`` on arrays, ``math.exp`` on floats."""
    return np.exp(x) if isinstance(x, _ND) else math.exp(x)


def sin(x: Any) -> Value:
    """``np.sin`` on arrays, ``math.sin`` on floats."""
    return np.sin(x) if isinstance(x, _ND) else math.sin(x)


def cos(x: Any) -> Value:
    """``np.cos`` on arrays, ``math.cos`` on floats."""
    return np.cos(x) if isinstance(x, _ND) else math.cos(x)


def tanh(x: Any) -> Value:
    """``np.tanh`` on arrays, ``math.tanh`` on floats."""
    return np.tanh(x) if isinstance(x, _ND) else math.tanh(x)


def sign(x: Any) -> Value:
    """-1, 0 or 1 (NaN stays NaN), as ``np.sign``."""
    if isinstance(x, _ND):
        return np.sign(x)
    return float((x > 0) - (x < 0)) if x == x else x


def rint(x: Any) -> Value:
    """Round half to even, as ``np.rint`` (a float in scalar mode)."""
    return np.rint(x) if isinstance(x, _ND) else float(round(x))


def floor(x: Any) -> Value:
    """``np.floor`` on arrays, ``math.floor`` as a float on scalars."""
    return np.floor(x) if isinstance(x, _ND) else float(math.floor(x))


def copy(x: Any) -> Any:
    """Copy an array state (floats are immutable: returned as they are)."""
    return x.copy() if isinstance(x, _ND) else x


def take(x: Any, mask: Any) -> Any:
    """Elements of ``x`` where ``mask`` holds: an array, or ``[x]``/``[]`` in scalar mode."""
    if isinstance(x, _ND):
        return x[mask]
    return [x] if mask else []


class Noise:
    """Seeded random draws, one independent stream per object, drawn in blocks.

    Object ``i`` of a size-``n`` instance draws from
    ``np.random.default_rng(SeedSequence(seed).spawn(n)[i])``; a scalar instance
    (``n = None``) draws from child 0. So a scalar run sees exactly the numbers of element
    0 of an array run with the same seed, and an object's numbers do not depend on which
    other objects share the batch. Draws come from blocks of ``block`` values per stream
    and kind: ``normal()`` and ``uniform()`` return the next draw of each object (a float,
    or an (n,) array), in scalar mode at the cost of a list iterator's step.

    ``seed`` None means fresh entropy. ``first`` offsets the children (object ``i`` of a
    batch uses child ``first + i``), so a batch can continue another's numbering.
    """

    def __init__(
        self, seed: int | None, n: int | None = None, block: int = 1024, first: int = 0
    ) -> None:
        count = 1 if n is None else n
        children = np.random.SeedSequence(seed).spawn(first + count)[first:]
        self._rngs = [np.random.default_rng(c) for c in children]
        self.n = n
        self.block = int(block)
        # One endless stream per kind; a block is drawn when the stream needs it. A draw
        # is the stream's own __next__ (no Python call in between).
        self.normal: Callable[[], Value] = self._stream("normal").__next__
        """One standard-normal draw per object (a float, or an (n,) array)."""
        self.uniform: Callable[[], Value] = self._stream("uniform").__next__
        """One draw in [0, 1) per object (a float, or an (n,) array)."""

    def _stream(self, kind: str) -> Iterator[Value]:
        b = self.block
        while True:
            if self.n is None:
                yield from self._draw(self._rngs[0], kind, b).tolist()
            else:
                yield from np.stack([self._draw(r, kind, b) for r in self._rngs], axis=1)

    @staticmethod
    def _draw(rng: np.random.Generator, kind: str, size: int) -> np.ndarray:
        if kind == "normal":
            return rng.standard_normal(size)
        if kind == "uniform":
            return rng.random(size)
        raise ValueError(f"unknown draw kind {kind!r}")


# ---------------------------------------------------------------------- operation sets
# A core chooses its operations once (``self._op = ops(n)``) instead of testing the type of
# every argument on every call: on floats that test costs more than the operation itself.


def _where_f(cond: Any, a: Any, b: Any) -> Any:
    return a if cond else b


def _maximum_f(a: Any, b: Any) -> Any:
    return a if (a >= b or a != a) else b


def _minimum_f(a: Any, b: Any) -> Any:
    return a if (a <= b or a != a) else b


def _clamp_f(x: Any, lo: Any, hi: Any) -> Any:
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def _not_f(x: Any) -> bool:
    return not x


def _isnan_f(x: Any) -> bool:
    return x != x


def _finite_or_f(x: Any, fallback: Any) -> Any:
    return x if math.isfinite(x) else fallback


def _sign_f(x: Any) -> Any:
    return float((x > 0) - (x < 0)) if x == x else x


def _rint_f(x: Any) -> float:
    return float(round(x))


def _floor_f(x: Any) -> float:
    return float(math.floor(x))


def _same(x: Any) -> Any:
    return x


def _take_f(x: Any, mask: Any) -> list:
    return [x] if mask else []


class Ops:
    """One set of this module's element-wise operations, under the same names.

    :data:`FLOAT_OPS` holds the scalar branches alone (no type test: every argument a Python
    or NumPy scalar), :data:`DUAL_OPS` the functions of this module as they are (any
    argument an array selects NumPy). ``ops(n)`` picks the set for a core of size ``n``
    once, at construction; the core then calls ``op.where(...)`` etc. on every step. Both
    sets compute exactly what the module's functions compute for the same arguments.
    """

    __slots__ = (
        "all_",
        "any_",
        "clamp",
        "copy",
        "cos",
        "exp",
        "finite_or",
        "floor",
        "isfinite",
        "isnan",
        "maximum",
        "minimum",
        "not_",
        "rint",
        "sign",
        "sin",
        "sqrt",
        "take",
        "tanh",
        "where",
    )

    def __init__(self, **functions: Any) -> None:
        missing = set(self.__slots__) - set(functions)
        if missing or len(functions) != len(self.__slots__):
            raise TypeError(f"an Ops set needs exactly {self.__slots__}, missing {missing}")
        for name, function in functions.items():
            setattr(self, name, function)


FLOAT_OPS = Ops(
    where=_where_f,
    maximum=_maximum_f,
    minimum=_minimum_f,
    clamp=_clamp_f,
    not_=_not_f,
    any_=bool,
    all_=bool,
    isfinite=math.isfinite,
    isnan=_isnan_f,
    finite_or=_finite_or_f,
    sqrt=math.sqrt,
    exp=math.exp,
    sin=math.sin,
    cos=math.cos,
    tanh=math.tanh,
    sign=_sign_f,
    rint=_rint_f,
    floor=_floor_f,
    copy=_same,
    take=_take_f,
)
"""The operations on scalars only (a core in scalar mode, ``n = None``)."""

DUAL_OPS = Ops(
    where=where,
    maximum=maximum,
    minimum=minimum,
    clamp=clamp,
    not_=not_,
    any_=any_,
    all_=all_,
    isfinite=isfinite,
    isnan=isnan,
    finite_or=finite_or,
    sqrt=sqrt,
    exp=exp,
    sin=sin,
    cos=cos,
    tanh=tanh,
    sign=sign,
    rint=rint,
    floor=floor,
    copy=copy,
    take=take,
)
"""The module's functions (a core in array mode, where scalars and arrays mix)."""


def ops(n: int | None) -> Ops:
    """Return the operation set of a core of size ``n``: :data:`FLOAT_OPS` for None, else dual."""
    return FLOAT_OPS if n is None else DUAL_OPS


# ---------------------------------------------------------------------- float specialisation
# A core's per-step method calls ``op.where(...)``, ``op.clamp(...)``, ... A call costs more
# than the operation on floats, so a scalar core (n None) runs its method compiled once from
# the same source with those calls written out as Python expressions: the numbers of
# FLOAT_OPS, evaluated in the same order, minus the calls (see float_methods).

_TEMP = "_op_t"
_SCOPES = (ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)
_LOGIC = {ast.BitAnd: ast.And, ast.BitOr: ast.Or}
_LEAVES = (
    ast.Name,
    ast.Constant,
    ast.expr_context,
    ast.operator,
    ast.cmpop,
    ast.unaryop,
    ast.boolop,
    ast.arg,
    ast.alias,
)


def _name(id_: str) -> ast.Name:
    return ast.Name(id_, ast.Load())


def _located(new: ast.AST, old: ast.AST) -> ast.AST:
    """Give the nodes of ``new`` that have no position the position of ``old``.

    The nodes taken over from ``old`` keep theirs (no walk into them).
    """
    where = {k: getattr(old, k) for k in ("lineno", "col_offset", "end_lineno", "end_col_offset")}
    todo = [new]
    while todo:
        node = todo.pop()
        if getattr(node, "lineno", None) is not None:
            continue  # a node of the source, or already placed
        if "lineno" in node._attributes:
            for k, v in where.items():
                setattr(node, k, v)
        todo.extend(ast.iter_child_nodes(node))
    return new


def _finite(x: ast.expr) -> ast.expr:
    """``-inf < x < inf``: math.isfinite of a real number, without the call."""
    inf = ast.Constant(math.inf)
    return ast.Compare(ast.UnaryOp(ast.USub(), inf), [ast.Lt(), ast.Lt()], [x, inf])


class _InlineFloatOps(ast.NodeTransformer):
    """Write ``op.NAME(...)`` calls as the expressions of :data:`FLOAT_OPS`."""

    def __init__(self, builtins: bool) -> None:
        self._count = 0  # temporaries
        self.inlined = 0  # op.NAME(...) calls written out (& and | follow only with them)
        self._builtins = builtins  # float and round are the builtins where the code runs

    def _bind(self, value: ast.expr) -> tuple[ast.expr, ast.expr]:
        """Return (the first use, a later use) of ``value``, evaluated once."""
        if isinstance(value, ast.Name | ast.Constant):
            return value, value
        self._count += 1
        name = f"{_TEMP}{self._count}"
        return ast.NamedExpr(ast.Name(name, ast.Store()), value), _name(name)

    def visit(self, node: ast.AST) -> ast.AST:
        if isinstance(node, _SCOPES):
            return node  # a new scope (a walrus would bind there): left as it is
        visitor = self._visitors.get(type(node))
        return self.generic_visit(node) if visitor is None else visitor(self, node)

    def generic_visit(self, node: ast.AST) -> ast.AST:
        """Visit the children that can hold a call or an operator (names, constants: not)."""
        for field in node._fields:
            old = getattr(node, field, None)
            if isinstance(old, list):
                old[:] = [
                    self.visit(item)
                    if isinstance(item, ast.AST) and not isinstance(item, _LEAVES)
                    else item
                    for item in old
                ]
            elif isinstance(old, ast.AST) and not isinstance(old, _LEAVES):
                setattr(node, field, self.visit(old))
        return node

    def visit_BinOp(self, node: ast.BinOp) -> ast.AST:
        """Write ``a & b``, ``a | b`` (on bools: this module's rule) as ``a and b``, ``a or b``."""
        self.generic_visit(node)
        logic = _LOGIC.get(type(node.op))
        if logic is None:
            return node
        return _located(ast.BoolOp(logic(), [node.left, node.right]), node)

    def visit_AugAssign(self, node: ast.AugAssign) -> ast.AST:
        """Write ``x |= b`` as ``x = x or b`` (``x`` a name or an attribute of a name)."""
        self.generic_visit(node)
        logic, target = _LOGIC.get(type(node.op)), node.target
        simple = isinstance(target, ast.Name) or (
            isinstance(target, ast.Attribute) and isinstance(target.value, ast.Name)
        )
        if logic is None or not simple:
            return node
        load = (
            ast.Name(target.id, ast.Load())
            if isinstance(target, ast.Name)
            else (ast.Attribute(ast.Name(target.value.id, ast.Load()), target.attr, ast.Load()))
        )
        value = ast.BoolOp(logic(), [load, node.value])
        return _located(ast.Assign([target], value), node)

    def visit_Call(self, node: ast.Call) -> ast.AST:
        self.generic_visit(node)
        f, args = node.func, node.args
        if not (
            isinstance(f, ast.Attribute)
            and isinstance(f.value, ast.Name)
            and f.value.id == "op"
            and not node.keywords
            and not any(isinstance(a, ast.Starred) for a in args)
        ):
            return node
        name, k = f.attr, len(args)
        if name == "where" and k == 3:  # a if cond else b
            new: ast.expr = ast.IfExp(args[0], args[1], args[2])
        elif name in ("maximum", "minimum") and k == 2:  # a if (a >= b or a != a) else b
            a_first, a = self._bind(args[0])
            b_first, b = self._bind(args[1])
            cmp = ast.GtE() if name == "maximum" else ast.LtE()
            test = ast.BoolOp(
                ast.Or(),
                [ast.Compare(a_first, [cmp], [b_first]), ast.Compare(a, [ast.NotEq()], [a])],
            )
            new = ast.IfExp(test, a, b)
        elif name == "clamp" and k == 3:  # lo if x < lo else (hi if x > hi else x)
            x_first, x = self._bind(args[0])
            lo_first, lo = self._bind(args[1])
            hi_first, hi = self._bind(args[2])
            above = ast.IfExp(ast.Compare(x, [ast.Gt()], [hi_first]), hi, x)
            new = ast.IfExp(ast.Compare(x_first, [ast.Lt()], [lo_first]), lo, above)
        elif name == "finite_or" and k == 2:  # x if -inf < x < inf else fallback
            x_first, x = self._bind(args[0])
            new = ast.IfExp(_finite(x_first), x, args[1])
        elif name == "isfinite" and k == 1:
            new = _finite(args[0])
        elif name == "rint" and k == 1 and self._builtins:  # float(round(x))
            new = ast.Call(_name("float"), [ast.Call(_name("round"), [args[0]], [])], [])
        elif name == "not_" and k == 1:
            new = ast.UnaryOp(ast.Not(), args[0])
        elif name == "isnan" and k == 1:  # x != x
            x_first, x = self._bind(args[0])
            new = ast.Compare(x_first, [ast.NotEq()], [x])
        elif name in ("any_", "all_") and k == 1:  # bool(x)
            new = ast.IfExp(args[0], ast.Constant(True), ast.Constant(False))
        elif name == "copy" and k == 1:
            new = args[0]
        else:
            return node
        self.inlined += 1
        return _located(new, node)


def _function_node(function: Callable) -> ast.FunctionDef | None:
    """Parse the source of ``function`` at its own line numbers; None if it cannot be read.

    The file's lines (linecache) from the function's first line to the next code line
    indented no deeper (a closing bracket's line excepted) are parsed, after blank lines
    that keep the line numbers of the file and, for a method, an ``if 1:`` line that keeps
    its columns. A function not found there whole (its last line of code beyond the
    parsed ``def``) is refused.
    """
    code = function.__code__
    lines = linecache.getlines(code.co_filename)
    first = code.co_firstlineno  # 1-based, the first decorator's line if any
    if not 1 < first <= len(lines):
        return None
    head = lines[first - 1]
    indent = len(head) - len(head.lstrip())
    body = first  # the index of the line after the "def" line (decorators come first)
    while body < len(lines) and lines[body - 1].lstrip().startswith("@"):
        body += 1
    end = len(lines)
    for i in range(body, len(lines)):
        text = lines[i]
        stripped = text.lstrip()
        if stripped and stripped[0] not in "#)]}" and len(text) - len(stripped) <= indent:
            end = i
            break
    source = "".join(lines[first - 1 : end])
    source = "\n" * (first - 2) + ("if 1:\n" + source if indent else "\n" + source)
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return None
    fdef = tree.body[0].body[0] if indent else tree.body[0]
    last = max((line for _, _, line in code.co_lines() if line is not None), default=first)
    if not (isinstance(fdef, ast.FunctionDef) and fdef.name == code.co_name):
        return None
    if (fdef.end_lineno or 0) < last:
        return None
    return fdef


_InlineFloatOps._visitors = {
    ast.Call: _InlineFloatOps.visit_Call,
    ast.BinOp: _InlineFloatOps.visit_BinOp,
    ast.AugAssign: _InlineFloatOps.visit_AugAssign,
}


@functools.cache
def _float_version(function: Callable) -> Callable | None:
    """Compile ``function`` with its ``op.NAME(...)`` calls inlined; None if it cannot be."""
    code = function.__code__
    if code.co_freevars or _TEMP in " ".join(code.co_varnames):
        return None  # a closure (zero-argument super) or our temporaries' names: keep it
    fdef = _function_node(function)
    if fdef is None:
        return None
    fdef.decorator_list = []
    fdef.returns = None  # annotations are not needed (and may name what is not importable)
    for a in (*fdef.args.posonlyargs, *fdef.args.args, *fdef.args.kwonlyargs):
        a.annotation = None
    for a in (fdef.args.vararg, fdef.args.kwarg):
        if a is not None:
            a.annotation = None
    inliner = _InlineFloatOps(builtins=not {"float", "round"} & set(function.__globals__))
    fdef = inliner.visit(fdef)
    if not inliner.inlined:
        return None  # nothing to inline
    module = ast.Module([fdef], [])
    namespace: dict[str, Any] = {}
    exec(compile(module, code.co_filename, "exec"), function.__globals__, namespace)
    fast = namespace[function.__name__]
    fast.__defaults__, fast.__kwdefaults__ = function.__defaults__, function.__kwdefaults__
    fast.__doc__, fast.__qualname__ = function.__doc__, function.__qualname__
    return fast


def float_methods(obj: Any, n: int | None, *names: str) -> None:
    """In scalar mode (``n`` None) give ``obj`` the float versions of its methods ``names``.

    Each method is compiled once from its own source with its ``op.NAME(...)`` calls (``op``
    a local holding :data:`FLOAT_OPS`, here ``obj._op``) written out as the expressions of
    FLOAT_OPS: ``op.where(c, a, b)`` becomes ``a if c else b``, ``op.maximum(a, b)`` ``a if
    (a >= b or a != a) else b`` with ``a`` and ``b`` evaluated once, likewise ``minimum``,
    ``clamp``, ``not_``, ``isnan``, ``isfinite`` (``-inf < x < inf``), ``finite_or``,
    ``rint`` (``float(round(x))``), ``any_``, ``all_`` and ``copy``; other operations stay
    calls. ``&`` and ``|`` (on bools, the rule of this module) become ``and`` and ``or``,
    ``x |= b`` ``x = x or b``. The numbers are those of the method as written (only the
    branch a condition or a logical operator picks is evaluated: the operands are
    side-effect-free arithmetic and comparisons). Array mode, a method without an
    ``op.NAME(...)`` call to write out and one whose source cannot be read keep the
    method as it is.
    """
    if n is not None:
        return
    cls = type(obj)
    for name in names:
        fast = _float_version(getattr(cls, name))
        if fast is not None:
            setattr(obj, name, fast.__get__(obj, cls))


def float_function(function: Callable) -> Callable:
    """Return ``function`` compiled as :func:`float_methods` does; for ``op`` = FLOAT_OPS only.

    ``function`` itself when it has nothing to write out or its source cannot be read.
    """
    return _float_version(function) or function


def compiled_for_floats(function: Callable) -> Callable:
    """Compile the float version of a method when its module is imported (a decorator).

    The method itself is returned unchanged; :func:`float_methods` then finds its float
    version compiled (a few milliseconds for a core, once per process, at import rather
    than at a core's first construction).
    """
    _float_version(function)
    return function
