"""Feedback linearization (Theorem 1, multi-input form, relative degree) against hand-derived algebra.

Every expected value below is derived by hand in the comments, never captured from the engine.
The last part runs the shipped specs (and broken variants) through load_spec + verify_spec.
"""

from pathlib import Path

import pytest
import sympy as sp

from nlverify.errors import SpecError
from nlverify.symbols.names import symbol
from nlverify.pipeline import verify_spec
from nlverify.results import Status
from nlverify.pipeline import load_spec
from nlverify.theory.feedback_linearization.conditions import (
    AffineSystem,
    feedback_linearization,
    io_linearization,
    relative_degree,
)

SPECS = Path(__file__).resolve().parent.parent / "specs"

x1, x2, x3, x4 = (symbol(f"x{i}") for i in range(1, 5))
I, J, m, g0, l, k = (symbol(s) for s in ("I", "J", "m", "g0", "l", "k"))
X4 = (x1, x2, x3, x4)
FJ_VALUES = {I: 1, J: 1, m: 1, g0: sp.Rational(981, 100), l: 1, k: 100}


def zero(e) -> bool:
    return sp.simplify(e) == 0


def flexible_joint(values=FJ_VALUES) -> AffineSystem:
    """Eq. (28) with ERRATA item 1 (gravity term over I)."""
    f = sp.ImmutableMatrix([x2, -(m * g0 * l / I) * sp.sin(x1) - (k / I) * (x1 - x3), x4, (k / J) * (x1 - x3)])
    G = sp.ImmutableMatrix([[0], [0], [0], [1 / J]])
    return AffineSystem(X4, f, G, (0, 0, 0, 0), values)


# Hand derivation for Example 1 (S1 = x1):
#   z3 = -(m g0 l / I) sin x1 - (k / I)(x1 - x3)                          Eq. (31)
#   z4 = -(m g0 l / I) x2 cos x1 - (k / I)(x2 - x4)                       Eq. (32)
#   L_g z4 = (k / I)(1 / J);   L_f z4 = (m g0 l / I) sin x1 (x2^2 + (m g0 l / I) cos x1 + k / I)
#                                      + (k / I)(x1 - x3)((m g0 l / I) cos x1 + k / I + k / J)
#   alpha = -(L_g z4)^-1 L_f z4 (ERRATA item 2),  beta = I J / k
Z_HAND = [
    x1,
    x2,
    -(m * g0 * l / I) * sp.sin(x1) - (k / I) * (x1 - x3),
    -(m * g0 * l / I) * x2 * sp.cos(x1) - (k / I) * (x2 - x4),
]
LFZ4_HAND = ((m * g0 * l / I) * sp.sin(x1) * (x2**2 + (m * g0 * l / I) * sp.cos(x1) + k / I)
             + (k / I) * (x1 - x3) * ((m * g0 * l / I) * sp.cos(x1) + k / I + k / J))
ALPHA_HAND = -(I * J / k) * LFZ4_HAND
BETA_HAND = I * J / k


def _scale_of(S1):
    """S1 = c * x1 for a non-zero constant c (a linearizing output is unique up to such maps here)."""
    c = sp.diff(S1, x1)
    assert c.free_symbols.isdisjoint(X4) and c != 0
    assert zero(S1 - c * x1)
    return c


# ------------------------------------------------------------------------------------------------
# Example 1
# ------------------------------------------------------------------------------------------------
def test_example_1_is_linearizable_with_s1_x1_and_the_hand_derived_z():
    r = feedback_linearization(flexible_joint())  # no output given: S1 is constructed
    assert r.holds is True and r.full_rank is True and r.involutive is True
    c = _scale_of(r.output[0])
    for got, want in zip(r.z, Z_HAND):
        assert zero(got - c * want)
    # alpha does not depend on the scale of S1; beta scales with 1 / c
    assert zero(r.alpha[0] - ALPHA_HAND)
    assert zero(r.beta[0, 0] - BETA_HAND / c)
    assert r.brunovsky is True
    assert r.jacobian_rank_at_x0 == 4
    assert r.gain_where.startswith("global")


def test_example_1_given_output_x1_is_verified():
    r = feedback_linearization(flexible_joint(), [x1])
    assert r.holds is True
    assert r.output[0] == x1
    assert "relative degree 4" in r.output_note
    assert all(zero(a - b) for a, b in zip(r.z, Z_HAND))


