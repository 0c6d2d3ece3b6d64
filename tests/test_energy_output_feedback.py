"""energy_lyapunov for the position-feedback loops: PD + observer (Prop. 8) and PI2D (Prop. 7).

The loop fields are checked against hand-derived equations of a one-link pendulum, the certificates
against designs that must not pass, and the ultimate bound against simulations that start on the
outer level set (a simulation may only confirm, never prove).
"""

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from nlverify.errors import SpecError
from nlverify.pipeline import load_spec
from nlverify.theory.regions import prove_regional, whitening
from nlverify.theory.regions.coordinates import article_coordinates, jacobian_at_zero, transformed_field
from nlverify.theory.regions.quadratic_v import quadratic_v
from nlverify.theory.regions.uub_system import friction_bound_holds, uub_system
from nlverify.budget import Budget
from nlverify.interval.boxes import Region

ROOT = Path(__file__).resolve().parents[1]

PENDULUM = """
[design]
name = "pend"
[parameters]
m = 2
l = 1
g0 = 10
[plant]
kind = "euler_lagrange"
coordinates = ["q"]
inertia = [["m*l**2"]]
potential = "m*g0*l*(1 - cos(q))"
{plant}
[controller]
{controller}
[[claims]]
id = "energy"
kind = "energy_lyapunov"
{options}
"""

OBSERVER = 'kind = "pd_observer"\nkp = [{kp}]\nkd = [8]\nlp = [{lp}]\nld = [{ld}]\ngravity_compensation = true\nq_d = [0.5]'
PI2D = 'kind = "pi2d"\nkp = [{kp}]\nkd = [8]\nki = [4]\na = [100]\nb = [{b}]\nq_d = [0.5]'


def _spec(tmp_path, controller, options="", plant=""):
    path = tmp_path / "pend.toml"
    path.write_text(PENDULUM.format(controller=controller, options=options, plant=plant))
    return load_spec(path)


# -- the loop in the article's coordinates, against the hand derivation ----------------------------
def test_observer_field_matches_hand_derivation(tmp_path):
    # m l^2 q'' = u - m g l sin q, u = -kd e_hat' - kp e_hat + m g l sin(q_d);
    # e_hat' = w + ld (e - e_hat), w' = lp (e - e_hat), so e_hat'' = lp (e - e_hat) + ld (e' - e_hat')
    spec = _spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40))
    coords = article_coordinates(spec.model)
    e, de, eh, deh = coords.xi
    q_d = sp.Rational(1, 2)
    hand = sp.Matrix([de, (-8 * deh - 40 * eh + 20 * sp.sin(q_d) - 20 * sp.sin(q_d + e)) / 2,
                      deh, 400 * (e - eh) + 40 * (de - deh)])
    F = transformed_field(spec.model, coords)
    assert all(sp.simplify(a - b) == 0 for a, b in zip(F, hand))
    # the derivative the proof bounds is V' = 2 x'P F for the x'Px it proves positive definite
    A = jacobian_at_zero(F, coords.xi)
    Q = quadratic_v(A, coords.xi)
    x = sp.Matrix(coords.xi)
    vdot = sum(sp.diff(Q.V, s) * f for s, f in zip(coords.xi, hand))
    assert sp.expand(vdot - 2 * (x.T * sp.Matrix(Q.P) * F)[0]) == 0


def test_pi2d_field_matches_hand_derivation(tmp_path):
    # u = -kp q~ - kd theta + v, theta = qc + b q, qc' = -a theta, v' = -ki (q~ - theta);
    # in (q~, q', theta, z = v - u*): theta' = -a theta + b q', z' = -ki (q~ - theta)
    spec = _spec(tmp_path, PI2D.format(kp=90, b=60))
    coords = article_coordinates(spec.model)
    qt, dq, th, z = coords.xi
    q_d = sp.Rational(1, 2)
    u_star = 20 * sp.sin(q_d)
    hand = sp.Matrix([dq, (-90 * qt - 8 * th + z + u_star - 20 * sp.sin(q_d + qt)) / 2,
                      -100 * th + 60 * dq, -4 * (qt - th)])
    F = transformed_field(spec.model, coords)
    assert all(sp.simplify(a - b) == 0 for a, b in zip(F, hand))


