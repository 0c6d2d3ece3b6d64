"""SOS → SDP assembly and the exact layer, checked against hand-derived algebra (no solver)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import sympy as sp
from flint import fmpq

from nlverify.certify.basis import gram_basis
from nlverify.certify.conditions import Setup, build_program
from nlverify.exact.gram import gram_identity, project_gram
from nlverify.exact.ldl import is_psd
from nlverify.certify.loop import NotPolynomial, loop_from_field
from nlverify.certify.program import CONST, SOSProgram, assemble

F = Fraction


def Q(rows):
    return [[fmpq(F(x).numerator, F(x).denominator) for x in r] for r in rows]


def test_coefficient_matching_of_a_univariate_quartic():
    # p(x) = c0 x^4 + 2 x^2 + 1 with z = (1, x, x^2): z^T Q z has
    # x^0: Q00; x^1: 2 Q01; x^2: 2 Q02 + Q11; x^3: 2 Q12; x^4: Q22
    prog = SOSProgram(1)
    c0 = prog.variable("c0")
    poly = {(4,): {c0: F(1)}, (2,): {CONST: F(2)}, (0,): {CONST: F(1)}}
    prog.sos("p", poly, np.array([[0], [1], [2]]))
    data = assemble(prog)
    A = data.A_g.toarray()
    assert A.shape == (5, 9)  # five monomials, a 3x3 Gram matrix column-major
    rows = {int(np.flatnonzero(A[:, 0])[0]): "x^0"}
    # the column of Q_ij (column-major: i + 3 j) must hit the row of x^(i+j)
    for i in range(3):
        for j in range(3):
            col = A[:, i + 3 * j]
            assert col.sum() == 1
            r = int(np.flatnonzero(col)[0])
            assert r == i + j  # rows are sorted by monomial key = exponent
    assert list(data.b) == [1, 0, 2, 0, 0]
    Ac = data.A_c.toarray()
    assert Ac[4, 0] == 1 and Ac[:4, 0].tolist() == [0, 0, 0, 0]
    del rows


def test_multiplier_terms_are_shifted_products():
    # p + g * s = z^T Q z with g = x - 1 fixed and s = S00 over basis {1}: row x^1 gets -1, x^0 gets +1
    prog = SOSProgram(1)
    s = prog.gram("s", np.array([[0]]))
    prog.sos("p", {(2,): {CONST: F(1)}}, np.array([[0], [1]]), [(s, {(1,): F(1), (0,): F(-1)})])
    data = assemble(prog)
    A = data.A_g.toarray()
    # columns: s (1 entry), then Q (4 entries); rows x^0, x^1, x^2
    assert A[:, 0].tolist() == [1, -1, 0]
    assert data.b.tolist() == [0, 0, 1]


def test_newton_pruning_drops_monomials_that_cannot_carry_weight():
    # x^4 + x^2 y^2 + 1 (Motzkin-like support): y^2 alone can never appear, so y and y^2 go
    basis = {tuple(r) for r in gram_basis([(4, 0), (2, 2), (0, 0)], 2)}
    assert (0, 1) not in basis and (0, 2) not in basis
    assert {(2, 0), (1, 1), (0, 0)} <= basis


def test_lie_derivative_conditions_match_hand_algebra():
    # x' = -x + y, y' = -y; V = a x^2 + b x y + c y^2 (free). V' = 2a x(-x+y) + b(y(-x+y) - x y) + 2c y(-y)
    #   = -2a x^2 + (2a - 2b) x y + (b - 2c) y^2.  The decrease constraint is -V' - phi = z^T Q z.
    x, y = sp.symbols("x y", real=True)
    loop = loop_from_field([x, y], [-x + y, -y])
    prog, lay = build_program(loop, Setup("GAS", "quadratic"))
    dec = next(c for c in prog.constraints if c.name == "decrease")
    idx = {prog.var_names[v]: v for _, v in lay.v_vars}
    a, b, c = idx["V[2, 0]"], idx["V[1, 1]"], idx["V[0, 2]"]
    assert dec.poly[(2, 0)][a] == 2
    assert dec.poly[(1, 1)][a] == -2 and dec.poly[(1, 1)][b] == 2
    assert dec.poly[(0, 2)][b] == -1 and dec.poly[(0, 2)][c] == 2


def test_projection_restores_the_identity_exactly():
    basis = np.array([[1, 0], [0, 1]])
    target = {(2, 0): fmpq(1), (1, 1): fmpq(1, 3), (0, 2): fmpq(2)}
    approx = Q([[F(1) + F(1, 10**7), F(1, 6)], [F(1, 6) - F(1, 10**7), 2]])
    proj = project_gram(basis, approx, target)
    assert gram_identity(basis, proj, target) is None
    assert is_psd(proj)[0]


def test_projection_refuses_unreachable_monomials():
    assert project_gram(np.array([[1, 0]]), Q([[1]]), {(0, 2): fmpq(1)}) is None


def test_exact_psd_decisions():
    assert is_psd(Q([[1, 1], [1, 1]]))[0]                    # singular PSD
    assert not is_psd(Q([[1, 1], [1, F(999999, 1000000)]]))[0]  # det < 0 by 1e-6
    assert not is_psd(Q([[0, 1], [1, 5]]))[0]                 # zero pivot with a nonzero row
    assert not is_psd(Q([[-1]]))[0]


def test_rational_dynamics_are_multiplied_by_a_positive_denominator():
    x = sp.Symbol("x", real=True)
    loop = loop_from_field([x], [-x / (x**2 + 1)])
    assert str(loop.multiplier.as_expr()) == "x**2 + 1"
    assert "positive everywhere" in loop.multiplier_reason


def test_denominators_of_unknown_sign_and_trigonometry_are_refused():
    x = sp.Symbol("x", real=True)
    for f in (-x / (x - 2), -sp.sin(x)):
        try:
            loop_from_field([x], [f])
        except NotPolynomial:
            continue
        raise AssertionError(f"{f} accepted")


def test_clique_cover_of_a_path_and_sparse_bases():
    from nlverify.certify.basis import clique_cover, sparse_bases

    # the band graph of a chain x_i' = f(x_{i-1}, x_i, x_{i+1}): cliques {i-1, i, i+1}
    sets = [(0, 1), (0, 1, 2), (1, 2, 3), (2, 3)]
    assert sorted(clique_cover(sets, 4)) == [(0, 1, 2), (1, 2, 3)]
    # x0^2 + x0 x1 + x1^2 + x2^2 + x2 x3 + x3^2 splits into the blocks {x0, x1} and {x2, x3}
    support = [(2, 0, 0, 0), (1, 1, 0, 0), (0, 2, 0, 0), (0, 0, 2, 0), (0, 0, 1, 1), (0, 0, 0, 2)]
    blocks = sorted(sorted(map(tuple, b)) for b in sparse_bases(support, 4))
    assert blocks == [[(0, 0, 0, 1), (0, 0, 1, 0)], [(0, 1, 0, 0), (1, 0, 0, 0)]]


def test_joint_projection_over_blocks():
    from nlverify.exact.gram import project_grams

    b1, b2 = np.array([[1, 0]]), np.array([[1, 0], [0, 1]])
    # x^2 is fed by both blocks; x y and y^2 only by the second
    target = {(2, 0): fmpq(3), (1, 1): fmpq(1), (0, 2): fmpq(1)}
    out = project_grams([(b1, Q([[1]])), (b2, Q([[1, 0], [0, 1]]))], target)
    total_x2 = out[0][0][0] + out[1][0][0]
    assert total_x2 == 3 and out[1][0][1] + out[1][1][0] == 1 and out[1][1][1] == 1


def testscaled_diagonal_dominance_proves_sdd_matrices_and_refuses_indefinite_ones():
    from nlverify.exact.ldl import scaled_diagonal_dominance

    # [[1, 2], [2, 5]] is PD (det 1) but not diagonally dominant; d = M(Q)^-1 1 = (7, 3) gives
    # 1*7 > 2*3 and 5*3 > 2*7, so D^-1 Q D is strictly dominant
    assert scaled_diagonal_dominance(Q([[1, 2], [2, 5]]))
    assert not scaled_diagonal_dominance(Q([[1, 2], [2, 3]]))   # det -1: indefinite
    assert is_psd(Q([[4, 0, 0], [0, 0, 0], [0, 0, 1]]))[0]  # a zero row is dropped, not a failure
