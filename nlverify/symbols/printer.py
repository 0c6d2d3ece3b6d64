"""sympy → the spec's own expression syntax, so evidence can be pasted back into a spec.

The inverse of ``nlverify.symbols.parse``: ``Abs`` prints as ``abs``, Euler's number as ``exp(1)``,
powers as ``**``. Symbols print as their spec names (states, inputs, parameters).
"""

from __future__ import annotations

import sympy as sp

from nlverify.symbols.names import as_sympy
from sympy.printing.str import StrPrinter

__all__ = ["format_expr", "format_matrix"]


class _SpecPrinter(StrPrinter):
    def _print_Abs(self, expr):
        return f"abs({self._print(expr.args[0])})"

    def _print_Exp1(self, expr):
        return "exp(1)"

    def _print_ImaginaryUnit(self, expr):  # pragma: no cover - evidence is real
        return "sqrt(-1)"

    def _print_Float(self, expr):
        return repr(float(expr))


_PRINTER = _SpecPrinter({"order": "none"})


def format_expr(expr: sp.Expr) -> str:
    """An expression as spec text (``-k*(x1 - x3)``)."""
    return _PRINTER.doprint(as_sympy(expr))


def format_matrix(matrix: sp.MatrixBase) -> list:
    """A matrix as nested lists of spec text; a column vector as a flat list."""
    m = sp.Matrix(matrix)
    if m.cols == 1:
        return [format_expr(e) for e in m]
    return [[format_expr(e) for e in m.row(i)] for i in range(m.rows)]
