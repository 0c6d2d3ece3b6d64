"""Reference signals: may an expression of t (or of the states) be undefined or non-smooth somewhere?

A tracking set-point q_d(t) is differentiated twice, so it must be smooth for every t; a field
built from functions that are undefined somewhere (1/x, sqrt, log) gives no global statement.
"""

from __future__ import annotations

import sympy as sp

from nlverify.symbols.parse import sat

__all__ = ["SMOOTH_FUNCTIONS", "DEFINED_FUNCTIONS", "first_singular"]

#: Functions defined (and finite) on the whole real line. Smooth ones may build a reference
#: q_d(t) (it is differentiated twice); the merely bounded ones (|x|, sign, sat) may appear in a
#: plant as friction, which computed torque cancels exactly.
SMOOTH_FUNCTIONS = (sp.sin, sp.cos, sp.exp, sp.sinh, sp.cosh, sp.tanh, sp.atan)
DEFINED_FUNCTIONS = SMOOTH_FUNCTIONS + (sp.Abs, sp.sign, sat)


def first_singular(expr: sp.Expr, symbols, functions=SMOOTH_FUNCTIONS) -> str | None:
    """The first sub-expression over ``symbols`` that may be undefined (or, with the default
    ``functions``, non-smooth) somewhere on the real line; None when there is none.

    Conservative by construction: a node that involves the symbols must be arithmetic with
    non-negative integer powers, or one of ``functions``; 1/x, sqrt(x), log(x), tan(x), ... are
    reported rather than risk a field (or a q_d'') that is undefined somewhere.
    """
    symbols = set(symbols)
    if not (expr.free_symbols & symbols):
        return None
    if expr.is_Symbol or expr.is_Add or expr.is_Mul:
        pass
    elif expr.is_Pow:
        if expr.base.free_symbols & symbols and not (expr.exp.is_Integer and expr.exp >= 0):
            return str(expr)
    elif not isinstance(expr, functions):
        return str(expr)
    for arg in expr.args:
        culprit = first_singular(arg, symbols, functions)
        if culprit is not None:
            return culprit
    return None