def test_example_1_closed_loop_really_is_brunovsky():
    # Independent of the engine's own proof: differentiate z along f + g (alpha + beta v).
    r = feedback_linearization(flexible_joint(), [x1])
    v = sp.Symbol("v")
    sysm = flexible_joint()
    xdot = sp.Matrix(sysm.f) + sp.Matrix(sysm.G) * (r.alpha[0] + r.beta[0, 0] * v)
    zdot = sp.Matrix(r.z).jacobian(X4) * xdot
    expected = [r.z[1], r.z[2], r.z[3], v]
    assert all(zero(a - b) for a, b in zip(zdot, expected))


def test_the_seed_printed_alpha_sign_does_not_linearize():
    # ERRATA item 2: with +(L_g S4)^-1 L_f S4 the last equation is z4' = 2 L_f z4 + v, not v.
    sysm = flexible_joint()
    v = sp.Symbol("v")
    wrong = -ALPHA_HAND
    xdot = sp.Matrix(sysm.f) + sp.Matrix(sysm.G) * (wrong + BETA_HAND * v)
    z4dot = (sp.Matrix([Z_HAND[3]]).jacobian(X4) * xdot)[0]
    at = {**FJ_VALUES, x1: sp.Rational(1, 3), x2: 0, x3: 0, x4: 0, v: 0}
    assert sp.nsimplify(z4dot.xreplace(at)).evalf() != 0   # non-zero at one point: not identically v


def test_example_1_with_symbolic_parameters_decided_at_the_spec_values():
    # k = 0 disconnects the motor: the rank condition fails (fields span only the motor side).
    r = feedback_linearization(flexible_joint({**FJ_VALUES, k: 0}))
    assert r.holds is False and r.full_rank is False


# ------------------------------------------------------------------------------------------------
# not linearizable
# ------------------------------------------------------------------------------------------------
B, Gr = symbol("B"), symbol("G")


def ball_and_beam() -> AffineSystem:
    f = sp.ImmutableMatrix([x2, B * (x1 * x4**2 - Gr * sp.sin(x3)), x4, 0])
    return AffineSystem(X4, f, sp.ImmutableMatrix([[0], [0], [0], [1]]), (0, 0, 0, 0),
                        {B: sp.Rational(7143, 10000), Gr: sp.Rational(981, 100)})


def test_ball_and_beam_fails_involutivity_but_not_rank():
    r = feedback_linearization(ball_and_beam())
    assert r.holds is False
    assert r.full_rank is True          # ad^k g, k = 0..3, independent at 0 (hand: det = -B^2 G^2)
    assert r.involutive is False
    g2 = [lv for lv in r.levels if lv.index == 2][0]
    assert "[g, ad_f^1 g]" in g2.involutive_note


def test_ball_and_beam_output_r_has_no_relative_degree_at_the_origin():
    # L_g L_f^2 r = 2 B r dtheta: zero at the origin, not identically (Hauser et al. 1992)
    rd = relative_degree(ball_and_beam(), x1)
    assert rd.value is None and rd.status == "undefined at x0"


def test_rank_condition_failing_at_x0_only():
    # x1' = x2^3, x2' = u: ad_f g = (-3 x2^2, 0) vanishes at 0 only
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2**3, 0]), sp.ImmutableMatrix([[0], [1]]), (0, 0))
    r = feedback_linearization(s)
    assert r.holds is False and r.full_rank is False
    assert r.levels[1].constant_rank is False


def test_same_plant_about_a_point_where_the_rank_is_full():
    # about x0 = (0, 1) with u0 = 0: f(x0) = (1, 0) != 0 and g(x0) = e2, so no constant input makes
    # it an equilibrium: the problem is not posed, and the engine must not pass it.
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2**3, 0]), sp.ImmutableMatrix([[0], [1]]), (0, 1))
    assert feedback_linearization(s).holds is None


def test_involutivity_failing_with_full_rank():
    # x1' = x2 + x3^2, x2' = x3, x3' = u: [g, ad_f g] = (-2, 0, 0) not in span{e3, (-2 x3, -1, 0)}
    s = AffineSystem((x1, x2, x3), sp.ImmutableMatrix([x2 + x3**2, x3, 0]),
                     sp.ImmutableMatrix([[0], [0], [1]]), (0, 0, 0))
    r = feedback_linearization(s)
    assert r.holds is False and r.full_rank is True and r.involutive is False


