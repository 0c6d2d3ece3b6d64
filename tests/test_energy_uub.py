"""Proposition 8's ultimate bound by ``EllipsoidUUB`` (V about the rest point, matrix bounds).

Against independent truth: linear systems with a bounded input whose exact ultimate sets are known
by hand, the shipped pendulum claim re-checked with an own float simulation (the proven set must
contain every simulated tail and not be far larger), and claims that must not pass.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from nlverify.claims.registry import lookup
from nlverify.pipeline import load_spec
from nlverify.theory.regions import Refused
from nlverify.theory.regions.coordinates import Coordinates
from nlverify.theory.regions.ellipsoid import EllipsoidUUB
from nlverify.theory.regions.quadratic_v import eigenvalue_bounds, float_lyapunov, proposed
from nlverify.theory.regions.uub_system import UUBSystem, uub_system

ROOT = Path(__file__).resolve().parents[1]


def _system(F0, G, xi, delta0, d_rest, k_f2=0, dq_index=()):
    coords = Coordinates(tuple(xi), tuple(s.name for s in xi), tuple(0 for _ in xi), sp.ImmutableMatrix(sp.eye(len(xi))),
                         "test", tuple(xi))
    from flint import arb

    return UUBSystem(coords, sp.Matrix(F0), sp.Matrix(G), arb(0), sp.Rational(k_f2), tuple(dq_index), (),
                       sp.Matrix(delta0), sp.Rational(d_rest))


def _rational_P(P):
    Pr = sp.Matrix(P.shape[0], P.shape[1], lambda i, j: proposed(P[min(i, j), max(i, j)]))
    return Pr, eigenvalue_bounds(Pr)


def test_scalar_linear_bound_is_the_exact_one_up_to_epsilon():
    # x' = -a x + c + delta, |delta| <= d: every solution ends in |x - c/a| <= d/a, and no smaller set
    # (delta = +-d constant has the rest points c/a +- d/a). With V = (x - x*)^2:
    # -V' = 2a V - 2 y delta >= 2a V - tau y^2 - d^2/tau = (2a - tau) V - d^2/tau, best at tau = a:
    # V' < 0 for V > d^2/a^2, i.e. exactly |y| > d/a; the proof adds the 5 % of eps and a grid in tau.
    x = sp.Symbol("x", real=True)
    a, c, d = 3, sp.Rational(6, 5), sp.Rational(1, 2)
    E = EllipsoidUUB(_system([-a * x], [[1]], [x], [c], d))
    assert abs(float(E.center[0]) - 0.4) < 1e-8
    bd = E.bound(sp.Matrix([[1]]), 1.0, (sp.Integer(1), sp.Integer(1)))
    assert bd.holds, bd.detail
    half = math.sqrt(bd.c1)
    assert d / a <= half <= 1.06 * d / a
    # the initial ball |x| <= 1 around 0 lies in {V <= c2}: sqrt(c2) >= 1 + |x*|
    assert math.sqrt(bd.c2) >= 1 + 0.4
    # eta = |x*| + sqrt(c1); t1 from V - v* <= (V0 - v*) exp(-kappa t), v* = bd.b
    assert abs(bd.eta - (0.4 + half)) < 1e-6
    assert float(d / a) ** 2 <= bd.b <= 1.003 * float(d / a) ** 2  # tau on a grid, kappa 0.1 % slack
    assert bd.t1 >= math.log((bd.c2 - bd.b) / (bd.c1 - bd.b)) / bd.kappa_eff * 0.999
    assert 0.99 * a <= bd.kappa <= a


def test_damped_oscillator_bound_contains_the_constant_input_rest_points():
    # x1' = x2, x2' = -x1 - 3 x2 + delta (overdamped: the impulse response is positive, so the exact
    # ultimate bound on |x1| for |delta| <= d is d / k = d, reached by delta = +-d constant)
    x1, x2 = sp.symbols("x1 x2", real=True)
    d = sp.Rational(1, 4)
    E = EllipsoidUUB(_system([x2, -x1 - 3 * x2], [[0], [1]], [x1, x2], [0], d))
    A = np.array([[0.0, 1.0], [-1.0, -3.0]])
    best = math.inf
    for w in ((1, 1), (1, 0.1), (10, 1), (1, 10)):
        P, mu = _rational_P(float_lyapunov(A, w))
        bd = E.bound(P, 5.0, mu)  # a linear loop: c1 does not depend on the initial ball
        assert bd.holds, bd.detail
        Pf = np.array(P, dtype=float)
        for sign in (1, -1):  # the rest points (+-d, 0) lie in the proven ultimate set
            y = np.array([sign * float(d), 0.0])
            assert y @ Pf @ y <= bd.c1
        half_x1 = math.sqrt(bd.c1 * np.linalg.inv(Pf)[0, 0])
        assert half_x1 >= float(d)
        best = min(best, half_x1 / float(d))
    print(f"damped oscillator: best proven |x1| bound / exact d = {best:.3g}")
    assert best < 6  # a quadratic V is within a small factor of the exact bound here


def test_friction_term_uses_up_the_decay_when_it_exceeds_the_damping():
    # x' = v, v' = -x - v + delta, |delta| <= k_f2 |v|: with k_f2 = 5 the input can undo the damping
    # (v' = -x + 4v for delta = 5v is unstable), so no bound may hold
    x, v = sp.symbols("x v", real=True)
    E = EllipsoidUUB(_system([v, -x - v], [[0], [1]], [x, v], [0], sp.Rational(1, 10), k_f2=5, dq_index=(1,)))
    A = np.array([[0.0, 1.0], [-1.0, -1.0]])
    for w in ((1, 1), (1, 10), (10, 1), (1, 0.1)):
        P, mu = _rational_P(float_lyapunov(A, w))
        assert not E.bound(P, 1.0, mu).holds


def _pendulum(T: float):
    """The shipped pendulum by hand: u = -7 e_hat' - 30 e_hat (no u*), friction 0.1 q', constant load T."""
    def rhs(t, x):
        e, de, eh, deh = x
        return [de, -7 * deh - 30 * eh - 9.81 * math.sin(0.785 + e) - 0.1 * de - T, deh,
                400 * (e - eh) + 40 * (de - deh)]
    return rhs


def _shipped_uub():
    spec = load_spec(ROOT / "specs" / "pendulum-pd-observer.toml")
    claim = next(c for c in spec.claims if c.id == "ultimate-bound")
    return lookup(claim.kind).check(spec.model, claim)


def test_shipped_pendulum_claim_against_simulation():
    f = _shipped_uub()
    assert f.holds is True, f.reason
    ev = f.evidence
    assert "ellipsoid" in ev["method"]
    def matrix(rows):
        return np.array(sp.Matrix([[sp.Rational(v) for v in row] for row in rows]), dtype=float)

    P, P0 = matrix(ev["P"]), matrix(ev["stages"][0]["P"])  # the last stage's V, the first stage's
    xc = np.array([float(sp.Rational(v)) for v in ev["center"]])
    c1, t1 = float(sp.Rational(ev["c1"])), ev["t1_bound"]
    c2 = float(sp.Rational(ev["stages"][0]["c2"]))
    # the initial ball |x| <= 1 lies in the first stage's {V <= c2}
    assert (math.sqrt(np.linalg.eigvalsh(P0).max()) + math.sqrt(xc @ P0 @ xc)) ** 2 <= c2 * (1 + 1e-9)
    # the rest points for constant loads T in [-0.5, 0.5] (hand: 30 e + 9.81 sin(q_d + e) = -T)
    rest = {T: brentq(lambda e: 30 * e + 9.81 * math.sin(0.785 + e) + T, -1, 1) for T in (-0.5, 0.0, 0.5)}
    for e in rest.values():
        y = np.array([e, 0, e, 0]) - xc
        assert y @ P @ y <= c1
    true_eta = max(math.sqrt(2) * abs(e) for e in rest.values())
    true_e = max(abs(e) for e in rest.values())
    rng = np.random.default_rng(11)
    for k in range(6):
        d = rng.normal(size=4)
        x0 = d / np.linalg.norm(d) * rng.uniform(0.6, 1.0)
        T = 0.5 if k % 2 else -0.5
        sol = solve_ivp(_pendulum(T), (0, t1 + 1), x0, method="LSODA", rtol=1e-8, atol=1e-10, max_step=0.01)
        y = sol.y - xc[:, None]
        assert np.einsum("it,ij,jt->t", y, P0, y).max() <= c2 * (1 + 1e-9)
        V = np.einsum("it,ij,jt->t", y, P, y)
        after = sol.t >= t1
        assert V[after].max() <= c1  # inside the ultimate set from t1 on
        assert np.linalg.norm(sol.y[:, after], axis=0).max() <= ev["eta"]
    # not far larger than the truth: measured eta / true 0.89 / 0.28 = 3.2; on |e| itself
    # 0.229 / 0.198 = 1.15
    box_e = float(ev["ultimate_box"].split("e1 in [")[1].split(",")[0])
    assert ev["eta"] / true_eta < 4
    assert abs(box_e) / true_e < 1.3
    assert ev["t1_bound"] < 60


@pytest.mark.parametrize("name, T", [("pendulum-pd-observer-uub-too-tight.toml", 0.5),
                                     ("pendulum-pd-observer-uub-large-load.toml", 40.0)])
def test_claims_below_the_true_offset_never_pass(name, T):
    spec = load_spec(ROOT / "tests" / "specs" / "negative" / name)
    claim = spec.claims[0]
    f = lookup(claim.kind).check(spec.model, claim)
    assert f.holds is not True
    # independent truth: a constant load's rest point already lies outside the claimed ball
    e = brentq(lambda e: 30 * e + 9.81 * math.sin(0.785 + e) + T, -3, 1)
    assert math.sqrt(2) * abs(e) > claim.options.eta_at_most


def test_coulomb_friction_left_in_the_loop_is_refused_by_the_ellipsoid():
    # without friction_bound the sign(q') stays in the field: the mean value theorem does not apply
    x, v = sp.symbols("x v", real=True)
    with pytest.raises(Refused, match="not differentiable"):
        EllipsoidUUB(_system([v, -x - v - sp.sign(v) / 10], [[0], [1]], [x, v], [0], sp.Rational(1, 10)))


def test_cubic_damping_bound_contains_the_true_ultimate_set():
    # x' = -x - x^3 + delta, |delta| <= d: V' = 2x(-x - x^3 + delta) < 0 exactly when |x| + |x|^3 > d, so the
    # true ultimate set is |x| <= r with r + r^3 = d (d = 1: r = 0.6823). The mean-value Jacobian
    # -1 - 3 zeta^2 lies in [-1 - 3h^2, -1] on the hull: the proof can only use the linear -1, and gives
    # (1.05) d; it must contain [-r, r] and be the linear bound, not more
    x = sp.Symbol("x", real=True)
    d = sp.Integer(1)
    E = EllipsoidUUB(_system([-x - x**3], [[1]], [x], [0], d))
    bd = E.bound(sp.Matrix([[1]]), 2.0, (sp.Integer(1), sp.Integer(1)))
    assert bd.holds, bd.detail
    r = brentq(lambda s: s + s**3 - 1, 0, 1)
    assert abs(r - 0.6823) < 1e-4
    assert r <= math.sqrt(bd.c1) <= 1.06 * float(d)
    # the second stage starts from the first ellipsoid: containment needs lambda > 1 only
    stage2 = E.bound(sp.Matrix([[1]]), 2.0, (sp.Integer(1), sp.Integer(1)), start=(sp.Matrix([[1]]), bd.c1_exact))
    assert stage2.c2 >= bd.c1


PI2D_UUB = """
[design]
name = "pendulum-pi2d-uub"
[parameters]
m = 1
l = 1
g0 = 9.81
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [["m*l**2"]]
potential = "m*g0*l*(1 - cos(q))"
disturbance_bound = 0.2
[controller]
kind = "pi2d"
kp = [60]
kd = [7]
ki = [5]
a = [150]
b = [150]
q_d = [0.785]
[[claims]]
id = "uub"
kind = "energy_lyapunov"
property = "UUB"
initial_ball = 0.3
"""


def test_pi2d_ultimate_bound_contains_the_constant_load_rest_points(tmp_path):
    # PI2D (Prop. 7) with |T| <= 0.2: the ellipsoid path proves UUB (the box cover did not). With
    # integral action a constant load T leaves no offset: the rest point is (q~, q', theta, z) =
    # (0, 0, 0, -T) (checked below to be an exact equilibrium of the loop plus G T); it must lie in
    # the proven ultimate set
    path = tmp_path / "pi2d.toml"
    path.write_text(PI2D_UUB)
    spec = load_spec(path)
    f = lookup(spec.claims[0].kind).check(spec.model, spec.claims[0])
    assert f.holds is True, f.reason
    ev = f.evidence
    P = np.array(sp.Matrix([[sp.Rational(v) for v in row] for row in ev["P"]]), dtype=float)
    xc = np.array([float(sp.Rational(v)) for v in ev["center"]])
    c1 = float(sp.Rational(ev["c1"]))
    sys_ = uub_system(spec.model, drop_compensation=False)
    for T in (-0.2, 0.2):
        rest = {s: v for s, v in zip(sys_.coords.xi, (0, 0, 0, -sp.Rational(T)))}
        assert all(sp.simplify(e) == 0 for e in (sys_.F0 + sys_.G * sp.Rational(T)).xreplace(rest))
        y = np.array([0, 0, 0, -T]) - xc
        assert y @ P @ y <= c1


# -- the proven V handed on as a typed certificate ------------------------------------------------
def _two_oscillators(delta0):
    # x1' = x2, x2' = -x1 - 3 x2 + delta, and the same pair without input: a 4-state linear loop
    # (the staged path wants the article's four blocks), |delta - delta0| <= 1/10
    x = sp.symbols("x1:5", real=True)
    F0 = [x[1], -x[0] - 3 * x[1], x[3], -x[2] - 3 * x[3]]
    return _system(F0, [[0], [1], [0], [0]], x, [delta0], sp.Rational(1, 10)), x


def test_uub_certificates_are_the_proven_stage_ellipsoids():
    from nlverify.proof import Decrease
    from nlverify.theory.regions.staged_ellipsoid import prove_uub_ellipsoid

    sys_, x = _two_oscillators(0)
    proof = prove_uub_ellipsoid(sys_, 1.0)
    assert proof.holds is True, [s.detail for s in proof.steps]
    stages = proof.evidence["stages"]
    assert len(proof.certificates) == len(stages) >= 1
    center = [sp.Rational(v) for v in proof.evidence["center"]]
    y = sp.Matrix(x) - sp.Matrix(center)
    for cert, stage in zip(proof.certificates, stages):
        assert cert.decrease is Decrease.INVARIANT and cert.states == x
        assert cert.level == sp.Rational(stage["c2"])
        P = sp.Matrix([[sp.Rational(v) for v in row] for row in stage["P"]])
        assert sp.expand(cert.V - (y.T * P * y)[0]) == 0  # X = xi here: the very V of the stage
    # {V <= c2} is invariant along the loop itself (delta = 0 is one of the inputs): V' < 0 on V = c2
    cert, P = proof.certificates[0], np.array(sp.Matrix(stages[0]["P"]).applyfunc(sp.Rational), dtype=float)
    grad = sp.lambdify(x, [sp.diff(cert.V, s) for s in x])
    c2, xc = float(cert.level), np.array([float(c) for c in center])
    rng = np.random.default_rng(3)
    L = np.linalg.cholesky(P)
    for _ in range(200):
        d = rng.normal(size=4)
        pt = xc + np.linalg.solve(L.T, d / np.linalg.norm(d) * math.sqrt(c2))
        f = [pt[1], -pt[0] - 3 * pt[1], pt[3], -pt[2] - 3 * pt[3]]
        assert np.dot(grad(*pt), f) < 0


def test_no_certificate_when_the_proof_is_about_another_law():
    # delta0 = -B u* != 0: the proof is about the law without u*, so the spec's loop (delta = 0, far
    # outside |delta - delta0| <= 1/10) is not covered and no certificate may be handed on
    from nlverify.theory.regions.staged_ellipsoid import prove_uub_ellipsoid

    sys_, _ = _two_oscillators(sp.Rational(1, 2))
    proof = prove_uub_ellipsoid(sys_, 1.0)
    assert proof.holds is True, [s.detail for s in proof.steps]
    assert proof.certificates == ()


def test_pi2d_uub_certificate_over_the_loop_states(tmp_path):
    # the same claim as above, through prove_uub: V over the loop's own states (q, q', v, qc) equals
    # (xi - xi*)'P(xi - xi*) at X = X0 + M xi, exactly, at rational points
    from nlverify.budget import Budget
    from nlverify.proof import Decrease
    from nlverify.theory.regions import prove_uub

    path = tmp_path / "pi2d.toml"
    path.write_text(PI2D_UUB)
    spec = load_spec(path)
    proof = prove_uub(spec.model, 0.3, False, Budget(20000, 200_000_000))
    assert proof.holds is True
    sys_ = uub_system(spec.model, drop_compensation=False)
    coords = sys_.coords
    assert coords.states == tuple(spec.model.closed_loop.states)
    center = sp.Matrix([sp.Rational(v) for v in proof.evidence["center"]])
    for cert, stage in zip(proof.certificates, proof.evidence["stages"]):
        assert cert.decrease is Decrease.INVARIANT and cert.level == sp.Rational(stage["c2"])
        P = sp.Matrix([[sp.Rational(v) for v in row] for row in stage["P"]])
        for xi in ([sp.Rational(1, 7), -2, sp.Rational(3, 5), sp.Rational(1, 3)], [0, 0, 0, 0]):
            X = coords.substitution(coords.states)  # X = X0 + M xi
            at = {s: X[s].xreplace(dict(zip(coords.xi, xi))) for s in coords.states}
            y = sp.Matrix(xi) - center
            assert sp.simplify(cert.V.xreplace(at) - (y.T * P * y)[0]) == 0
    assert len(proof.certificates) == len(proof.evidence["stages"])
