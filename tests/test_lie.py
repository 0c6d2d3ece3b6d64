"""Lie derivatives and brackets (Eq. (23)) against hand-derived algebra and textbook identities."""

import sympy as sp

from nlverify.symbols.names import symbol
from nlverify.theory.feedback_linearization.lie import ad_sequence, lie_bracket, lie_derivative, lie_derivative_row

x1, x2, x3, x4 = (symbol(f"x{i}") for i in range(1, 5))
I, J, m, g0, l, k = (symbol(s) for s in ("I", "J", "m", "g0", "l", "k"))
X2 = (x1, x2)
X4 = (x1, x2, x3, x4)


def zero(e) -> bool:
    return sp.simplify(e) == 0


def test_lie_derivative_by_hand():
    # L_f (x1 x2) along the rotation f = (x2, -x1): x2 * x2 + x1 * (-x1)
    f = sp.Matrix([x2, -x1])
    assert zero(lie_derivative(x1 * x2, f, X2) - (x2**2 - x1**2))


def test_lie_derivative_row_has_one_entry_per_input():
    G = sp.Matrix([[1, 0], [x1, sp.cos(x2)]])
    row = lie_derivative_row(x2**2, G, X2)
    assert row.shape == (1, 2)
    assert zero(row[0] - 2 * x2 * x1) and zero(row[1] - 2 * x2 * sp.cos(x2))


def test_bracket_sign_convention_of_eq_23():
    # pendulum f = (x2, -sin x1), g = (0, 1): [f, g] = dg/dx f - df/dx g = -(1, 0)
    f = sp.Matrix([x2, -sp.sin(x1)])
    g = sp.Matrix([0, 1])
    assert list(lie_bracket(f, g, X2)) == [-1, 0]
    assert list(lie_bracket(g, f, X2)) == [1, 0]


def test_bracket_of_two_state_dependent_fields():
    # [x1 d/dx2, x2 d/dx1]: dg/dx f - df/dx g with f = (0, x1), g = (x2, 0)
    # dg/dx = [[0, 1], [0, 0]] -> dg/dx f = (x1, 0); df/dx = [[0, 0], [1, 0]] -> df/dx g = (0, x2)
    f = sp.Matrix([0, x1])
    g = sp.Matrix([x2, 0])
    assert list(lie_bracket(f, g, X2)) == [x1, -x2]


def test_bracket_is_antisymmetric_and_satisfies_jacobi():
    a = sp.Matrix([x2 * x3, sp.sin(x1), x1**2])
    b = sp.Matrix([1, x3, x1 * x2])
    c = sp.Matrix([sp.exp(x2), 0, x1])
    X = (x1, x2, x3)
    br = lambda u, v: lie_bracket(u, v, X)  # noqa: E731
    assert all(zero(e) for e in br(a, b) + br(b, a))
    jacobi = br(a, br(b, c)) + br(b, br(c, a)) + br(c, br(a, b))
    assert all(zero(e) for e in jacobi)


def test_ad_sequence_of_the_flexible_joint_by_hand():
    # Example 1: g = e4/J is constant, so ad_f^k g = -df/dx ad_f^(k-1) g, with the columns
    # df/dx3 = (0, k/I, 0, -k/J), df/dx2 = e1, df/dx4 = e3:
    #   ad g = -e3/J,  ad^2 g = (0, k/(I J), 0, -k/J^2),  ad^3 g = (-k/(I J), 0, k/J^2, 0)
    f = sp.Matrix([x2, -(m * g0 * l / I) * sp.sin(x1) - (k / I) * (x1 - x3), x4, (k / J) * (x1 - x3)])
    g = sp.Matrix([0, 0, 0, 1 / J])
    ads = ad_sequence(f, g, X4, 3)
    expected = [
        [0, 0, 0, 1 / J],
        [0, 0, -1 / J, 0],
        [0, k / (I * J), 0, -k / J**2],
        [-k / (I * J), 0, k / J**2, 0],
    ]
    for got, want in zip(ads, expected):
        assert all(zero(a - b) for a, b in zip(got, want))


def test_ad_sequence_of_a_linear_field_is_minus_a_to_the_k_b():
    A = sp.Matrix([[0, 1, 0], [-2, -3, 1], [1, 0, -1]])
    b = sp.Matrix([0, 1, 1])
    x = sp.Matrix([x1, x2, x3])
    ads = ad_sequence(A * x, b, (x1, x2, x3), 3)
    for kk, v in enumerate(ads):
        assert list(v - (-A) ** kk * b) == [0, 0, 0]
