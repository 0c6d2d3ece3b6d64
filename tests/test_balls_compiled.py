"""The compiled ball evaluator (nlverify.interval.balls): every result must enclose the exact value.

Truth is independent of the code under test: sympy's exact value at rational points (evaluated to
60 digits by mpmath), and for boxes the exact value at rational sample points inside the box.
Expressions are random (seeded) trees over sin/cos/exp/tanh/atan, integer and negative powers,
rationals, pi and deliberately shared subexpressions, so sharing and constant folding are exercised.
"""

from __future__ import annotations

import random
from fractions import Fraction

import pytest
import sympy as sp
from flint import arb, ctx

from nlverify.interval.balls import (ArbEvaluator, MatrixArbEvaluator, Program, TaylorArbEvaluator, Unsupported,
                                    int_power)

x, y, z = sp.symbols("x y z")
VARS = (x, y, z)


def _random_expr(rng: random.Random, depth: int, pool: list) -> sp.Expr:
    if depth == 0 or rng.random() < 0.2:
        choice = rng.random()
        if choice < 0.5:
            return rng.choice(VARS)
        if choice < 0.8:
            return sp.Rational(rng.randint(-9, 9), rng.randint(1, 7))
        if choice < 0.9 and pool:
            return rng.choice(pool)  # a shared subexpression
        return rng.choice([sp.pi, sp.cos(sp.Rational(157, 200)), sp.E])
    op = rng.randrange(8)
    a = _random_expr(rng, depth - 1, pool)
    if op == 0:
        out = a + _random_expr(rng, depth - 1, pool)
    elif op == 1:
        out = a * _random_expr(rng, depth - 1, pool)
    elif op == 2:
        out = a ** rng.randint(2, 5)
    elif op == 3:
        out = 1 / (2 + a**2)  # a negative power of something away from 0
    elif op == 4:
        out = rng.choice([sp.sin, sp.cos, sp.atan, sp.tanh])(a)
    elif op == 5:
        out = sp.exp(sp.sin(a))  # exp of something bounded: no overflow
    elif op == 6:
        out = a - _random_expr(rng, depth - 1, pool) * sp.Rational(3, 7)
    else:
        out = sp.sqrt(1 + a**2)
    pool.append(out)
    return out


def _expressions(count: int, seed: int = 7) -> list[sp.Expr]:
    rng = random.Random(seed)
    out = []
    while len(out) < count:
        pool: list = []
        e = _random_expr(rng, 4, pool)
        if e.free_symbols:
            out.append(e)
    return out


def _exact(e: sp.Expr, point: dict) -> sp.Float:
    return sp.N(e.xreplace(point), 100)


def _contains(ball: arb, value: sp.Float) -> bool:
    """The exact value (known to 100 digits, so within 1e-90 relative of ``value``) is in ``ball``."""
    old = ctx.prec
    ctx.prec = 400
    try:
        w = arb(str(value))
        tol = arb(10) ** -90 * (1 + abs(w))
        v = (w - tol).union(w + tol)  # surely holds the exact value
        return v.contains(ball) if ball.rad() == 0 else ball.contains(v)
    finally:
        ctx.prec = old


EXPRS = _expressions(60)


@pytest.mark.parametrize("cse", [False, True])
def test_points_enclose_the_exact_value(cse):
    rng = random.Random(11)
    for e in EXPRS:
        ev = ArbEvaluator(e, VARS, cse=cse)
        for _ in range(3):
            pt = {v: sp.Rational(rng.randint(-30, 30), rng.randint(1, 12)) for v in VARS}
            got = ev({v: arb(int(q.p)) / arb(int(q.q)) for v, q in pt.items()})
            want = _exact(e, pt)
            assert got.is_finite(), (e, pt)
            assert _contains(got, want), (e, pt, got, want)


