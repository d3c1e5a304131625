"""Plain-Python functions generated from ``pydrake.symbolic`` expressions.

A law written once on symbolic variables (e.g. the model's forward kinematics, traced
on ``MultibodyPlant_[Expression]``) is turned here into the source of one Python
function of floats: every distinct subexpression is computed once (common
subexpressions shared, as a compiler would), with the ``math`` module's functions.  It
is what a hand-written closed form would be, written by the machine from the model, so
that a sampled Python block calls one function instead of a chain of plant and numpy
calls.

:func:`python_function` ``(inputs, outputs)`` returns ``f(*arrays) -> tuple of floats``
(one float per output expression, in order); ``f.source`` holds its text.  The kinds
of expression handled are those of rigid-body kinematics and of the laws here
(constants, variables, sums, products, quotients, powers, the elementary functions,
min/max); another kind raises ``NotImplementedError`` naming it.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.symbolic import Expression, ExpressionKind

__all__ = ["python_function"]

_UNARY = {
    ExpressionKind.Sin: "math.sin", ExpressionKind.Cos: "math.cos",
    ExpressionKind.Tan: "math.tan", ExpressionKind.Asin: "math.asin",
    ExpressionKind.Acos: "math.acos", ExpressionKind.Atan: "math.atan",
    ExpressionKind.Sinh: "math.sinh", ExpressionKind.Cosh: "math.cosh",
    ExpressionKind.Tanh: "math.tanh", ExpressionKind.Exp: "math.exp",
    ExpressionKind.Log: "math.log", ExpressionKind.Sqrt: "math.sqrt",
    ExpressionKind.Abs: "abs", ExpressionKind.Ceil: "math.ceil",
    ExpressionKind.Floor: "math.floor",
}
_BINARY = {ExpressionKind.Atan2: "math.atan2", ExpressionKind.Min: "min",
           ExpressionKind.Max: "max"}


def _expression(value) -> Expression:
    return value if isinstance(value, Expression) else Expression(value)


class _Writer:
    """Emits one assignment per distinct subexpression (keyed by its text)."""

    def __init__(self, names: dict):
        self.names = names            # variable id -> local name of an input entry
        self.lines: list[str] = []
        self.memo: dict[str, str] = {}

    def term(self, e: Expression) -> str:
        """A Python term (a local name or a literal) holding the value of ``e``."""
        kind = e.get_kind()
        if kind == ExpressionKind.Constant:
            return repr(float(e.Evaluate()))
        if kind == ExpressionKind.Var:
            (var,) = list(e.GetVariables())
            return self.names[var.get_id()]
        key = e.to_string()
        if key in self.memo:
            return self.memo[key]
        _, args = e.Unapply()
        if kind == ExpressionKind.Add:          # args: constant, terms...
            parts = [self.term(_expression(a)) for a in args[1:]]
            if float(args[0]) != 0.0:
                parts.insert(0, repr(float(args[0])))
            code = " + ".join(parts)
        elif kind == ExpressionKind.Mul:        # args: constant, factors...
            parts = [self.term(_expression(a)) for a in args[1:]]
            if float(args[0]) != 1.0:
                parts.insert(0, repr(float(args[0])))
            code = " * ".join(parts)
        elif kind == ExpressionKind.Div:
            a, b = (self.term(_expression(arg)) for arg in args)
            code = f"{a} / {b}"
        elif kind == ExpressionKind.Pow:
            base, exponent = (self.term(_expression(arg)) for arg in args)
            code = f"{base} * {base}" if exponent == "2.0" else f"{base} ** {exponent}"
        elif kind in _UNARY:
            code = f"{_UNARY[kind]}({self.term(_expression(args[0]))})"
        elif kind in _BINARY:
            a, b = (self.term(_expression(arg)) for arg in args)
            code = f"{_BINARY[kind]}({a}, {b})"
        else:
            raise NotImplementedError(f"code generation for a {kind} expression: {e}")
        name = f"_s{len(self.memo)}"
        self.lines.append(f"    {name} = {code}")
        self.memo[key] = name
        return name


def python_function(inputs, outputs, name: str = "generated"):
    """A Python function of floats computing ``outputs`` from ``inputs``.

    Parameters
    ----------
    inputs : list of arrays of ``pydrake.symbolic.Variable``; the function takes one
        float sequence per array, in this order.
    outputs : array_like of ``Expression`` (any shape: flattened in C order) in those
        variables.
    name : the function's name (in its source and tracebacks).

    Returns
    -------
    f : ``f(*arrays) -> tuple`` of ``len(outputs)`` floats; ``f.source`` is its text.
    """
    names, header = {}, []
    for k, variables in enumerate(inputs):
        local = []
        for i, var in enumerate(np.asarray(variables, dtype=object).reshape(-1)):
            names[var.get_id()] = f"_in{k}_{i}"
            local.append(f"_in{k}_{i}")
        header.append(f"    {', '.join(local)}, = _a{k}" if local else "")
    writer = _Writer(names)
    results = [writer.term(_expression(e))
               for e in np.asarray(outputs, dtype=object).reshape(-1)]
    args = ", ".join(f"_a{k}" for k in range(len(inputs)))
    source = "\n".join([f"def {name}({args}):", *filter(None, header), *writer.lines,
                        f"    return ({', '.join(results)},)", ""])
    scope = {"math": math}
    exec(compile(source, f"<generated {name}>", "exec"), scope)
    function = scope[name]
    function.source = source
    return function
