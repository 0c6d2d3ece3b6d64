"""Lie derivatives and Lie brackets of vector fields on R^n: the algebra of feedback linearization.

Pure sympy, no I/O. Vector fields are ``n x 1`` matrices over the state symbols ``x``; scalar
functions are sympy expressions. Conventions follow the seed article:

    L_f h(x)   = dh/dx(x) . f(x)                              (Lie derivative, after Eq. (18))
    [f, g](x)  = dg/dx(x) f(x) - df/dx(x) g(x)                 (Lie bracket, Eq. (23))
    ad_f^0 g = g,   ad_f^k g = [f, ad_f^(k-1) g]               (before Theorem 1)

Every result is put through ``tidy`` (``sympy.cancel``: a canonical rational form over the
expression's transcendental atoms), which keeps iterated brackets from swelling without calling
``simplify`` on the hot path. Differentiation is sympy's own: the measured cost of these
operations is small next to the zero tests (see docs/notes-fl.md), so no symengine round trip
(which would drop the symbols' real=True assumption) is needed.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import sympy as sp

from nlverify.symbols.names import as_sympy

__all__ = [
    "tidy",
    "tidy_matrix",
    "jacobian",
    "lie_derivative",
    "lie_derivative_row",
    "iterated_lie_derivatives",
    "lie_bracket",
    "directional_derivative",
    "ad_sequence",
    "is_constant_field",
]


def tidy(expr: sp.Expr) -> sp.Expr:
    """A cheap canonical form: ``expand``, and ``cancel`` only when a sum sits in a denominator.

    Polynomial identities in the transcendental atoms (sin x1, cos x1, ...) come out as 0 after
    ``expand``; rational ones (the arm's D(q)^-1) need ``cancel``, which is several times slower
    on long sums with many atoms, so it is kept for those.
    """
    expr = as_sympy(expr)
    if expr.is_Atom or expr.is_number:
        return expr
    if _has_sum_denominator(expr):
        return sp.cancel(expr)  # expanding first would multiply out numerators for nothing
    return sp.expand(expr)


def _has_sum_denominator(expr: sp.Expr) -> bool:
    for p in expr.atoms(sp.Pow):
        if p.exp.is_negative and not p.base.is_number and not p.base.is_Symbol:
            return True
    return False


def tidy_matrix(m: sp.MatrixBase) -> sp.ImmutableMatrix:
    return sp.ImmutableMatrix(m.rows, m.cols, [tidy(e) for e in m])


def jacobian(field: sp.MatrixBase, x: Sequence[sp.Symbol]) -> sp.ImmutableMatrix:
    """d field / dx, an ``n x n`` matrix for an ``n x 1`` field (rows: components)."""
    return sp.ImmutableMatrix(sp.Matrix(field).jacobian(list(x)))


def lie_derivative(h: sp.Expr, f: sp.MatrixBase, x: Sequence[sp.Symbol]) -> sp.Expr:
    """L_f h = sum_i dh/dx_i f_i (memoized: relative degrees and z chains ask for the same ones)."""
    return _lie_derivative(as_sympy(h), tuple(f), tuple(x))


@lru_cache(maxsize=4096)
def _lie_derivative(h: sp.Expr, f: tuple[sp.Expr, ...], x: tuple[sp.Symbol, ...]) -> sp.Expr:
    symbols = h.free_symbols
    terms = []
    for xi, fi in zip(x, f):
        if xi in symbols and not (fi.is_Number and fi == 0):
            d = sp.diff(h, xi)
            if d != 0:
                terms.append(d * fi)
    return tidy(sp.Add(*terms))


def lie_derivative_row(h: sp.Expr, G: sp.MatrixBase, x: Sequence[sp.Symbol]) -> sp.ImmutableMatrix:
    """L_G h = (L_g1 h, ..., L_gm h), a ``1 x m`` row for the columns g_j of ``G``."""
    entries = list(G)  # row-major; column j is entries[j::m] (no matrix slicing per call)
    m = G.cols
    h = as_sympy(h)
    return sp.ImmutableMatrix(1, m, [_lie_derivative(h, tuple(entries[j::m]), tuple(x)) for j in range(m)])


def iterated_lie_derivatives(h: sp.Expr, f: sp.MatrixBase, x: Sequence[sp.Symbol], k: int) -> list[sp.Expr]:
    """[h, L_f h, ..., L_f^k h] (Eq. (21): S_(i+1) = L_f S_i)."""
    out = [tidy(h)]
    for _ in range(k):
        out.append(lie_derivative(out[-1], f, x))
    return out


def is_constant_field(v: sp.MatrixBase, x: Sequence[sp.Symbol]) -> bool:
    """No component depends on the state (parameters may appear)."""
    xs = set(x)
    return not any(e.free_symbols & xs for e in v)


def directional_derivative(field: sp.MatrixBase, v: sp.MatrixBase, x: Sequence[sp.Symbol]) -> list[sp.Expr]:
    """(d field / dx) v, column by column: sum over the j with v_j != 0 of v_j d field / dx_j.

    Never forms the n x n Jacobian: for sparse v (an input column, a constant ad-field) only a
    few partial derivatives are taken, which is most of the saving on the benchmark's chains.
    """
    out = [sp.Integer(0)] * len(field)
    entries = list(field)
    symbols = [e.free_symbols for e in entries]
    for xj, vj in zip(x, v):
        if vj == 0:
            continue
        for i, e in enumerate(entries):
            if xj in symbols[i]:
                out[i] += sp.diff(e, xj) * vj
    return out


def lie_bracket(f: sp.MatrixBase, g: sp.MatrixBase, x: Sequence[sp.Symbol], *,
                df: sp.MatrixBase | None = None) -> sp.ImmutableMatrix:
    """[f, g] = dg/dx f - df/dx g (Eq. (23)); ``df`` may pass a precomputed Jacobian of ``f``.

    Constant fields have zero Jacobians, and only the partial derivatives along non-zero
    components are taken; this keeps LTI-like parts (and the benchmark's chains) cheap.
    """
    n = len(f)
    out = [sp.Integer(0)] * n
    if not is_constant_field(g, x):
        out = [a + b for a, b in zip(out, directional_derivative(g, f, x))]
    if not is_constant_field(f, x):
        dfg = (list(sp.Matrix(df) * sp.Matrix(g)) if df is not None else directional_derivative(f, g, x))
        out = [a - b for a, b in zip(out, dfg)]
    return sp.ImmutableMatrix(n, 1, [tidy(e) for e in out])


def ad_sequence(f: sp.MatrixBase, g: sp.MatrixBase, x: Sequence[sp.Symbol], k: int, *,
                df: sp.MatrixBase | None = None) -> list[sp.ImmutableMatrix]:
    """[ad_f^0 g, ad_f^1 g, ..., ad_f^k g] (the fields of Theorem 1, condition 1)."""
    out = [tidy_matrix(sp.Matrix(g))]
    for _ in range(k):
        out.append(lie_bracket(f, out[-1], x, df=df))
    return out