def test_uub_nominal_loop_and_input_matrix_by_hand(tmp_path):
    # without u* the plant sees delta = -m g l sin(q_d) - F - T through 1/(m l^2) in e''
    plant = 'friction = ["0.3*dq + 0.2*sign(dq)"]\nfriction_bound = [0.2, 0.3]\ndisturbance_bound = 0.25'
    spec = _spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40), plant=plant)
    sys_ = uub_system(spec.model, drop_compensation=True)
    e, de, eh, deh = sys_.coords.xi
    nominal = (-8 * deh - 40 * eh + 20 * sp.sin(sp.Rational(1, 2)) - 20 * sp.sin(sp.Rational(1, 2) + e)) / 2
    assert sp.simplify(sys_.F0[1] - nominal) == 0  # the friction is taken out (it is a bounded input)
    assert not sys_.F0.has(sp.sign)
    assert list(sys_.G) == [0, sp.Rational(1, 2), 0, 0]
    # Delta = |m g l sin(q_d)| + k_t + k_f1 (+ k_f2 |q'| per box)
    expected = 20 * math.sin(0.5) + 0.25 + 0.2
    assert abs(float(sys_.delta_const.mid()) - expected) < 1e-12 and sys_.k_f2 == sp.Rational(3, 10)


# -- LAS: proven, and designs that must not pass -----------------------------------------------
def test_observer_las_on_a_ball(tmp_path, check_claim):
    spec = _spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40), 'property = "LAS"\nregion = { ball = 0.5 }')
    f = check_claim(spec)
    assert f.holds is True, f.reason
    assert "quadratic V" in f.evidence["template"] and "Proposition 8" in f.summary
    # the proven level set lies inside the stated ball: c <= lambda_min(P) r^2
    P = np.array(sp.Matrix([[sp.Rational(v) for v in row] for row in f.evidence["P"]]), dtype=float)
    assert float(sp.Rational(f.evidence["level"])) <= np.linalg.eigvalsh(P).min() * 0.25 * (1 + 1e-12)


def test_pi2d_las_on_a_box(tmp_path, check_claim):
    spec = _spec(tmp_path, PI2D.format(kp=90, b=60), 'region = { box = [0.2, 1, 1, 1] }')
    f = check_claim(spec)
    assert f.holds is True, f.reason
    assert "Proposition 7" in f.summary


def test_unstable_observer_gains_never_pass(tmp_path, check_claim):
    # slow observer: e_hat'' = lp (e - e_hat) + ld (e' - e_hat') with lp = ld = 1 and kd = 8 makes the
    # linearization unstable (checked below independently from the characteristic polynomial)
    spec = _spec(tmp_path, OBSERVER.format(kp=40, lp=1, ld=1), 'region = { ball = 0.1 }')
    A = jacobian_at_zero(transformed_field(spec.model, article_coordinates(spec.model)),
                           article_coordinates(spec.model).xi)
    assert max(np.linalg.eigvals(np.array(A.evalf(), dtype=float)).real) > 0
    f = check_claim(spec)
    assert f.holds is None and "not Hurwitz" in f.reason


def test_certified_level_set_excludes_a_second_equilibrium(tmp_path, check_claim):
    # kp = 5 < m g l = 20: the compensated loop has a second equilibrium e* with
    # 5 e* + 20 (sin(q_d + e*) - sin(q_d)) = 0; a region containing it cannot be in the region of attraction
    def residual(e):
        return 5 * e + 20 * (math.sin(0.5 + e) - math.sin(0.5))

    e_star = brentq(residual, 2.0, 3.5)  # about 2.886, with e_hat = e and zero rates
    spec = _spec(tmp_path, OBSERVER.format(kp=5, lp=400, ld=40),
                 f'region = {{ box = [{abs(e_star) + 0.1:.3f}, 1, {abs(e_star) + 0.1:.3f}, 1] }}\nmax_boxes = 4000')
    f = check_claim(spec)
    # the region may hold e*, but a sound certificate's level set cannot: V(x*) > c
    if f.holds:
        P = sp.Matrix([[sp.Rational(v) for v in row] for row in f.evidence["P"]])
        x_star = sp.Matrix([sp.Float(e_star, 30), 0, sp.Float(e_star, 30), 0])
        assert (x_star.T * P * x_star)[0] > sp.Rational(f.evidence["level"])


