"""EL plants: Christoffel construction (Eqs. (46)-(47)) against hand-derived C, property P1."""

import sympy as sp

from nlverify.model.euler_lagrange import coriolis, el_plant, gravity, inertia_derivative, total_energy
from nlverify.symbols.names import symbol

q1, q2, dq1, dq2, a1, a2, a3, b1, b2, g0 = (symbol(n) for n in
                                             "q1 q2 dq1 dq2 a1 a2 a3 b1 b2 g0".split())
D = sp.Matrix([[a1 + 2 * a2 * sp.cos(q2), a3 + a2 * sp.cos(q2)], [a3 + a2 * sp.cos(q2), a3]])
V = b1 * g0 * (1 - sp.cos(q1)) + b2 * g0 * (1 - sp.cos(q1 + q2))


def test_two_link_coriolis_matches_hand_derivation():
    # Spong/Kelly form: h = -a2 sin q2, C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]]
    h = -a2 * sp.sin(q2)
    expected = sp.Matrix([[h * dq2, h * (dq1 + dq2)], [-h * dq1, 0]])
    C = coriolis(D, (q1, q2), (dq1, dq2))
    assert sp.simplify(C - expected) == sp.zeros(2, 2)


def test_skew_symmetry_P1():
    C = sp.Matrix(coriolis(D, (q1, q2), (dq1, dq2)))
    N = sp.Matrix(inertia_derivative(D, (q1, q2), (dq1, dq2))) - 2 * C
    assert sp.simplify(N + N.T) == sp.zeros(2, 2)


def test_three_dof_skew_symmetry_general_inertia():
    # A non-trivial 3x3 inertia depending on all coordinates: P1 is a theorem for Christoffel C.
    x = [symbol(f"x{i}") for i in range(3)]
    v = [symbol(f"v{i}") for i in range(3)]
    Dg = sp.Matrix([[3 + sp.cos(x[1]), sp.sin(x[2]), 0], [sp.sin(x[2]), 2 + x[0] ** 2, sp.cos(x[0])],
                    [0, sp.cos(x[0]), 5]])
    N = sp.Matrix(inertia_derivative(Dg, x, v)) - 2 * sp.Matrix(coriolis(Dg, x, v))
    assert sp.simplify(N + N.T) == sp.zeros(3, 3)


def test_gravity_and_energy():
    assert sp.simplify(sp.Matrix(gravity(V, (q1, q2))) - sp.Matrix(
        [b1 * g0 * sp.sin(q1) + b2 * g0 * sp.sin(q1 + q2), b2 * g0 * sp.sin(q1 + q2)])) == sp.zeros(2, 1)
    H = total_energy(D, V, (dq1, dq2))
    assert sp.simplify(H - (sp.Rational(1, 2) * (a1 + 2 * a2 * sp.cos(q2)) * dq1**2
                            + (a3 + a2 * sp.cos(q2)) * dq1 * dq2 + a3 * dq2**2 / 2 + V)) == 0


def test_state_space_form_reproduces_the_lagrange_equations():
    # D q'' + C q' + g + R q' = u, solved for q''
    r = symbol("r")
    u1, u2 = symbol("u1"), symbol("u2")
    plant = el_plant((q1, q2), (dq1, dq2), (u1, u2), D, V, R=sp.diag(r, 0))
    accel = sp.Matrix(plant.vector_field(sp.Matrix([u1, u2])))[2:, :]
    C = sp.Matrix(coriolis(D, (q1, q2), (dq1, dq2)))
    residual = D * accel + C * sp.Matrix([dq1, dq2]) + sp.Matrix(gravity(V, (q1, q2))) \
        + sp.diag(r, 0) * sp.Matrix([dq1, dq2]) - sp.Matrix([u1, u2])
    assert sp.simplify(residual) == sp.zeros(2, 1)
    assert plant.kind == "euler_lagrange" and plant.states == (q1, q2, dq1, dq2)
