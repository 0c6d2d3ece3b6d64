"""Finish a semidefinite decrease with the invariance principle (Barbashin–Krasovskii–LaSalle).

Given V radially unbounded and positive definite, and -V' = z^T Q z with Q >= 0 exact, write
Q = L D L^T exactly, so -V' = sum_k D_k q_k(x)^2 with q_k = (L^T z)_k and D_k > 0. Then
{V' = 0} = {q_k = 0 for all k}. A solution staying in that set keeps every q_k and all their Lie
derivatives L_f^i q_k at zero, so the largest invariant set there lies in the real variety of the
ideal I = <q_k, L_f q_k, L_f^2 q_k, ...>. If each coordinate x_j lies in the radical of I (tested
exactly: 1 is in <I, 1 - t x_j>, a Groebner basis over QQ), the complex variety — hence the real
one — is {0}, and the loop is GAS. The seed proves its observer-based Rössler loop (Eqs. (82)-(83))
this way.

The Groebner bases come from FLINT's Buchberger (python-flint ``fmpz_mpoly_vec``: primitive
integer polynomials, i.e. the ideal over QQ) under explicit work limits, so a hard ideal ends in
"undecided" instead of a hang; sympy's ``groebner`` is the fallback for small loops (at most
``max_states`` states) when the limits are hit.
"""

from __future__ import annotations

import math

import sympy as sp
from flint import fmpz_mpoly_ctx, fmpz_mpoly_vec

from nlverify.exact.ldl import ldl_factors
from nlverify.certify.poly import lie_derivative, poly_to_expr, to_fraction

__all__ = ["invariance_argument"]

#: FLINT Buchberger limits: basis length, terms per polynomial, coefficient bits.
LIMITS = (400, 4000, 4096)


def _integer_dict(p) -> dict:
    """A QQ ring element as {exponent: integer}, scaled by the lcm of the denominators."""
    items = [(tuple(int(e) for e in k), to_fraction(v)) for k, v in p.items()]
    scale = math.lcm(*(c.denominator for _, c in items)) if items else 1
    return {k: int(c * scale) for k, c in items}


def _unit_ideal_flint(polys: list, n: int, j: int) -> bool | None:
    """Is 1 in <polys, 1 - t x_j> (t a new last variable)? None when the work limits are hit."""
    ctx = fmpz_mpoly_ctx.get(tuple(f"x{i}" for i in range(n)) + ("t",), "degrevlex")
    gens = [ctx.from_dict({k + (0,): c for k, c in d.items()}) for d in polys]
    one = tuple([0] * (n + 1))
    tx = tuple(1 if i in (j, n) else 0 for i in range(n + 1))
    gens.append(ctx.from_dict({one: 1, tx: -1}))
    basis, complete = fmpz_mpoly_vec(gens, ctx).buchberger_naive(limits=LIMITS)
    if any(basis[i].is_constant() and not basis[i].is_zero() for i in range(len(basis))):
        return True  # a nonzero constant in the ideal (valid whether or not the basis is complete)
    return False if complete else None


def invariance_argument(loop, blocks, *, depth: int | None = None, max_states: int = 6) -> tuple[bool, str]:
    """(True, why) when the largest invariant set in {V' = 0} is provably the origin; ``blocks``
    are the exact (basis, Q) with -V' = sum_b z_b^T Q_b z_b. ``depth`` (default max(3, n - 1),
    what a linear observability argument needs) bounds the order of the Lie derivatives."""
    if depth is None:
        depth = max(3, loop.n - 1)
    R, gens = loop.ring, loop.gens
    qs = []
    for basis, Q in blocks:
        factors, bad = ldl_factors(Q)
        if factors is None:
            return False, "the decrease Gram matrix is not PSD"
        L, D = factors
        zs = []
        for row in basis:
            term = R.one
            for g, e in zip(gens, row):
                term *= g ** int(e)
            zs.append(term)
        for k, d in enumerate(D):
            if d != 0:
                qk = R.zero
                for i in range(len(zs)):
                    if L[i][k] != 0:
                        c = to_fraction(L[i][k])
                        qk += R.domain.convert(sp.Rational(c.numerator, c.denominator)) * zs[i]
                qs.append(qk)
    generators = list(qs)
    frontier = list(qs)
    symbols = [sp.Symbol(n, real=True) for n in loop.names]
    t = sp.Dummy("t")
    undecided = False
    for level in range(depth + 1):
        polys = [_integer_dict(p) for p in generators if p]
        ok = True
        for j, x in enumerate(symbols):
            unit = _unit_ideal_flint(polys, loop.n, j)
            if unit is None and loop.n <= max_states:
                exprs = [poly_to_expr(p, symbols) for p in generators if p]
                G = sp.groebner(exprs + [1 - t * x], *symbols, t, order="grevlex", domain=sp.QQ)
                unit = len(G.exprs) == 1 and G.exprs[0] == 1
            if unit is None:
                undecided = True
            if not unit:
                ok = False
                break
        if ok:
            return True, (f"the ideal of the {len(qs)} factor(s) of -V' and their Lie derivatives up to "
                          f"order {level} has the origin as its only (complex) zero, so the largest "
                          "invariant set in {V' = 0} is the origin (LaSalle)")
        frontier = [lie_derivative(p, loop.f, gens) for p in frontier]
        generators += [p for p in frontier if p]
    if undecided:
        return False, (f"the Groebner bases of the ideal of the factors of -V' and their Lie derivatives hit the "
                       f"work limits {LIMITS} (basis length, terms, coefficient bits): the invariance argument "
                       "is undecided")
    return False, (f"the ideal of the factors of -V' and their Lie derivatives up to order {depth} "
                   "has zeros besides the origin: the invariance argument does not close")