def test_rank_drop_of_high_order_still_fails_the_rank_at_x0():
    # x1' = x2^9: ad_f g = (-9 x2^8, 0). Constant rank cannot be refuted by the order-6 Taylor
    # test, but rank G_1(x0) = 1 < 2 is exact, and that alone refutes condition 1.
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2**9, 0]), sp.ImmutableMatrix([[0], [1]]), (0, 0))
    r = feedback_linearization(s)
    assert r.holds is False and r.full_rank is False and r.levels[1].constant_rank is None


@pytest.mark.parametrize("power, decided", [(6, False), (8, None)])
def test_involutivity_failing_to_high_order(power, decided):
    # x1' = x2 + x3^2 x1^p, x2' = x3, x3' = u: by hand ad_f g = (-2 x3 x1^p, -1, 0),
    # ad_f^2 g = (1 - 2 p x2 x3 x1^(p-1), 0, 0) (full rank at 0), [g, ad_f g] = (-2 x1^p, 0, 0),
    # outside span{g, ad_f g} wherever x1 != 0. It vanishes at 0 to order p: within the Taylor
    # test (order 6) it is refuted; beyond it the engine must say "undecided", never pass.
    s = AffineSystem((x1, x2, x3), sp.ImmutableMatrix([x2 + x3**2 * x1**power, x3, 0]),
                     sp.ImmutableMatrix([[0], [0], [1]]), (0, 0, 0))
    r = feedback_linearization(s)
    assert r.full_rank is True and r.involutive is decided and r.holds is decided


def test_truncated_series_matches_sympy_series():
    from nlverify.theory.feedback_linearization.zero_test import TruncatedSeries

    t = sp.Symbol("t")
    e = (sp.sin(x1) * sp.exp(x2) + sp.log(1 + x1 * x2) - sp.sqrt(4 + x2) / (3 - x1) + sp.cos(x1 + x2) ** 3
         + sp.tan(x1 - x2) + sp.tanh(x2) * sp.cosh(x1) + sp.atan(x1 + 2 * x2))
    d1, d2 = sp.Rational(2, 7), sp.Rational(-3, 5)
    got = TruncatedSeries({x1: (0, d1), x2: (sp.Rational(1, 2), d2)}, 5).of(e)
    ser = sp.series(e.subs({x1: t * d1, x2: sp.Rational(1, 2) + t * d2}), t, 0, 6).removeO()
    for j in range(6):  # constants like tan(1/2) vs sin(1/2)/cos(1/2): compare to 50 digits
        assert abs(sp.N(got[j] - ser.coeff(t, j), 50)) < sp.Float(10) ** -40


def test_non_smooth_plant_is_never_passed():
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2, -sp.Abs(x1)]), sp.ImmutableMatrix([[0], [1]]), (0, 0))
    assert feedback_linearization(s).holds is None


# ------------------------------------------------------------------------------------------------
# integrating factor, equilibrium input, LTI
# ------------------------------------------------------------------------------------------------
def test_linearizing_output_needing_an_integrating_factor():
    # x1' = u, x2' = x1 + x2 u: g = (1, x2); dS . g = 0 is solved by S = x2 exp(-x1) (hand:
    # dS = exp(-x1) (-x2, 1)); the annihilator (-x2, 1) itself is not closed.
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([0, x1]), sp.ImmutableMatrix([[1], [x2]]), (0, 0))
    r = feedback_linearization(s)
    assert r.holds is True
    S1 = r.output[0]
    assert zero(sp.diff(S1, x1) * 1 + sp.diff(S1, x2) * x2)   # L_g S1 = 0
    assert zero(S1 / (x2 * sp.exp(-x1)) - sp.diff(S1, x2).subs({x1: 0}))  # a multiple of x2 e^-x1
    assert r.brunovsky is True


a_, b_, c_ = symbol("a"), symbol("b"), symbol("c")
ROSSLER_VALUES = {a_: sp.Rational(1, 5), b_: 5, c_: sp.Rational(1, 5)}


def rossler() -> AffineSystem:
    f = sp.ImmutableMatrix([-(x2 + x3), x1 + a_ * x2, x3 * (x1 - b_) + c_])
    return AffineSystem((x1, x2, x3), f, sp.ImmutableMatrix([[0], [0], [1]]), (0, 0, 0), ROSSLER_VALUES)


