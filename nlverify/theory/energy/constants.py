"""The constants of the explicit gain thresholds, on the side each use needs.

An explicit condition (ε < ε*, σ < σ*, γ > γ*) is *proven* with sound constants — d_m no larger,
d_M, k_c, k_g no smaller than the true values (``theory.euler_lagrange.bounds``), eigenvalue
bounds outside the spectrum — and *refuted* only with optimistic ones, which lie on the other
side of the true values: the best sampled d_m, d_M, k_c, k_g and exact values inside the
spectrum. A threshold computed with optimistic constants is then beyond the true one, so a gain
past it fails for certain.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction

import sympy as sp

from nlverify.exact.eigen import eigenvalue_bound, rayleigh_quotient
from nlverify.theory.euler_lagrange.bounds import Bound

__all__ = ["eigenvalue", "bound_values", "toward_bound"]


def eigenvalue(M: sp.Matrix, side: str, *, sound: bool) -> sp.Rational | None:
    """λ_min (``side`` "lower") or λ_max ("upper") of the symmetric rational M, as a use needs it.

    ``sound``: a proven strict bound outside the spectrum (μ < λ_min, μ > λ_max; None when none
    is proven). Otherwise an exact value inside it (a Rayleigh quotient: ≥ λ_min, ≤ λ_max)."""
    if sound:
        return eigenvalue_bound(M, side, strict=True)
    return rayleigh_quotient(M, side)


def bound_values(bounds: Mapping[str, Bound], names: Sequence[str], *, sampled: bool) -> dict[str, sp.Rational] | str:
    """The bounds ``names`` as exact rationals (the floats' own values, no rounding): the sound
    values, or with ``sampled`` the best sampled ones; or a sentence naming the missing ones."""
    values = {b: bounds[b].best_sample if sampled else bounds[b].value for b in names}
    missing = [b for b, v in values.items() if v is None]
    if missing:
        return f"no {'sampled' if sampled else 'sound'} {', '.join(missing)}"
    return {b: sp.Rational(Fraction(v)) for b, v in values.items()}


def toward_bound(sampled: float) -> float:
    """A sampled value (float-evaluated) moved safely towards the bound's side before it is
    used to refute a condition: float evaluation error is far below this margin."""
    return sampled - 1e-9 * max(1.0, abs(sampled))
