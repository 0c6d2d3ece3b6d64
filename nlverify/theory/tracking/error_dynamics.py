"""Exact error dynamics of a tracking loop: X = X_d(t) + E gives E' = A E, with A constant?

The tracking problem of Eqs. (1)-(5): the closed loop X' = F(t, X) is meant to follow the desired
trajectory X_d(t) (for computed torque, Eq. (34): X_d = (q_d(t), q_d'(t))). Substituting
X = X_d(t) + E,

    E' = G(t, E) = F(t, X_d(t) + E) - X_d'(t).

When G is, identically in t and E, a constant linear map A E, the error dynamics are an
autonomous LTI system: X_d(t) is a solution (E = 0), and A Hurwitz means global exponential
tracking — ‖E(t)‖ ≤ M e^(-alpha t) ‖E(0)‖ for every alpha with A + alpha I Hurwitz.

The identity is proven, never sampled: every non-rational building block of G (cos(q_d2(t) + e2),
sin(t), sign(dq1), ...) is replaced by an opaque symbol, and the result is normalized as a
rational function of those symbols and E (``sympy.cancel``). A polynomial normal form that is
linear in E with rational coefficients proves G = A E wherever the closed loop is defined (the
denominators of F, e.g. det D(q), non-zero: for an EL plant that is D(q) > 0, checked by the
claim). Anything else is "not shown"; a rational witness point where the residual is provably
non-zero shows that the error dynamics are not that linear system.

Pure sympy, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from nlverify.symbols.names import TIME, as_sympy, symbol
from nlverify.model.system import ClosedLoop
from nlverify.exact.decide import decide_zero
from nlverify.interval.hurwitz import routh_hurwitz

__all__ = ["ErrorDynamics", "error_dynamics", "decay_rate", "error_symbols"]


@dataclass(frozen=True)
class ErrorDynamics:
    """G(t, E) and, when proven, the constant A with G = A E identically.

    ``A`` is None when the identity is not shown; ``residual`` then holds G − A₀ E for the best
    candidate A₀ (the Jacobian at E = 0), ``detail`` says why, and ``disproved`` is True when a
    rational point shows G ≠ A₀ E there (so G is not linear with that A: the error dynamics are not LTI).
    """

    errors: tuple[sp.Symbol, ...]
    G: sp.ImmutableMatrix
    A: sp.ImmutableMatrix | None
    residual: sp.ImmutableMatrix | None
    detail: str
    disproved: bool = False


def error_symbols(loop: ClosedLoop, taken: set[str]) -> tuple[sp.Symbol, ...]:
    """e_<state> for each closed-loop state (e_q1, e_dq1, ...), made unique against ``taken``."""
    out = []
    for s in loop.states:
        name = f"e_{s.name}"
        while name in taken:
            name = "_" + name
        out.append(symbol(name))
    return tuple(out)


def _opaque(expr: sp.Basic, atoms: dict) -> sp.Basic:
    """``expr`` with every non-rational, non-arithmetic node replaced by a Dummy (kept in ``atoms``)."""
    if expr.is_Rational or expr.is_Symbol:
        return expr
    if expr.is_Add or expr.is_Mul:
        return expr.func(*(_opaque(a, atoms) for a in expr.args))
    if expr.is_Pow and expr.exp.is_Integer:
        return _opaque(expr.base, atoms) ** expr.exp
    if isinstance(expr, sp.exp):
        # exp(a + 2 b) = exp(a) exp(b)^2: one atom per exponent monomial, so that exp(-t) and
        # exp(t) (sympy turns 1/exp(-t) into exp(t)) cancel instead of standing apart
        out = sp.Integer(1)
        for term in sp.Add.make_args(sp.expand(expr.args[0])):
            c, rest = term.as_coeff_Mul()
            base = sp.exp(rest) if c.is_Integer else sp.exp(term)
            if base not in atoms:
                atoms[base] = sp.Dummy()
            out *= atoms[base] ** (c if c.is_Integer else 1)
        return out
    if expr not in atoms:
        atoms[expr] = sp.Dummy()
    return atoms[expr]


def _normal(expr: sp.Expr) -> tuple[sp.Expr, dict]:
    """The rational normal form of ``expr`` over its opaque atoms (and the atoms used)."""
    atoms: dict = {}
    return sp.cancel(sp.together(_opaque(sp.expand(expr), atoms))), atoms


def error_dynamics(loop: ClosedLoop, numeric, errors: tuple[sp.Symbol, ...]) -> ErrorDynamics:
    """Prove (or fail to prove) that F(t, X_d + E) − X_d'(t) = A E for a constant rational A.

    ``numeric`` substitutes the exact parameter values (``Model.numeric``).
    """
    X_d = sp.Matrix([numeric(as_sympy(e)) for e in loop.equilibrium])
    shift = {s: x + e for s, x, e in zip(loop.states, X_d, errors)}
    F = sp.Matrix(numeric(loop.f)).xreplace(shift)
    G = F - X_d.diff(TIME)
    E = sp.Matrix(errors)
    A = sp.zeros(len(errors), len(errors))
    residual = sp.zeros(len(errors), 1)
    failures = []
    for i in range(G.rows):
        normal, atoms = _normal(G[i])
        # constant atoms (pi, sqrt(2), sin(1) in gains) go back: they are coefficients, not variables
        constants = {d: a for a, d in atoms.items() if not (a.free_symbols & (set(errors) | {TIME}))}
        num, den = (part.xreplace(constants) for part in sp.fraction(normal))
        poly_vars = set(errors)
        if den.free_symbols or decide_zero(den) is not False or not (num.free_symbols <= poly_vars):
            # not a polynomial in E alone: t, an atom or a denominator survived the cancellation
            back = {d: a for a, d in atoms.items()}
            failures.append((i, normal.xreplace(back)))
            continue
        poly = sp.Poly(num / den, *errors)
        if poly.total_degree() > 1 or decide_zero(poly.coeff_monomial(1)) is not True:
            failures.append((i, sp.expand(num / den)))
            continue
        for j, e in enumerate(errors):
            A[i, j] = poly.coeff_monomial(e)
    if not failures:
        return ErrorDynamics(errors, sp.ImmutableMatrix(G), sp.ImmutableMatrix(A), None,
                             "F(t, X_d(t) + E) - X_d'(t) = A E identically (rational normal form over the "
                             "transcendental atoms: no t, no nonlinear term left)")
    # the best linear candidate: the Jacobian at E = 0, and what is left of G beyond it
    A0 = G.jacobian(E).xreplace({e: 0 for e in errors})
    residual = G - A0 * E
    disproved, where = _witness(residual, errors)
    rows = ", ".join(f"row {i}" for i, _ in failures)
    detail = (f"the error dynamics are not shown to be a constant linear system ({rows} keep t, or a "
              "nonlinear term, after cancellation)")
    if disproved:
        detail += f"; the residual G - A0 E is non-zero at the rational point {where}"
    return ErrorDynamics(errors, sp.ImmutableMatrix(G), None, sp.ImmutableMatrix(residual), detail, disproved)


def _witness(residual: sp.Matrix, errors: tuple[sp.Symbol, ...]) -> tuple[bool, str]:
    """A rational (t, E) where some residual component is provably non-zero (exact/ball evaluation)."""
    points = [(sp.Rational(1, 3), [sp.Rational(k + 1, 7) for k in range(len(errors))]),
              (sp.Rational(5, 4), [sp.Rational(-(k + 2), 5) for k in range(len(errors))])]
    for t0, values in points:
        at = {TIME: t0, **dict(zip(errors, values))}
        for r in residual:
            value = r.xreplace(at)
            if value.free_symbols:
                return False, ""
            if decide_zero(value) is False:
                shown = ", ".join(f"{e.name} = {v}" for e, v in zip(errors, values))
                return True, f"t = {t0}, {shown}"
    return False, ""


def decay_rate(A: sp.MatrixBase) -> tuple[sp.Rational | None, sp.Expr | None, str]:
    """A proven exponential rate alpha (A + alpha I Hurwitz, exact) and the exact spectral abscissa.

    The spectral abscissa max Re(lambda) comes from the exact roots of the characteristic
    polynomial when sympy finds them all (it does for the 2x2 blocks s^2 + kd s + kp of decoupled
    gains); the rate alpha is a rational a little inside it, proven by Routh–Hurwitz on A + alpha I.
    A repeated eigenvalue (kd^2 = 4 kp) has a Jordan block, ‖e^(At)‖ ~ t e^(-|lambda| t): that is
    why the rate is strictly inside the abscissa, never equal to it.
    """
    A = sp.Matrix(A)
    n = A.rows
    s = sp.Symbol("s")
    p = A.charpoly(s).as_expr()
    abscissa = None
    # exact roots only from rational factors of degree <= 2 (closed forms that stay readable);
    # a higher-degree factor leaves the abscissa to a float hint, the rate is still proven
    factors = sp.factor_list(sp.Poly(p, s))[1]
    if all(f.degree() <= 2 for f, _ in factors):
        parts = [sp.re(r) for f, _ in factors for r in sp.roots(f, multiple=True)]
        if parts:
            abscissa = max((sp.nsimplify(v) if v.is_Rational else sp.radsimp(v) for v in parts),
                           key=lambda v: float(sp.N(v, 30)))
    if abscissa is not None:
        guess = float(-abscissa)
    else:
        import numpy as np

        guess = float(-max(np.linalg.eigvals(np.array(A.evalf(), dtype=float)).real))
    if guess <= 0:
        return None, abscissa, "A is not Hurwitz: there is no exponential rate"
    # a rational slightly inside: 0.999 * guess with 4 significant digits, halved until proven
    candidate = sp.Rational(str(float(f"{guess * 0.999:.4g}")))
    for _ in range(8):
        ok, _why = routh_hurwitz(A + candidate * sp.eye(n))
        if ok:
            return candidate, abscissa, (f"A + {candidate} I is Hurwitz (exact Routh-Hurwitz): every eigenvalue "
                                         f"has Re < -{candidate}")
        candidate = candidate / 2
    return None, abscissa, "no rate could be proven by Routh-Hurwitz on A + alpha I"