def test_rossler_linearized_about_the_equilibrium_input_u0_minus_c():
    r = feedback_linearization(rossler())
    assert r.holds is True
    assert "u0" in r.equilibrium_note
    # dS1 must annihilate g = e3 and ad_f g = (1, 0, b - x1): S1 = c x2 (hand)
    S1 = r.output[0]
    assert zero(sp.diff(S1, x1)) and zero(sp.diff(S1, x3)) and sp.diff(S1, x2).is_number
    # alpha = -(L_g S3)^-1 L_f S3 with the original f: u = alpha cancels to y''' = 0 (checked below)
    sysm = rossler()
    v = sp.Symbol("v")
    xdot = sp.Matrix(sysm.f) + sp.Matrix(sysm.G) * (r.alpha[0] + r.beta[0, 0] * v)
    zdot = sp.Matrix(r.z).jacobian((x1, x2, x3)) * xdot
    assert all(zero(a - b) for a, b in zip(zdot, [r.z[1], r.z[2], v]))


def test_lti_controllable_and_uncontrollable():
    A = sp.Matrix([[0, 1, 0], [0, 0, 1], [-1, -2, -3]])
    x = sp.Matrix([x1, x2, x3])
    ok = AffineSystem((x1, x2, x3), sp.ImmutableMatrix(A * x), sp.ImmutableMatrix([[0], [0], [1]]), (0, 0, 0))
    assert feedback_linearization(ok).holds is True
    A2 = sp.diag(-1, -1, -2)
    bad = AffineSystem((x1, x2, x3), sp.ImmutableMatrix(A2 * x), sp.ImmutableMatrix([[1], [1], [1]]), (0, 0, 0))
    r = feedback_linearization(bad)  # two identical modes: rank [b, Ab, A^2 b] = 2
    assert r.holds is False and r.levels[-1].rank_at_x0 == 2


# ------------------------------------------------------------------------------------------------
# relative degree and the decoupling matrix
# ------------------------------------------------------------------------------------------------
def test_relative_degrees_of_rossler_by_hand():
    s = rossler()
    # y = x3: y' contains u directly -> 1; y = x1: y'' = ... - u -> 2; y = x2: y''' = ... - u -> 3
    assert relative_degree(s, x3).value == 1
    assert relative_degree(s, x1).value == 2
    rd = relative_degree(s, x2)
    assert rd.value == 3 and rd.gain[0] == -1


def test_relative_degree_infinite_when_input_never_reaches_output():
    # x1' = -x1 is decoupled from x2' = u
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([-x1, 0]), sp.ImmutableMatrix([[0], [1]]), (0, 0))
    assert relative_degree(s, x1).status == "infinite"


def two_input_plant(col2=None) -> AffineSystem:
    # x1' = x3, x2' = x4, x3' = -sin x1 + u1 + x1 u2, x4' = u1 + 2 u2
    f = sp.ImmutableMatrix([x3, x4, -sp.sin(x1), 0])
    col2 = col2 if col2 is not None else [0, 0, x1, 2]
    G = sp.ImmutableMatrix([[0, col2[0]], [0, col2[1]], [1, col2[2]], [1, col2[3]]])
    return AffineSystem(X4, f, G, (0, 0, 0, 0))


def test_two_input_decoupling_matrix_by_hand():
    # y = (x1, x2): y'' = b + A u with A = [[1, x1], [1, 2]], b = (-sin x1, 0); det A = 2 - x1.
    # alpha = -A^-1 b = (2 sin x1, -sin x1) / (2 - x1);  beta = A^-1 = [[2, -x1], [-1, 1]] / (2 - x1)
    io = io_linearization(two_input_plant(), [x1, x2])
    assert io.holds is True and io.vector == (2, 2)
    assert all(zero(a - b) for a, b in zip(io.decoupling, [1, x1, 1, 2]))
    assert zero(io.alpha[0] - 2 * sp.sin(x1) / (2 - x1)) and zero(io.alpha[1] + sp.sin(x1) / (2 - x1))
    beta_hand = sp.Matrix([[2, -x1], [-1, 1]]) / (2 - x1)
    assert all(zero(a - b) for a, b in zip(io.beta, beta_hand))
    assert io.proof is True


def test_singular_decoupling_matrix_is_not_io_linearizable():
    # both inputs push the same combination: A = [[1, 1], [1, 1]] has rank 1
    io = io_linearization(two_input_plant([0, 0, 1, 1]), [x1, x2])
    assert io.holds is False and io.decoupling_rank_at_x0 == 1


