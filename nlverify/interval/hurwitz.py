"""Is a constant matrix Hurwitz? Ball arithmetic first, exact Routh–Hurwitz when balls cannot tell.

Both answers are rigorous: a ball that certainly excludes 0 decides a sign, and the exact path
(Hurwitz determinants of the characteristic polynomial in exact arithmetic) decides the rest.
"""

from __future__ import annotations

import sympy as sp
from flint import arb, arb_mat, ctx

from nlverify.exact.decide import hurwitz_coefficients, is_tame
from nlverify.interval.balls import Unsupported, ball_matrix

__all__ = ["routh_hurwitz", "ball_routh_hurwitz"]


def routh_hurwitz(matrix: sp.MatrixBase) -> tuple[bool | None, str]:
    """Is the constant square ``matrix`` Hurwitz (every eigenvalue in Re s < 0)? And why.

    Decided exactly from the characteristic polynomial by the Routh–Hurwitz criterion (Hurwitz
    determinants all positive, with a positive leading coefficient): no eigenvalue is computed
    in floating point, so an eigenvalue on or near the imaginary axis cannot be misjudged.
    """
    m = sp.Matrix(matrix)
    if m.rows != m.cols:
        raise ValueError("routh_hurwitz needs a square matrix")
    if m.rows == 0:
        return True, "empty matrix"
    if not is_tame(m):
        return None, "an entry has a sub-expression larger than 1e100, too large to evaluate safely"
    if not all(entry.is_Rational for entry in m):
        # Transcendental constants (cos(q_d) of a set-point) make exact Bareiss determinants very
        # slow; ball arithmetic decides the same signs rigorously, and falls through when unsure.
        quick = ball_routh_hurwitz(m)
        if quick is not None:
            verdict = "are all positive" if quick else "are not all positive"
            return quick, f"the Hurwitz determinants of the characteristic polynomial {verdict} (arb ball arithmetic)"
    return hurwitz_coefficients(m.charpoly().all_coeffs())  # leading first, monic


def ball_routh_hurwitz(matrix: sp.MatrixBase, prec: int = 320) -> bool | None:
    """Is the constant matrix Hurwitz? Decided when every Hurwitz determinant of the
    characteristic polynomial has a certain sign in ball arithmetic; None otherwise (or when an
    entry cannot be evaluated), so the caller falls back to exact algebra."""
    n = sp.Matrix(matrix).rows
    if n == 0:
        return True
    old = ctx.prec
    ctx.prec = prec
    try:
        try:
            balls = ball_matrix(matrix)
        except (Unsupported, KeyError):
            return None
        if not all(x.is_finite() for row in balls for x in row):
            return None
        coeffs = arb_mat(balls).charpoly().coeffs()[::-1]  # leading (monic) first

        def coef(k: int):
            return coeffs[k] if 0 <= k <= n else arb(0)

        for k in range(1, n + 1):
            minor = arb_mat([[coef(2 * (j + 1) - (i + 1)) for j in range(k)] for i in range(k)]).det()
            if minor < 0:
                return False
            if not minor > 0:
                return None
        return True
    finally:
        ctx.prec = old