def test_high_precision_balls_are_narrow_and_still_enclose():
    rng = random.Random(5)
    old = ctx.prec
    try:
        for e in EXPRS[:20]:
            ev = ArbEvaluator(e, VARS, cse=True)
            pt = {v: sp.Rational(rng.randint(-20, 20), rng.randint(1, 9)) for v in VARS}
            balls = lambda: {v: arb(int(q.p)) / arb(int(q.q)) for v, q in pt.items()}
            ctx.prec = 53
            low = ev(balls())
            ctx.prec = 200  # the constants are rebuilt at the new precision
            high = ev(balls())
            want = _exact(e, pt)
            assert _contains(high, want), (e, pt)
            assert high.rad() <= low.rad(), e
            assert float(high.rad()) < 1e-40 * max(1.0, abs(float(want))), (e, high)
    finally:
        ctx.prec = old


@pytest.mark.parametrize("cse", [False, True])
def test_boxes_enclose_every_sampled_point(cse):
    rng = random.Random(3)
    for e in EXPRS[:40]:
        ev = ArbEvaluator(e, VARS, cse=cse)
        for _ in range(2):
            lo = {v: Fraction(rng.randint(-40, 40), 10) for v in VARS}
            hi = {v: lo[v] + Fraction(rng.randint(1, 20), 20) for v in VARS}
            box = {v: arb(float(lo[v])).union(arb(float(hi[v]))) for v in VARS}  # exact binary ends
            ball = ev(box)
            if not ball.is_finite():
                continue  # an infinite or nan ball claims nothing (and says nothing false)
            for _ in range(4):
                pt = {v: sp.Rational(Fraction(float(lo[v])) + Fraction(rng.randint(0, 16), 16)
                                     * (Fraction(float(hi[v])) - Fraction(float(lo[v]))))
                      for v in VARS}
                assert _contains(ball, _exact(e, pt)), (e, pt, ball)


def test_matrix_evaluator_shares_one_program_and_matches_entries():
    M = sp.Matrix([[sp.sin(x) * sp.cos(y), sp.sin(x) ** 2], [sp.sin(x) ** 2, sp.exp(sp.sin(x)) + y**3]])
    full = MatrixArbEvaluator(M, (x, y), cse=True)
    sym = MatrixArbEvaluator(M, (x, y), cse=True, symmetric=True)
    box = {x: arb(0.25).union(arb(0.5)), y: arb(-0.5).union(arb(0.125))}
    a, b = full(box), sym(box)
    for i in range(2):
        for j in range(2):
            one = ArbEvaluator(M[i, j], (x, y))(box)
            assert a[i][j].overlaps(one) and b[i][j].overlaps(one)
    assert b[0][1] is b[1][0]
    # sin(x) is computed once for all four entries
    assert sym.program.size < sum(ArbEvaluator(M[i, j], (x, y)).program.size for i in range(2) for j in range(i, 2))
    assert full.at([box[x], box[y]])[1][1].overlaps(a[1][1])


def test_integer_powers_enclose_the_true_range_tightly():
    # x**2 on [-1/2, 1]: the range is [0, 1]; arb's own power gives nan or a negative lower end
    # (a ball's radius is kept to 30 bits, so a lower end of 0 may come out as -1e-9)
    ball = int_power(arb(-0.5).union(arb(1)), 2)
    assert ball.lower() > -1e-8 and ball.contains(0) and ball.contains(1) and ball.upper() < 1.0001
    assert int_power(arb(-1).union(arb(1)), 2).is_finite()
    cube = int_power(arb(-0.5).union(arb(1)), 3)
    assert cube.contains(arb(-0.125)) and cube.contains(1) and cube.lower() > -0.126
    sq = int_power(arb(0.2).union(arb(0.3)), 2)
    assert sq.contains(arb("0.04")) and sq.contains(arb("0.09")) and sq.lower() > 0.0399
    assert int_power(arb(-0.5).union(arb(-0.25)), 4).lower() > 0.0039


def test_symmetric_box_about_zero_is_finite():
    # every cover starts with a box centred at 0: the old evaluator gave nan for v**2 there
    ev = ArbEvaluator(x**2 * sp.cos(y) + y**4, (x, y))
    ball = ev({x: arb(-0.1).union(arb(0.1)), y: arb(-0.1).union(arb(0.1))})
    assert ball.is_finite() and ball.lower() >= -1e-3 and ball.upper() <= 0.0101 + 1e-4