def test_coulomb_friction_refuses_las(tmp_path, check_claim):
    plant = 'friction = ["0.2*sign(dq)"]\nfriction_bound = [0.2, 0]'
    f = check_claim(_spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40), 'region = { ball = 0.2 }', plant))
    assert f.holds is None and "Coulomb" in f.reason


def test_gas_is_not_claimed(tmp_path, check_claim):
    f = check_claim(_spec(tmp_path, PI2D.format(kp=90, b=60), 'property = "GAS"'))
    assert f.holds is None and "semiglobal" in f.summary


@pytest.mark.parametrize("options, key", [
    ('property = "LAS"\ninitial_ball = 1', "initial_ball"),
    ('property = "UUB"\nregion = { ball = 1 }', "region"),
    ('region = { box = [1, 1] }', "box"),
    ('epsilon = 0.5', "epsilon"),
])
def test_option_errors(tmp_path, options, key):
    with pytest.raises(SpecError) as err:
        _spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40), options)
    assert key in str(err.value)


def test_pi2d_has_no_gravity_compensation_option(tmp_path):
    with pytest.raises(SpecError) as err:
        _spec(tmp_path, PI2D.format(kp=90, b=60), 'property = "UUB"\ngravity_compensation = false')
    assert "pd_observer option" in str(err.value)


# -- UUB: the bound, and simulations that start on the outer level set ----------------------------
def _uub_loop(T: float):
    """The shipped pendulum (m = l = 1, g = 9.81, fv = 0.1) under u = -7 e_hat' - 30 e_hat (no u*),
    observer lp = 400, ld = 40, with a constant load T, in x = (e, e', e_hat, e_hat'), by hand."""
    def rhs(t, x):
        e, de, eh, deh = x
        u = -7 * deh - 30 * eh
        dde = u - 9.81 * math.sin(0.785 + e) - 0.1 * de - T
        return [de, dde, deh, 400 * (e - eh) + 40 * (de - deh)]
    return rhs


@pytest.mark.slow
def test_uub_bound_is_consistent_with_simulation(check_claim):
    spec = load_spec(ROOT / "specs" / "pendulum-pd-observer.toml")
    f = check_claim(spec, "ultimate-bound")
    assert f.holds is True, f.reason
    ev = f.evidence
    # the first stage (whose {V <= c2} holds the initial ball) when the proof ran in stages
    first = ev["stages"][0] if "stages" in ev else ev
    P = np.array(sp.Matrix([[sp.Rational(v) for v in row] for row in first["P"]]), dtype=float)
    c1, c2 = float(sp.Rational(first["c1"])), float(sp.Rational(first["c2"]))
    # V = (x - x*)'P(x - x*) about the evidence's centre (0 for the annulus cover)
    xc = np.array([float(sp.Rational(v)) for v in ev.get("center", ["0"] * 4)])
    assert c1 < c2 and ev["eta"] >= math.sqrt(c1 / np.linalg.eigvalsh(P).max())
    # the loop's true rest point (T = 0): 30 e + 9.81 (sin(q_d + e) - sin q_d) = -9.81 sin q_d, e_hat = e;
    # it must lie in the ultimate set {V <= c1}
    e_eq = brentq(lambda e: 30 * e + 9.81 * math.sin(0.785 + e), -1, 1)
    x_eq = np.array([e_eq, 0, e_eq, 0]) - xc
    assert x_eq @ P @ x_eq <= c1
    # start on the outer level set {V = c2} (which holds the initial ball), with the extreme loads
    L = np.linalg.cholesky(P)
    rng = np.random.default_rng(5)
    for k in range(6):
        d = rng.normal(size=4)
        d /= np.linalg.norm(d)
        x0 = xc + np.linalg.solve(L.T, d * math.sqrt(c2) * (1 - 1e-6))
        T = 0.5 if k % 2 else -0.5
        sol = solve_ivp(_uub_loop(T), (0, 20), x0, method="LSODA", rtol=1e-9, atol=1e-11, max_step=0.005)
        y = sol.y - xc[:, None]
        V = np.einsum("it,ij,jt->t", y, P, y)
        assert V.max() <= c2 * (1 + 1e-6)  # {V <= c2} is invariant
        assert V[-1] <= c1  # and the trajectory has entered {V <= c1}
        assert np.linalg.norm(sol.y[:, -1]) <= ev["eta"]


