"""Whitened coordinates u (ξ = T u, TᵀPT ≈ I) for the box covers, and the guard on the loop's size.

In u the sublevel sets of V are nearly balls, which axis-aligned boxes cover far better than the
original thin ellipsoids. T is any invertible rational matrix (a float Cholesky factor proposes
it), so nothing depends on how good the approximation is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from nlverify.theory.regions.quadratic_v import proposed
from nlverify.theory.regions.refused import Refused

__all__ = ["Whitened", "whitening", "whiten", "MAX_FIELD_OPS", "field_size_guard", "size_guard"]


@dataclass(frozen=True)
class Whitened:
    """The loop in u with ξ = T u, T rational with TᵀPT ≈ I: sublevel sets of V are then nearly
    balls, which axis-aligned boxes cover far better than the original thin ellipsoids."""

    u: tuple[sp.Symbol, ...]
    T: sp.Matrix
    F0: sp.Matrix
    G: sp.Matrix
    P: sp.Matrix
    V: sp.Expr
    A: sp.Matrix
    dq: tuple[sp.Expr, ...]


def whitening(P: sp.Matrix) -> sp.Matrix:
    """A rational T ≈ L⁻ᵀ (P = LLᵀ in floats), lower-triangular part rounded; invertible because its
    diagonal is non-zero (triangular)."""
    Pf = np.array(sp.Matrix(P).evalf(30), dtype=float)
    Tf = np.linalg.inv(np.linalg.cholesky(Pf)).T  # upper triangular
    k = Pf.shape[0]
    T = sp.Matrix(k, k, lambda i, j: proposed(Tf[i, j]) if j >= i else sp.Integer(0))
    if any(T[i, i] == 0 for i in range(k)):
        raise Refused("internal: the whitening matrix is singular")
    return T


def whiten(xi, F0: sp.Matrix, G: sp.Matrix | None, P: sp.Matrix, A: sp.Matrix, dq_index) -> Whitened:
    T = whitening(P)
    u = tuple(sp.Symbol(f"u{i + 1}", real=True) for i in range(len(xi)))
    sub = dict(zip(xi, list(T * sp.Matrix(u))))
    Ti = T.inv()
    F0u = Ti * F0.xreplace(sub)
    Gu = Ti * G.xreplace(sub) if G is not None else sp.zeros(len(xi), 1)
    Pu = T.T * P * T
    uu = sp.Matrix(u)
    Vu = sp.expand((uu.T * Pu * uu)[0])
    dq = tuple(sp.expand(e) for e in (T * uu)[list(dq_index), 0]) if dq_index else ()
    return Whitened(u, T, F0u, Gu, Pu, Vu, Ti * A * T, dq)


# Measured: a one-link loop's whitened field has about 80 operations, the two-link Pelican's about
# 3900; with -V' in product form through the compiled evaluator (forward-mode Hessian, nothing
# expanded symbolically) the Pelican observer loop proves ball 0.1 in about 3 s. The guard only
# stops loops whose set-up alone would take minutes.
MAX_FIELD_OPS = 20000


def size_guard(wh: Whitened) -> None:
    ops = int(sp.count_ops(wh.F0)) + int(sp.count_ops(wh.G))
    if ops > MAX_FIELD_OPS:
        raise Refused(f"the loop's field in whitened coordinates has {ops} operations (limit {MAX_FIELD_OPS}): "
                      f"compiling -V' with its Hessian for this {len(wh.u)}-state loop is beyond the claim's "
                      "budget; a smaller version of the design is supported")


def field_size_guard(F: sp.Matrix) -> None:
    """Refuse a field in ξ whose set-up (interval Hessians of every component) would take minutes."""
    ops = int(sp.count_ops(F))
    if ops > MAX_FIELD_OPS:
        raise Refused(f"the loop's field has {ops} operations (limit {MAX_FIELD_OPS})")
