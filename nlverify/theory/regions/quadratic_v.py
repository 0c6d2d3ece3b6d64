"""The rational quadratic V = ξᵀPξ of a linearization: P proposed on floats, proven exactly.

P solves AᵀP + PA = −diag(w) for the float Jacobian A (weights w chosen on floats) and is rounded to
rationals (``exact.rounding``): a float only *proposes* P. P ≻ 0 is exact LDLᵀ over QQ and the
eigenvalue bounds μ_min ≤ λ_min(P), μ_max ≥ λ_max(P) are rationals proven the same way
(``exact.eigen``). ``level_inside`` is the largest level whose sublevel set lies in a region.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.exact.eigen import eigenvalue_bound
from nlverify.exact.ldl import positive_definite
from nlverify.exact.rounding import above, as_sympy as rational, below, nearest
from nlverify.interval.boxes import Region
from nlverify.interval.hurwitz import routh_hurwitz
from nlverify.theory.regions.refused import Refused

__all__ = ["QuadraticV", "proposed", "eigenvalue_bounds", "level_below", "level_above", "hurwitz_or_refuse",
           "float_lyapunov", "quadratic_v", "rational_quadratic_v", "level_inside", "weights_text"]


@dataclass(frozen=True)
class QuadraticV:
    """V = ξᵀPξ with P rational: why P ≻ 0 (exact LDLᵀ), proven 0 < μ_min ≤ λ_min(P) and
    μ_max ≥ λ_max(P), and why the linearization it came from is Hurwitz."""

    P: sp.ImmutableMatrix
    V: sp.Expr
    pd: str
    mu_min: sp.Rational
    mu_max: sp.Rational
    hurwitz: str


def proposed(x: float) -> sp.Rational:
    """A float proposal (an entry of P or T, a rest point) as the rational a proof then checks."""
    return rational(nearest(float(x)))


def eigenvalue_bounds(P: sp.Matrix) -> tuple[sp.Rational, sp.Rational]:
    """Rationals 0 < μ_min ≤ λ_min(P) and μ_max ≥ λ_max(P), proven by exact LDLᵀ (``exact.eigen``);
    Refused when either cannot be proven (or μ_min is not positive: P is then of no use)."""
    mu_max = eigenvalue_bound(P, "upper")
    if mu_max is None:
        raise Refused("could not prove a rational bound on the largest eigenvalue of P")
    mu_min = eigenvalue_bound(P, "lower")
    if mu_min is None or not mu_min > 0:
        raise Refused("could not prove a positive rational bound on the smallest eigenvalue of P")
    return mu_min, mu_max


def level_below(c: sp.Rational) -> sp.Rational:
    """c rounded down to 7 significant digits, from c itself: its float may lie above c."""
    return rational(below(Fraction(c)))


def level_above(c) -> sp.Rational:
    """c (a rational, or a float already rounded outward) rounded up to 7 significant digits."""
    return rational(above(Fraction(c)))


def hurwitz_or_refuse(A_exact: sp.Matrix) -> str:
    hurwitz, why = routh_hurwitz(A_exact)
    if hurwitz is False:
        raise Refused(f"the linearization at the set-point is not Hurwitz ({why}): no quadratic V of the "
                      "linearization can prove stability (with an eigenvalue in Re s > 0 the set-point is unstable)")
    if hurwitz is None:
        raise Refused(f"could not decide whether the linearization is Hurwitz ({why})")
    return why


def float_lyapunov(A: np.ndarray, weights) -> np.ndarray:
    from scipy.linalg import solve_continuous_lyapunov

    Pf = solve_continuous_lyapunov(A.T, -np.diag(np.asarray(weights, dtype=float)))
    Pf = (Pf + Pf.T) / 2
    return Pf / np.abs(Pf).max()


def quadratic_v(A_exact: sp.Matrix, xi, weights=None, why: str | None = None) -> QuadraticV:
    """V = ξᵀPξ with P rational, proposed by the float Lyapunov equation AᵀP + PA = −diag(weights)."""
    why = why or hurwitz_or_refuse(A_exact)
    A = np.array(A_exact.evalf(30), dtype=float)
    k = A.shape[0]
    Pf = float_lyapunov(A, weights if weights is not None else np.ones(k))
    return rational_quadratic_v(Pf, xi, why)


def rational_quadratic_v(Pf: np.ndarray, xi,
                          why: str = "P proposed by the invariant-ellipsoid Gramian at the rest point") -> QuadraticV:
    """V = ξᵀPξ with P the float matrix rounded to rationals (8 digits); P ≻ 0 and its eigenvalue
    bounds exact."""
    k = Pf.shape[0]
    P = sp.Matrix(k, k, lambda i, j: proposed(Pf[min(i, j), max(i, j)]))
    pd = positive_definite(P)
    if not pd.holds:
        raise Refused(f"the rounded Lyapunov matrix is not positive definite ({pd.reason})")
    x = sp.Matrix(xi)
    mu_min, mu_max = eigenvalue_bounds(P)
    return QuadraticV(sp.ImmutableMatrix(P), sp.expand((x.T * P * x)[0]), pd.reason, mu_min, mu_max, why)


def level_inside(region: Region, P: sp.Matrix, mu_min: sp.Rational) -> sp.Rational:
    """The largest c (exact) with {ξᵀPξ ≤ c} ⊆ region: μ r² for a ball (μ ≤ λ_min P), and
    min_i h_i² / (P⁻¹)_ii for a box (the hull of the ellipsoid has half-widths √(c (P⁻¹)_ii))."""
    if region.kind == "ball":
        r = sp.Rational(Fraction(region.size[0]))
        c = mu_min * r**2
    else:
        Pinv = sp.Matrix(P).inv()
        c = min(sp.Rational(Fraction(h)) ** 2 / Pinv[i, i] for i, h in enumerate(region.size))
    # a smaller level is as good (its set is inside too): round down
    return level_below(c)


def weights_text(w) -> str:
    return "(" + ", ".join(f"{x:g}" for x in w) + ")" if w is not None else "(1, ..., 1)"