def test_two_link_observer_loop_is_certified_and_the_size_guard_still_refuses(monkeypatch):
    # the 8-state Pelican loop: -V' in product form through the compiled evaluator (forward-mode
    # Hessian, no symbolic expansion) proves ball 0.1 in seconds; the size guard stays for larger loops
    spec = load_spec(ROOT / "specs" / "pelican-pd-observer.toml")
    proof = prove_regional(spec.model, Region("ball", (0.1,)), Budget(20000, 200_000_000))
    assert proof.holds is True, [s.detail for s in proof.steps]
    P = np.array(sp.Matrix([[sp.Rational(v) for v in row] for row in proof.evidence["P"]]), dtype=float)
    assert float(proof.level) <= np.linalg.eigvalsh(P).min() * 0.01 * (1 + 1e-12)
    monkeypatch.setattr(whitening, "MAX_FIELD_OPS", 100)
    refused = prove_regional(spec.model, Region("ball", (0.1,)), Budget(4000, 50_000_000))
    assert refused.holds is None
    assert any("operations" in s.detail for s in refused.steps if s.holds is None)


def test_declared_friction_bound_is_checked():
    F = sp.Matrix([sp.Symbol("dq") * sp.Rational(3, 10) + sp.Rational(1, 5) * sp.sign(sp.Symbol("dq"))])
    dq = (sp.Symbol("dq"),)
    assert friction_bound_holds(F, dq, sp.Rational(1, 5), sp.Rational(3, 10))[0]
    ok, why = friction_bound_holds(F, dq, sp.Rational(1, 10), sp.Rational(3, 10))
    assert not ok and "k_f1 >= 0.2" in why
    assert not friction_bound_holds(F, dq, sp.Rational(1, 5), sp.Rational(1, 10))[0]


def test_understated_friction_bound_never_passes(tmp_path, check_claim):
    plant = 'friction = ["5*dq"]\nfriction_bound = [0, 0.1]'
    spec = _spec(tmp_path, OBSERVER.format(kp=40, lp=400, ld=40), 'property = "UUB"\ninitial_ball = 0.2', plant)
    f = check_claim(spec)
    assert f.holds is None and "friction_bound is not verified" in f.reason


# -- the proven V handed on as a typed certificate ------------------------------------------------
def test_regional_certificate_is_the_proven_v_over_the_loop_states(tmp_path):
    # V(X) at X = X0 + M xi equals xi'P xi exactly (P and the level as in the evidence), and V'
    # computed from the certificate alone, along the spec's loop, is negative on {V = c}
    from nlverify.proof import Decrease

    spec = _spec(tmp_path, PI2D.format(kp=90, b=60), 'region = { box = [0.2, 1, 1, 1] }')
    proof = prove_regional(spec.model, Region("box", (0.2, 1, 1, 1)), Budget(20000, 200_000_000))
    assert proof.holds is True
    (cert,) = proof.certificates
    loop = spec.model.closed_loop
    assert cert.decrease is Decrease.SUBLEVEL and cert.level == proof.level and cert.states == tuple(loop.states)
    coords = article_coordinates(spec.model)
    P = sp.Matrix([[sp.Rational(v) for v in row] for row in proof.evidence["P"]])
    X = coords.substitution(loop.states)
    for xi in ([sp.Rational(1, 10), 0, sp.Rational(-1, 3), 2], [sp.Rational(-1, 50), sp.Rational(7, 9), 0, 0]):
        at = {s: X[s].xreplace(dict(zip(coords.xi, xi))) for s in loop.states}
        assert sp.simplify(cert.V.xreplace(at) - (sp.Matrix(xi).T * P * sp.Matrix(xi))[0]) == 0
    num = spec.model.numeric
    f = sp.lambdify(loop.states, [num(fi) for fi in loop.f])
    grad = sp.lambdify(loop.states, [sp.diff(cert.V, s) for s in loop.states])
    X0 = np.array([float(num(v)) for v in loop.equilibrium])
    Minv = np.linalg.inv(np.array(coords.M, dtype=float))
    Pf = np.array(P, dtype=float)
    L = np.linalg.cholesky(Pf)
    rng = np.random.default_rng(6)
    for _ in range(300):
        d = rng.normal(size=4)
        xi = np.linalg.solve(L.T, d / np.linalg.norm(d) * math.sqrt(float(cert.level)))
        pt = X0 + np.linalg.solve(Minv, xi)
        assert np.dot(grad(*pt), f(*pt)) < 0
