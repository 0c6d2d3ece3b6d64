"""Rational bounds of eigenvalues, proven exactly: one contract for every engine.

``eigenvalue_bound(M, "upper")`` is a rational μ with μI − M ⪰ 0 (so μ ≥ λ_max(M)); "lower" a μ
with M − μI ⪰ 0 (μ ≤ λ_min(M)); ``strict=True`` proves ≻ instead (μ > λ_max, μ < λ_min). A float
eigenvalue only proposes μ (nudged outward by a slack, rounded by ``exact.rounding``); the exact
LDLᵀ of ``exact.ldl`` decides. None when M is not a symmetric rational matrix or no proposal is
proven; callers that need μ > 0 check that themselves.

``rayleigh_quotient`` is the other side: an exact value *inside* [λ_min, λ_max] (for refutations
and optimistic constants), ``norm_bound`` a proven k ≥ ‖M‖₂, ``containment_factor`` a λ with
λP0 − P ≻ 0 ({yᵀP0y ≤ c} ⊆ {yᵀPy ≤ λc}).
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.exact.ldl import positive_definite, positive_semidefinite, rational_matrix
from nlverify.exact.rounding import above, as_sympy, below, nearest

__all__ = ["eigenvalue_bound", "rayleigh_quotient", "norm_bound", "containment_factor", "largest_shift", "SLACKS"]

#: Relative slacks by which a float eigenvalue is pushed outward before it is proven, tightest first.
SLACKS = (1e-9, 1e-6, 1e-3, 1e-1)


def _floats(M: sp.MatrixBase) -> np.ndarray:
    A = np.array(sp.Matrix(M).evalf(30), dtype=float)
    return (A + A.T) / 2


def _proven(M: sp.Matrix, mu: sp.Rational, side: str, strict: bool) -> bool:
    n = M.rows
    gap = mu * sp.eye(n) - M if side == "upper" else M - mu * sp.eye(n)
    return (positive_definite(gap) if strict else positive_semidefinite(gap)).holds is True


def eigenvalue_bound(M: sp.MatrixBase, side: str, *, strict: bool = False) -> sp.Rational | None:
    """A proven rational bound of λ_max ("upper") or λ_min ("lower") of the symmetric rational M."""
    if side not in ("upper", "lower"):
        raise ValueError(f"side must be 'upper' or 'lower', received {side!r}")
    M = sp.Matrix(M)
    if M.rows != M.cols or M != M.T or rational_matrix(M) is None:
        return None
    if M.rows == 0:
        return None
    ev = np.linalg.eigvalsh(_floats(M))
    lam = float(ev.max() if side == "upper" else ev.min())
    for slack in SLACKS:
        step = slack * max(1.0, abs(lam))
        mu = as_sympy(above(lam + step, 10) if side == "upper" else below(lam - step, 10))
        if _proven(M, mu, side, strict):
            return mu
    return None


def rayleigh_quotient(M: sp.MatrixBase, side: str) -> sp.Rational:
    """vᵀMv / vᵀv for a rationalized float eigenvector v of the extreme eigenvalue on ``side``:
    exactly a value in [λ_min, λ_max], so ≤ λ_max and ≥ λ_min whatever the float error."""
    M = sp.Matrix(M)
    w, vecs = np.linalg.eigh(_floats(M))
    col = vecs[:, int(np.argmax(w) if side == "upper" else np.argmin(w))]
    v = sp.Matrix([as_sympy(nearest(float(x))) for x in col])
    return (v.T * M * v)[0, 0] / (v.T * v)[0, 0]


def norm_bound(M: sp.MatrixBase) -> sp.Rational | None:
    """A rational k ≥ ‖M‖₂, proven by k²I − MᵀM ⪰ 0 (floats only propose k)."""
    M = sp.Matrix(M)
    if rational_matrix(M) is None:
        return None
    G = M.T * M
    guess = float(np.linalg.norm(np.array(M.evalf(30), dtype=float), 2))
    for slack in SLACKS:
        k = as_sympy(above(guess * (1 + slack) + 1e-12, 10))
        if positive_semidefinite(k**2 * sp.eye(G.rows) - G).holds:
            return k
    return None


def containment_factor(P0: sp.MatrixBase, P: sp.MatrixBase) -> sp.Rational | None:
    """A rational λ with λP0 − P ≻ 0, so {yᵀP0y ≤ c} ⊆ {yᵀPy ≤ λc} (P0 ≻ 0; a float λ_max(P0⁻¹P)
    proposes it)."""
    P0, P = sp.Matrix(P0), sp.Matrix(P)
    try:
        Li = np.linalg.inv(np.linalg.cholesky(_floats(P0)))
    except np.linalg.LinAlgError:
        return None
    lam = float(np.linalg.eigvalsh(Li @ _floats(P) @ Li.T).max())
    for slack in SLACKS[1:]:
        mu = as_sympy(above(lam * (1 + slack), 10))
        if positive_definite(mu * P0 - P).holds:
            return mu
    return None


def largest_shift(M: sp.MatrixBase, W: sp.MatrixBase, steps: int = 40) -> sp.Rational | None:
    """The largest δ > 0 (to bisection accuracy) with M − δ W ⪰ 0, each step decided exactly; None
    when M itself is not ⪰ 0 or no δ > 0 is found (an output-strict-passivity margin, Prop. 1)."""
    M, W = sp.Matrix(M), sp.Matrix(W)

    def exact_psd(A):
        return positive_semidefinite(A).holds

    if not exact_psd(M):
        return None
    good, bad = sp.Integer(0), sp.Integer(1)
    for _ in range(60):
        if not exact_psd(M - bad * W):
            break
        good, bad = bad, bad * 2
    else:
        return good
    for _ in range(steps):
        mid = (good + bad) / 2
        if exact_psd(M - mid * W):
            good = mid
        else:
            bad = mid
    if not good > 0:
        return None
    for den in (1, 10, 100, 1000, 10**4, 10**6):  # prefer a short rational that still passes
        short = as_sympy(Fraction(int(good.p), int(good.q)).limit_denominator(den))
        if short >= good * (1 - sp.Rational(1, 10**6)) and exact_psd(M - short * W):
            return short
    return good
