"""The plant of feedback linearization: dx/dt = f(x) + G(x) u about x0 (seed Eq. (14)).

Pure sympy, no I/O. ``AffineSystem`` carries the fields with their parameters symbolic and the
exact parameter values beside them (every decision is made at those values). Also here: the
equilibrium input u0 (f(x0) + G(x0) u0 = 0, needed for the Rossler system, Eq. (81)), exact
constants at x0, and the Jacobian dS/dx(x0) of a coordinate map.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import sympy as sp

from nlverify.symbols.names import as_sympy

__all__ = ["AffineSystem", "equilibrium_input", "exact_constant", "jacobian_at_x0", "NON_SMOOTH"]


NON_SMOOTH = (sp.Abs, sp.sign, sp.Piecewise, sp.Heaviside, sp.Max, sp.Min)


@dataclass(frozen=True)
class AffineSystem:
    """dx/dt = f(x) + G(x) u about x0; ``values`` are the exact parameter values."""

    states: tuple[sp.Symbol, ...]
    f: sp.ImmutableMatrix
    G: sp.ImmutableMatrix
    x0: tuple[sp.Expr, ...]
    values: Mapping[sp.Symbol, sp.Expr] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def m(self) -> int:
        return self.G.cols

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", tuple(as_sympy(v) for v in self.x0))

    def numeric(self, expr):
        expr = as_sympy(expr)
        return expr.xreplace(dict(self.values)) if self.values else expr

    def at_x0(self, expr):
        return self.numeric(expr).xreplace(dict(zip(self.states, self.x0)))

    def non_smooth(self) -> bool:
        """Theorem 1 needs smooth fields; abs, sign, sat and friends are not."""
        exprs = list(self.f) + list(self.G)
        return any(e.has(*NON_SMOOTH) or any(type(a).__name__ == "sat" for a in e.atoms(sp.Function))
                   for e in exprs)


def equilibrium_input(system: AffineSystem) -> tuple[sp.ImmutableMatrix | None, str]:
    """A constant u0 with f(x0) + G(x0) u0 = 0 (u0 = 0 when f(x0) = 0); None if none exists."""
    f0 = sp.Matrix([system.at_x0(e) for e in system.f]).applyfunc(exact_constant)
    m = system.m
    if all(e == 0 for e in f0):
        return sp.ImmutableMatrix.zeros(m, 1), "x0 is an equilibrium of f (f(x0) = 0)"
    G0 = sp.Matrix(system.at_x0(system.G)).applyfunc(exact_constant)
    u = sp.symbols(f"_u0:{m}")
    solutions = sp.linsolve((G0, -f0), *u)
    if not solutions:
        return None, f"f(x0) = {list(f0)} != 0 and no constant input u0 gives f(x0) + G(x0) u0 = 0"
    (sol,) = solutions
    sol = sp.ImmutableMatrix([s.xreplace({ui: 0 for ui in u}) for s in sol])
    return sol, (f"f(x0) = {list(f0)} != 0; x0 is the equilibrium of f + G u0 with u0 = {list(sol)}, "
                 "so the distributions are built from the drift f + G u0")


def exact_constant(value: sp.Expr) -> sp.Expr:
    """A constant made rational where it is (cos(0) -> 1); ``simplify`` only when it is not."""
    value = as_sympy(value)
    return value if value.is_Rational else sp.simplify(value)


def jacobian_at_x0(system: AffineSystem, exprs: Sequence[sp.Expr]) -> sp.Matrix:
    """dS/dx at x0, exactly (parameters substituted); partials only where the state appears."""
    rows = []
    for e in exprs:
        symbols = e.free_symbols
        rows.append([exact_constant(system.at_x0(sp.diff(e, xj))) if xj in symbols else sp.Integer(0)
                     for xj in system.states])
    return sp.Matrix(rows)