def test_two_input_plant_is_full_state_linearizable_with_those_outputs():
    r = feedback_linearization(two_input_plant(), [x1, x2])
    assert r.holds is True and r.indices == (2, 2)
    assert [str(e) for e in r.z] == ["x1", "x3", "x2", "x4"]
    assert r.brunovsky is True


def test_unicycle_multi_input_not_linearizable():
    th = symbol("theta")
    s = AffineSystem((x1, x2, th), sp.ImmutableMatrix([0, 0, 0]),
                     sp.ImmutableMatrix([[sp.cos(th), 0], [sp.sin(th), 0], [0, 1]]), (0, 0, 0))
    r = feedback_linearization(s)
    assert r.holds is False and r.full_rank is False and r.involutive is False


# ------------------------------------------------------------------------------------------------
# through the spec loader and the pipeline
# ------------------------------------------------------------------------------------------------
FL_SPECS = ["flexible-joint", "rossler-linearizing", "computed-torque-two-link", "ball-and-beam",
            "cubic-integrator-rank", "quadratic-chain-involutivity", "unicycle", "parallel-carts-lti"]


@pytest.mark.parametrize("name", FL_SPECS)
def test_shipped_specs_pass(name):
    spec = load_spec(SPECS / f"{name}.toml")
    result = verify_spec(spec)
    assert [c.status for c in result.claims] == [Status.PASS] * len(result.claims), \
        [(c.id, c.summary) for c in result.claims]


def test_flexible_joint_evidence_is_spec_text_of_the_hand_derivation():
    spec = load_spec(SPECS / "flexible-joint.toml")
    fl = [c for c in verify_spec(spec).claims if c.kind == "feedback_linearizable"][0]
    ev = fl.evidence
    for key in ("linearizing_output", "z", "alpha", "beta", "rank", "involutive"):
        assert key in ev
    assert ev["linearizing_output"] == "x1"
    from nlverify.symbols.parse import parse_expression

    names = {s.name: s for s in (*X4, I, J, m, g0, l, k)}
    for text, want in zip(ev["z"], Z_HAND):
        assert zero(parse_expression(text, names) - want)
    assert zero(parse_expression(ev["alpha"], names) - ALPHA_HAND)
    assert zero(parse_expression(ev["beta"], names) - BETA_HAND)
    assert ev["involutive"] is True and ev["brunovsky_form"] is True


PLANT_2D = """
[design]
name = "t"
[plant]
kind = "control_affine"
states = ["x1", "x2"]
inputs = ["u"]
f = ["x2", "-sin(x1)"]
g = [["0"], ["1"]]
outputs = ["x1"]
"""


def test_wrong_claims_fail(write_spec):
    text = PLANT_2D + """
[[claims]]
id = "fl"
kind = "feedback_linearizable"
expect = false
[[claims]]
id = "rd"
kind = "relative_degree"
expect = 1
"""
    result = verify_spec(load_spec(write_spec(text)))
    assert [c.status for c in result.claims] == [Status.FAIL, Status.FAIL]


def test_relative_degree_option_output(write_spec):
    text = PLANT_2D + """
[[claims]]
id = "rd"
kind = "relative_degree"
output = "x2"
expect = 1
"""
    result = verify_spec(load_spec(write_spec(text)))
    assert result.claims[0].status is Status.PASS
    assert result.claims[0].evidence["zero_dynamics_dimension"] == 1


def test_non_smooth_plant_is_inconclusive_not_pass(write_spec):
    text = PLANT_2D.replace('"-sin(x1)"', '"-abs(x1)"') + """
[[claims]]
id = "fl"
kind = "feedback_linearizable"
"""
    result = verify_spec(load_spec(write_spec(text)))
    assert result.claims[0].status is Status.INCONCLUSIVE


def test_relative_degree_on_two_inputs_is_a_spec_error(write_spec):
    text = """
[design]
name = "t"
[plant]
kind = "control_affine"
states = ["x1", "x2"]
inputs = ["u1", "u2"]
f = ["0", "0"]
g = [["1", "0"], ["0", "1"]]
outputs = ["x1"]
[[claims]]
id = "rd"
kind = "relative_degree"
expect = 1
"""
    with pytest.raises(SpecError) as err:
        load_spec(write_spec(text))
    assert "claims[0]" in str(err.value) and "input_output_linearizable" in str(err.value)


