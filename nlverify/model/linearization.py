"""Is a vector field differentiable at a point? Linearizing one that is not proves nothing.

sympy differentiates abs, sign and sat everywhere: d|x|/dx = sign(x), which is 0 at x = 0, and
d sign(x)/dx = 2 DiracDelta(x), which vanishes when multiplied by x. So u = -x + 2|x| got the
"Jacobian" -1 at 0 although x' = x for x > 0 (unstable). Before a Jacobian is trusted, every
abs/sign (kink at 0) and sat (kinks at -1 and 1) in the field must have an argument that is
provably away from its kinks at the point; other singularities (sqrt(0), log(0), 0/0) already
show up as nan/zoo entries of the evaluated Jacobian.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.symbols.parse import sat
from nlverify.symbols.printer import format_expr
from nlverify.exact.decide import decide_zero

__all__ = ["kink_at"]

_KINKS = {sp.Abs: (0,), sp.sign: (0,), sat: (-1, 1)}


def kink_at(exprs: Iterable[sp.Expr], point: Mapping[sp.Symbol, sp.Expr],
            numeric: Callable[[sp.Basic], sp.Basic]) -> str | None:
    """None when every abs/sign/sat argument is provably off its kinks at ``point``; else the
    reason (which function, its argument there)."""
    for expr in exprs:
        for node in sp.preorder_traversal(as_sympy(expr)):
            if isinstance(node, sp.Piecewise):
                # sat's derivative (a potential with sat puts it into g): Piecewise((1, |x| < 1), (0, True))
                # differentiates to 0 on both branches, so at |x| = 1 the jump of g was invisible
                why = _piecewise_boundary(node, point, numeric)
                if why is not None:
                    return why
                continue
            kinks = _KINKS.get(type(node)) if isinstance(node, sp.Function) else None
            if kinks is None:
                continue
            arg = numeric(node.args[0].xreplace(dict(point)))
            for k in kinks:
                off = arg - k
                away = decide_zero(off) is False if off.is_number else False
                if not away:
                    return (f"{format_expr(node)} is not differentiable at the equilibrium (its argument is "
                            f"{format_expr(arg)} there, at or not provably away from the kink {k})")
    return None


def _piecewise_boundary(node: sp.Piecewise, point: Mapping[sp.Symbol, sp.Expr],
                        numeric: Callable[[sp.Basic], sp.Basic]) -> str | None:
    """None when the point is provably inside one branch's open region: every condition is a
    comparison lhs < rhs (or <=, >, >=) whose lhs - rhs is provably non-zero there; else the reason."""
    for _, cond in node.args:
        if cond is sp.true:
            continue
        if not isinstance(cond, sp.core.relational.Relational) or isinstance(cond, (sp.Eq, sp.Ne)):
            return f"{format_expr(node)} switches on a condition that cannot be located at the equilibrium"
        off = numeric((cond.lhs - cond.rhs).xreplace(dict(point)))
        away = decide_zero(off) is False if off.is_number else False
        if not away:
            return (f"{format_expr(node)} is not differentiable at the equilibrium (its switching condition "
                    f"{format_expr(cond.lhs)} vs {format_expr(cond.rhs)} is met with equality there, or not provably not)")
    return None
