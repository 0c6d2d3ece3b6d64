"""Exact decisions: Routh-Hurwitz against hand-computed characteristic polynomials."""

import sympy as sp

from nlverify.exact.decide import decide_zero, exact_rank
from nlverify.interval.hurwitz import routh_hurwitz


def test_hurwitz_stable_second_order():
    # s^2 + 3 s + 2 = (s + 1)(s + 2)
    assert routh_hurwitz(sp.Matrix([[0, 1], [-2, -3]]))[0] is True


def test_center_is_not_hurwitz():
    # s^2 + 2: eigenvalues +-i sqrt(2) on the imaginary axis
    assert routh_hurwitz(sp.Matrix([[0, 1], [-2, 0]]))[0] is False


def test_saddle_is_not_hurwitz():
    assert routh_hurwitz(sp.Matrix([[0, 1], [2, -3]]))[0] is False


def test_undamped_block_makes_fourth_order_not_hurwitz():
    # (s^2 + 10981/100 + ...) coupled to a damped block: the link part has no damping
    m = sp.Matrix([[0, 1, 0, 0], [-sp.Rational(10981, 100), 0, 100, 0], [0, 0, 0, 1], [0, 0, -20, -10]])
    assert routh_hurwitz(m)[0] is False


def test_tiny_positive_margin_is_still_decided_exactly():
    eps = sp.Rational(1, 10**40)
    assert routh_hurwitz(sp.Matrix([[-eps, 1], [-1, -eps]]))[0] is True
    assert routh_hurwitz(sp.Matrix([[eps, 1], [-1, eps]]))[0] is False


def test_decide_zero_and_rank():
    assert decide_zero(sp.sin(sp.pi)) is True
    assert decide_zero(sp.sin(1)) is False
    assert decide_zero(sp.sqrt(2) ** 2 - 2) is True
    assert exact_rank(sp.Matrix([[1, 2], [2, 4]])) == 1
    assert exact_rank(sp.Matrix([[1, 2], [2, 4 + sp.Rational(1, 10**30)]])) == 2


def test_zero_as_a_rational_function_of_transcendental_parts():
    # gravity at a set-point cancelled term by term: zero whatever sin(157/200) is worth
    s1, s2, c = sp.sin(sp.Rational(157, 200)), sp.sin(sp.Rational(589, 250)), sp.cos(sp.Rational(1571, 1000))
    den = 3 - c**2
    value = (2 * s1 - 3 * s2) / den + (6 * s2 - 4 * s1) / (2 * den)
    assert decide_zero(value) is True
    # and a genuinely non-zero combination is not mistaken for zero
    assert decide_zero((2 * s1 - 3 * s2) / den) is False