def test_io_claim_without_outputs_is_a_spec_error(write_spec):
    text = PLANT_2D.replace('outputs = ["x1"]\n', "") + """
[[claims]]
id = "io"
kind = "input_output_linearizable"
"""
    with pytest.raises(SpecError) as err:
        load_spec(write_spec(text))
    assert "needs outputs" in str(err.value)


def test_feedback_claim_on_ode_plant_is_a_spec_error(write_spec):
    text = """
[design]
name = "t"
[plant]
kind = "ode"
states = ["x1"]
f = ["-x1"]
[[claims]]
id = "fl"
kind = "feedback_linearizable"
"""
    with pytest.raises(SpecError):
        load_spec(write_spec(text))


def test_flexible_joint_about_the_upright_equilibrium_pi():
    # the same link about x0 = (pi, 0, pi, 0) (sin pi = 0: an equilibrium): S1 = x1 - pi
    f = sp.ImmutableMatrix([x2, -sp.Rational(981, 100) * sp.sin(x1) - 100 * (x1 - x3), x4, 100 * (x1 - x3)])
    s = AffineSystem(X4, f, sp.ImmutableMatrix([[0], [0], [0], [1]]), (sp.pi, 0, sp.pi, 0))
    r = feedback_linearization(s)
    assert r.holds is True and r.brunovsky is True
    S1 = r.output[0]
    assert zero(S1 - sp.diff(S1, x1) * (x1 - sp.pi))


def test_multi_input_outputs_constructed_with_unequal_indices():
    # x1' = x2, x2' = x3 + x4^2, x3' = u1, x4' = u2: controllability indices (3, 1).
    # By hand: y = (x1, x4) gives z = (x1, x2, x3 + x4^2, x4), z3' = u1 + 2 x4 u2, z4' = u2,
    # so alpha = 0 and beta = [[1, -2 x4], [0, 1]].
    f = sp.ImmutableMatrix([x2, x3 + x4**2, 0, 0])
    s = AffineSystem(X4, f, sp.ImmutableMatrix([[0, 0], [0, 0], [1, 0], [0, 1]]), (0, 0, 0, 0))
    r = feedback_linearization(s)
    assert r.holds is True and r.indices == (3, 1)
    assert list(r.output) == [x1, x4]
    assert all(zero(a - b) for a, b in zip(r.z, [x1, x2, x3 + x4**2, x4]))
    assert list(r.alpha) == [0, 0]
    assert all(zero(a - b) for a, b in zip(r.beta, [1, -2 * x4, 0, 1]))
    assert r.brunovsky is True


def test_multi_input_outputs_constructed_for_the_two_input_plant():
    r = feedback_linearization(two_input_plant())  # no outputs given
    assert r.holds is True and r.brunovsky is True and r.jacobian_rank_at_x0 == 4


def test_cli_json_for_a_negative_spec():
    import json
    import subprocess
    import sys

    root = SPECS.parent
    proc = subprocess.run([sys.executable, "-m", "nlverify", "check", "specs/ball-and-beam.toml",
                           "--format", "json"], cwd=root, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    claims = doc["designs"][0]["claims"]
    assert [c["status"] for c in claims] == ["pass", "pass"]
    assert claims[0]["evidence"]["involutive"] is False
    assert claims[0]["evidence"]["rank_condition"] is True


def test_unused_second_input_gets_a_right_inverse_law():
    # x1' = x2, x2' = -sin x1 + u1 (u2 enters nowhere): indices (2, 0); by hand y = x1,
    # alpha = (sin x1, 0), beta = (1, 0)^T (a right inverse of the 1 x 2 decoupling row (1, 0)).
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2, -sp.sin(x1)]),
                     sp.ImmutableMatrix([[0, 0], [1, 0]]), (0, 0))
    r = feedback_linearization(s)
    assert r.holds is True and r.indices == (2, 0)
    assert list(r.output) == [x1]
    assert zero(r.alpha[0] - sp.sin(x1)) and r.alpha[1] == 0
    assert list(r.beta) == [1, 0]
    assert r.brunovsky is True