def test_constants_only_and_unused_inputs():
    assert ArbEvaluator(sp.cos(sp.Rational(157, 200)) + sp.pi, ())({}).contains(
        arb(str(sp.N(sp.cos(sp.Rational(157, 200)) + sp.pi, 40))))
    ev = ArbEvaluator(x + 1, (x, y))
    assert ev({x: arb(2)}) == arb(3)  # y is not used, so it need not be given
    with pytest.raises(KeyError):
        ev({y: arb(2)})
    with pytest.raises(ValueError):
        Program([x], (x, y)).run([arb(1)])


@pytest.mark.parametrize("expr, what", [
    (sp.Float(0.5) * x, "floating-point"),
    (sp.Function("f")(x), "cannot evaluate"),
    (sp.sign(x), "cannot evaluate"),
    (sp.Piecewise((x, x > 0), (0, True)), "cannot evaluate"),
    (x + y, "unexpected symbols"),
])
def test_unsupported_is_raised(expr, what):
    with pytest.raises(Unsupported, match=what):
        ArbEvaluator(expr, (x,))
    with pytest.raises(Unsupported, match=what):
        MatrixArbEvaluator(sp.Matrix([[expr]]), (x,))


# -- compiled derivatives (TaylorArbEvaluator): exact rules, so the balls hold sympy's derivatives --
DIFF_EXPRS = [e for e in EXPRS[:40]] + [
    sp.tan(x / 3) * sp.log(2 + y**2) + sp.sinh(x) * sp.cosh(z),
    (2 + x**2) ** sp.Rational(3, 2) + sp.sqrt(3 + y * z),
    x**-3 + (1 + y**2) ** -2,
]


def test_gradient_and_hessian_enclose_sympys_derivatives_at_points():
    rng = random.Random(13)
    for e in DIFF_EXPRS:
        ev = TaylorArbEvaluator(e, VARS, order=2)
        pt = {v: sp.Rational(rng.randint(5, 30), rng.randint(1, 12)) for v in VARS}  # x > 0 for x**-3
        value, grad, hess = ev.at([arb(int(pt[v].p)) / arb(int(pt[v].q)) for v in VARS])
        assert _contains(value, _exact(e, pt)), e
        for i, a in enumerate(VARS):
            da = sp.diff(e, a)
            assert _contains(grad[i], _exact(da, pt)), (e, a)
            for j, b in enumerate(VARS):
                assert hess[i][j] is hess[j][i]
                assert _contains(hess[i][j], _exact(sp.diff(da, b), pt)), (e, a, b)


def test_derivative_balls_on_boxes_hold_sampled_derivatives():
    rng = random.Random(17)
    for e in DIFF_EXPRS[:25]:
        ev = TaylorArbEvaluator(e, VARS, order=2)
        one = TaylorArbEvaluator(e, VARS, order=1)
        lo = {v: Fraction(rng.randint(5, 40), 10) for v in VARS}
        hi = {v: lo[v] + Fraction(1, 8) for v in VARS}
        balls = [arb(float(lo[v])).union(arb(float(hi[v]))) for v in VARS]
        _, grad, hess = ev.at(balls)
        _, grad1, none = one.at(balls)
        assert none is None
        pt = {v: sp.Rational(lo[v] + Fraction(rng.randint(0, 8), 64)) for v in VARS}
        for i, a in enumerate(VARS):
            da = sp.diff(e, a)
            if grad[i].is_finite():
                assert _contains(grad[i], _exact(da, pt)) and _contains(grad1[i], _exact(da, pt)), (e, a)
            for j, b in enumerate(VARS):
                if hess[i][j].is_finite():
                    assert _contains(hess[i][j], _exact(sp.diff(da, b), pt)), (e, a, b)


def test_derivative_program_is_pruned_and_refuses_what_it_cannot_differentiate():
    # x*y: gradient (y, x), Hessian [[0, 1], [1, 0]]: one multiplication, nothing else at run time
    ev = TaylorArbEvaluator(x * y, (x, y))
    assert ev.program.size == 1
    value, grad, hess = ev.at([arb(2), arb(3)])
    assert (value, grad[0], grad[1]) == (arb(6), arb(3), arb(2))
    assert hess[0][0] == 0 and hess[0][1] == 1 and hess[1][1] == 0
    with pytest.raises(Unsupported, match="derivative"):
        TaylorArbEvaluator(sp.Abs(x) + y, (x, y))
    with pytest.raises(Unsupported, match="variable exponent"):
        TaylorArbEvaluator(x**y, (x, y))
    assert TaylorArbEvaluator(sp.Abs(sp.Rational(-2)) * x**2, (x,)).at([arb(1)])[2][0][0] == 4


