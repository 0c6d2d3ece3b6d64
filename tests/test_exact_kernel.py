"""The trusted exact kernel (exact.ldl, exact.eigen, exact.rounding) against independent truth:
hand-derived matrices and exact characteristic-polynomial roots computed by sympy's real-root
isolation (not by the code under test)."""

from __future__ import annotations

import math
import random
from fractions import Fraction

import pytest
import sympy as sp

from nlverify.exact.eigen import containment_factor, eigenvalue_bound, norm_bound, rayleigh_quotient
from nlverify.exact.ldl import positive_definite, positive_semidefinite
from nlverify.exact.rounding import DENOMINATORS, above, below, nearest

R = sp.Rational


def exact_eigenvalues(M):
    """Real roots of the characteristic polynomial, isolated exactly (sympy's real_roots)."""
    lam = sp.Symbol("lam")
    return sp.Poly(sp.Matrix(M).charpoly(lam).as_expr(), lam).real_roots()


def test_definiteness_of_hand_matrices():
    assert positive_definite(sp.Matrix([[2, 1], [1, 2]])).holds is True        # eigenvalues 1, 3
    assert positive_definite(sp.Matrix([[1, 2], [2, 1]])).holds is False       # eigenvalues 3, -1
    assert positive_definite([[1, 1], [1, 1]]).holds is False                  # eigenvalues 0, 2
    assert "zero pivot" in positive_definite([[1, 1], [1, 1]]).reason
    assert positive_semidefinite([[1, 1], [1, 1]]).holds is True
    assert positive_semidefinite([[0, 1], [1, 0]]).holds is False              # eigenvalues -1, 1
    assert positive_definite([[R(1, 3), 0], [0, Fraction(1, 7)]]).holds is True
    assert positive_definite([[]]).holds is True or positive_definite([]).holds is True


def test_definiteness_refuses_what_it_cannot_decide():
    assert positive_definite(sp.Matrix([[sp.sqrt(2), 0], [0, 1]])).holds is None
    assert positive_definite(sp.Matrix([[1.0, 0], [0, 1]])).holds is None      # a float is not exact
    asym = positive_definite(sp.Matrix([[1, 1], [-1, 1]]))                     # x'Mx = |x|^2 > 0, yet not symmetric
    assert asym.holds is False and "not symmetric" in asym.reason


@pytest.mark.parametrize("seed", range(12))
def test_eigenvalue_bounds_are_on_the_right_side_of_the_exact_roots(seed):
    rng = random.Random(seed)
    n = rng.randint(1, 4)
    A = sp.Matrix(n, n, lambda i, j: R(rng.randint(-9, 9), rng.randint(1, 5)))
    M = (A + A.T) / 2
    roots = exact_eigenvalues(M)
    lo, hi = min(roots), max(roots)
    for strict in (False, True):
        up, down = eigenvalue_bound(M, "upper", strict=strict), eigenvalue_bound(M, "lower", strict=strict)
        assert up is not None and down is not None
        assert (up > hi) if strict else (up >= hi)
        assert (down < lo) if strict else (down <= lo)
        assert float(up - hi) <= 1e-3 * max(1, abs(float(hi))) and float(lo - down) <= 1e-3 * max(1, abs(float(lo)))
    q_up, q_down = rayleigh_quotient(M, "upper"), rayleigh_quotient(M, "lower")
    assert lo <= q_down <= q_up <= hi


def test_eigenvalue_bound_of_an_exact_double_eigenvalue():
    M = sp.eye(3) * 2
    assert eigenvalue_bound(M, "upper") >= 2 and eigenvalue_bound(M, "upper", strict=True) > 2
    assert eigenvalue_bound(M, "lower") <= 2 and eigenvalue_bound(M, "lower", strict=True) < 2


def test_eigenvalue_bound_refuses_non_symmetric_and_irrational():
    assert eigenvalue_bound(sp.Matrix([[1, 2], [0, 1]]), "upper") is None
    assert eigenvalue_bound(sp.Matrix([[sp.pi]]), "upper") is None


def test_norm_bound_and_containment():
    M = sp.Matrix([[3, 0], [0, -4]])
    k = norm_bound(M)
    assert k >= 4 and k < 4.001
    P0, P = sp.diag(1, 1), sp.diag(2, R(1, 2))                                 # lambda_max(P0^-1 P) = 2
    lam = containment_factor(P0, P)
    assert lam > 2 and lam < 2.01


@pytest.mark.parametrize("x", [0.1, -0.1, 1 / 3, 2.0 ** -40, -123456.789, 6.02e23, 1e-300])
def test_directed_rounding_is_on_its_side(x):
    lo, hi = below(x), above(x)
    assert lo <= Fraction(x) <= hi
    assert abs(float(hi - lo)) <= 2e-6 * abs(x)
    assert abs(float(nearest(x, 10**6)) - x) <= 1e-6 * max(1.0, abs(x))


def test_rounding_refuses_non_finite_and_schedule_is_coarse_first():
    for bad in (math.inf, -math.inf, math.nan):
        with pytest.raises(ValueError):
            below(bad)
        with pytest.raises(ValueError):
            nearest(bad)
    assert list(DENOMINATORS) == sorted(DENOMINATORS)