@pytest.mark.parametrize("name, coeffs", [
    # flexible joint: v = -(16 z1 + 32 z2 + 24 z3 + 8 z4) in Brunovsky coordinates -> (s + 2)^4
    ("flexible-joint", [1, 8, 24, 32, 16]),
    # computed torque, Kp = Kd = 4 per joint -> ((s + 2)^2)^2
    ("computed-torque-two-link", [1, 8, 24, 32, 16]),
    # Rossler, Eq. (81): s^3 + (k3 - a) s^2 + (1 - a k3 - k1) s + (k3 - k2 + a k1), derived in the
    # spec's comments; a = 1/5, k1 = 1/10, k2 = 7/5, k3 = 3/2
    ("rossler-linearizing", [1, sp.Rational(13, 10), sp.Rational(3, 5), sp.Rational(3, 25)]),
])
def test_shipped_controllers_give_the_hand_derived_characteristic_polynomial(name, coeffs):
    model = load_spec(SPECS / f"{name}.toml").model
    loop = model.closed_loop
    jac = sp.Matrix(model.numeric(loop.at_equilibrium(loop.jacobian()))).applyfunc(sp.nsimplify)
    s = sp.Symbol("s")
    got = sp.Poly(jac.charpoly(s).as_expr(), s).all_coeffs()
    assert [sp.nsimplify(c) for c in got] == coeffs


def test_a_chain_hidden_by_nonlinear_coordinates_is_recovered():
    # Take z1' = z2, z2' = z3, z3' = u and x = (z1 - z3^2, z2, z3): then
    # x1' = x2 - 2 x3 u, x2' = x3, x3' = u. By construction S1 = x1 + x3^2 (up to a constant factor).
    s = AffineSystem((x1, x2, x3), sp.ImmutableMatrix([x2, x3, 0]),
                     sp.ImmutableMatrix([[-2 * x3], [0], [1]]), (0, 0, 0))
    r = feedback_linearization(s)
    assert r.holds is True and r.brunovsky is True
    S1 = r.output[0]
    c = sp.diff(S1, x1)
    assert c.is_number and c != 0 and zero(S1 - c * (x1 + x3**2))


@pytest.mark.slow
def test_singular_integral_is_inverted_into_a_coordinate():
    # x1' = x2 + (2 cos x1 - 2) u, x2' = u. dS . g = 0 needs S_x1 (2 cos x1 - 2) + S_x2 = 0; along
    # g's flow (1/2) cot(x1/2) - x2 is invariant (singular at 0), and its reciprocal
    # S1 = tan(x1/2) / (1 - 2 x2 tan(x1/2)) is smooth with dS1(0) = (1/2, 0) (hand).
    s = AffineSystem((x1, x2), sp.ImmutableMatrix([x2, 0]),
                     sp.ImmutableMatrix([[2 * sp.cos(x1) - 2], [1]]), (0, 0))
    r = feedback_linearization(s)
    assert r.holds is True and r.output is not None
    S1 = r.output[0]
    assert zero(sp.diff(S1, x1) * (2 * sp.cos(x1) - 2) + sp.diff(S1, x2))   # L_g S1 = 0
    assert sp.diff(S1, x1).subs({x1: 0, x2: 0}) != 0


def test_euler_lagrange_plants_take_the_linearization_claims():
    # the Pelican arm with y = q: y'' = D(q)^-1 (u - C q' - g), so the vector relative degree is
    # (2, 2) and the decoupling matrix is D(q)^-1 (inverted here by sympy, from the spec's D)
    import sympy as sp

    from nlverify.claims.registry import lookup
    from nlverify.pipeline import load_spec

    spec = load_spec("specs/pelican-computed-torque.toml")
    claim = next(c for c in spec.claims if c.id == "io-linearizable")
    f = lookup(claim.kind).check(spec.model, claim)
    assert f.holds is True and f.evidence["vector_relative_degree"] == [2, 2]
    el = spec.model.plant.structure
    Dinv = spec.model.numeric(sp.Matrix(el.D)).inv()
    from nlverify.symbols.parse import parse_expression  # the evidence is spec text: read it back safely
    names = {s.name: s for s in list(spec.model.plant.states) + list(spec.model.parameters)}
    got = sp.Matrix([[parse_expression(e, names) for e in row] for row in f.evidence["decoupling_matrix"]])
    assert all(sp.simplify(spec.model.numeric(got[i, j]) - Dinv[i, j]) == 0 for i in range(2) for j in range(2))
    # Example 1 written as an EL plant: feedback linearizable, link angle of relative degree 4
    spec = load_spec("specs/flexible-joint-dirty-derivative.toml")
    for cid, expected in (("linearizable", True), ("link-angle-degree", True)):
        claim = next(c for c in spec.claims if c.id == cid)
        assert lookup(claim.kind).check(spec.model, claim).holds is expected