# -- the compiled path end to end: the 4-state Pelican arm (Kelly, Santibanez, Loria, Table 5.1) --
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _pelican(tmp_path: Path, q_d: str, kd: str, region: str) -> Path:
    text = (ROOT / "specs" / "pelican-pd-gravity.toml").read_text().split("[[claims]]")[0]
    text = text.replace("q_d = [0.785, 1.571]", f"q_d = {q_d}").replace("kd = [7, 3]", f"kd = {kd}")
    text += f'[[claims]]\nid = "roa"\nkind = "lyapunov"\nproperty = "LAS"\nmethod = "quadratic"\nregion = {region}\n'
    path = tmp_path / "pelican.toml"
    path.write_text(text)
    return path


def _roa(path: Path):
    from nlverify.pipeline import verify_files

    design = verify_files([path]).designs[0]
    assert design.spec_error is None, design.spec_error
    return {c.id: c for c in design.claims}["roa"]


def test_pelican_pd_gravity_ball_is_proven_and_p_solves_the_hand_linearization(tmp_path):
    c = _roa(_pelican(tmp_path, "[0, 0]", "[7, 3]", "{ ball = 0.1 }"))
    assert c.status.name == "PASS", c.summary
    # by hand, about q = q_d = 0: the law cancels g(q) exactly (B u = Kp q~ - Kd q' + g(q)), and
    # C(q, q') q' is quadratic in q', so the linearization is D(0) q'' = -Kp q - Kd q'
    R = sp.Rational
    l1, lc2, m1, m2, I1, I2 = R("0.26"), R("0.0229"), R("6.5225"), R("2.0458"), R("0.1213"), R("0.0116")
    lc1 = R("0.0983")
    D0 = sp.Matrix([[m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2) + I1 + I2, m2 * (lc2**2 + l1 * lc2) + I2],
                    [m2 * (lc2**2 + l1 * lc2) + I2, m2 * lc2**2 + I2]])
    Kp, Kd = sp.diag(30, 30), sp.diag(7, 3)
    A = sp.zeros(4, 4)
    A[:2, 2:] = sp.eye(2)
    A[2:, :2] = -D0.inv() * Kp
    A[2:, 2:] = -D0.inv() * Kd
    P = sp.Matrix([[sp.Rational(x) for x in row] for row in c.evidence["P"]])
    assert (A.T * P + P * A + sp.eye(4)).applyfunc(sp.simplify) == sp.zeros(4, 4)


def test_pelican_with_negative_damping_never_passes(tmp_path):
    # Kd = -diag(7, 3) pumps energy in: the linearization has eigenvalues in the right half-plane
    c = _roa(_pelican(tmp_path, "[0, 0]", "[-7, -3]", "{ ball = 0.1 }"))
    assert c.status.name == "INCONCLUSIVE", c.summary


def test_four_state_ball_holding_a_second_equilibrium_never_passes():
    # two uncoupled damped pendula: (pi, 0, 0, 0) is an equilibrium, inside the ball of radius 3.5
    from nlverify.certify.conditions import Region
    from nlverify.theory.regions.smooth_las import prove_smooth_las
    from nlverify.pipeline import load_spec

    text = ('[design]\nname = "twin"\n\n[plant]\nkind = "ode"\nstates = ["a", "va", "b", "vb"]\n'
            'f = ["va", "-sin(a) - va", "vb", "-sin(b) - vb"]\n\n[[claims]]\nid = "c"\nkind = "lyapunov"\n'
            'property = "LAS"\nmethod = "quadratic"\nregion = { ball = 3.5 }\n')
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "twin.toml"
        path.write_text(text)
        model = load_spec(path).model
        proof = prove_smooth_las(model, Region(ball=Fraction(7, 2)), max_boxes=4000)
        assert proof.holds is None
        small = prove_smooth_las(model, Region(ball=Fraction(1, 2)), max_boxes=4000)
        assert small.holds is True, small.reason
