"""GAS of Kelly's normalized and Arimoto's saturated PID (theory/energy/global_pid.py): the explicit
thresholds against hand algebra, the bound lemmas as properties, the certificates against the
true loop (a hand-coded Pelican arm, not the code under test), and designs that must not pass."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from nlverify.claims.registry import lookup
from nlverify.pipeline import load_spec
from nlverify.theory.energy import global_pid as G
from nlverify.theory.energy.derivative import forces, identically_zero_with_free_atoms, time_derivative
from nlverify.theory.energy.loop import Loop

import hand_pelican as hp

GAS_SPEC = "specs/pelican-pid-normalized-gas.toml"
SAT_SPEC = "specs/pelican-pid-saturated-gas.toml"
KELLY = G.shape_of("pid_normalized", 1)
PENDULUM = "specs/pendulum-pid-normalized.toml"


def _check(path, claim_id, text=None, tmp_path=None, kind=None):
    if text is not None:
        path = tmp_path / "spec.toml"
        path.write_text(text)
    spec = load_spec(path)
    claim = next(c for c in spec.claims if c.id == claim_id)
    return spec.model, lookup(kind or claim.kind).check(spec.model, claim)


def test_epsilon_star_of_a_hand_solved_case():
    # d_m = d_M = 1, k_c = k_g = 0, K = 2, Kp = Ki = 1: mu = 1 - t and
    # delta_max = min(2, 8 mu / (4 + 4 mu), sqrt(mu)) = 2 mu / (1 + mu) (since 2 sqrt(mu) <= 1 + mu).
    # eps*(t) = 2 t (1 - t) / (2 - t) peaks where t^2 - 4 t + 2 = 0: t = 2 - sqrt(2), eps* = 6 - 4 sqrt(2).
    c = {"d_m": 1.0, "d_M": 1.0, "k_c": 0.0, "k_g": 0.0, "lam_K": 2.0, "norm2_K": 4.0}
    est, t, upper = G.epsilon_star(np.eye(1), np.eye(1), c, KELLY, cells=2000)
    assert est == pytest.approx(6 - 4 * math.sqrt(2), rel=1e-5)
    assert t == pytest.approx(2 - math.sqrt(2), abs=1e-3)
    assert est <= 6 - 4 * math.sqrt(2) <= upper


def test_exact_conditions_of_a_hand_solved_case():
    c = G.Constants(*(sp.Integer(v) for v in (1, 1, 0, 0, 2, 4)))
    one = sp.eye(1)
    # t = 1/2: Kp - t Ki = 1/2, so lambda must be just below 1/2 (= 1/2 is only PSD); delta = 2 eps
    ok, _ = G.exact_conditions(sp.Rational(1, 6), sp.Rational(1, 2), sp.Rational(49, 100), one, one, c, KELLY)
    assert ok  # delta = 1/3 < 2 mu / (1 + mu) = 0.658
    ok, checks = G.exact_conditions(sp.Rational(1, 2), sp.Rational(1, 2), sp.Rational(49, 100), one, one, c, KELLY)
    assert not ok and not checks["(C) 4 alpha mu > delta |K|^2"]  # delta = 1: 4 * 1 * 0.49 < 4
    ok, checks = G.exact_conditions(sp.Rational(1, 6), sp.Rational(1, 2), sp.Rational(1, 2), one, one, c, KELLY)
    assert not ok and not checks["Kp - t Ki - lambda I > 0"]


def _normalized(e):
    r = np.linalg.norm(e)
    jac = np.eye(2) / (1 + r) - (np.outer(e, e) / (r * (1 + r) ** 2) if r > 0 else 0)
    return e / (1 + r), jac


def _saturated(e):
    return np.clip(e, -1, 1), np.diag((np.abs(e) < 1).astype(float))


@pytest.mark.parametrize("path, Ki, eps, h", [
    (GAS_SPEC, (70.0, 100.0), 0.25, _normalized),
    (SAT_SPEC, (17.5, 25.0), 1.0, _saturated),
])
def test_certificate_decreases_along_the_true_pelican_loop_far_from_the_set_point(path, Ki, eps, h):
    # V and its gradient written out by hand here (chain rule, dD/dq2 by central differences);
    # V' = grad V . f along the hand-coded loop, at states up to 20 rad / 20 rad/s / 300 N m away
    model, f = _check(path, "global")
    assert f.holds is True, f.reason
    t, delta = float(sp.Rational(f.evidence["t"])), float(sp.Rational(f.evidence["delta"]))
    assert delta == pytest.approx(eps / t)
    D, C, U, g = hp.D, hp.C, hp.U, hp.g
    Kp, Kd, Ki = np.diag([60.0, 60.0]), np.diag([7.0, 3.0]), np.diag(Ki)
    Kp_shaped, Ki_inv = Kp - t * Ki, np.linalg.inv(Ki)
    qd = np.array([0.785, 1.571])
    gd = g(qd)

    def V_and_dot(x):
        q, dq, v = x[:2], x[2:4], x[4:]
        e = q - qd
        hv, jac = h(e)
        zeta = v - t * Ki @ e - gd
        Dq = D(q)
        V = (0.5 * dq @ Dq @ dq + U(q) - U(qd) - e @ gd + 0.5 * e @ Kp_shaped @ e + delta * hv @ Dq @ dq
             + zeta @ Ki_inv @ zeta / (2 * t))
        ddq = np.linalg.solve(Dq, -C(q, dq) @ dq - g(q) - Kp @ e - Kd @ dq + v)
        dv = -eps * Ki @ hv
        step = 1e-6
        dD = [np.zeros((2, 2)), (D(q + [0, step]) - D(q - [0, step])) / (2 * step)]
        grad_q = np.array([0.5 * dq @ dD[k] @ dq + delta * hv @ dD[k] @ dq for k in range(2)])
        grad_q += g(q) - gd + Kp_shaped @ e + delta * jac.T @ Dq @ dq - t * Ki @ Ki_inv @ zeta / t
        grad_dq = Dq @ dq + delta * Dq @ hv
        grad_v = Ki_inv @ zeta / t
        return V, grad_q @ dq + grad_dq @ ddq + grad_v @ dv

    rng = np.random.default_rng(7)
    for _ in range(3000):
        scale = 10 ** rng.uniform(-1.5, 1.3)
        e, dq = rng.normal(size=2) * scale, rng.normal(size=2) * scale * rng.uniform(0, 1)
        x = np.concatenate([qd + e, dq, gd + rng.normal(size=2) * 10 ** rng.uniform(-2, 2.5)])
        V, vdot = V_and_dot(x)
        assert V > 0
        assert vdot < 0, (x, vdot)


def test_epsilon_above_eps_star_fails_the_gain_condition_and_gas_is_not_claimed(tmp_path):
    # eps* is about 0.37 for these gains (its sampled upper bound below 0.38)
    text = open(GAS_SPEC).read().replace("eps = 0.25", "eps = 0.5")
    _, gains = _check(GAS_SPEC, "gains", text, tmp_path)
    assert gains.holds is False
    cond = gains.evidence["conditions"]["eps < eps* (Kelly's Lyapunov function, explicit)"]
    assert cond["holds"] is False and 0.36 < cond["star_upper_sampled"] < 0.38
    _, gas = _check(GAS_SPEC, "global", text, tmp_path)
    assert gas.holds is None  # not proven, and never a disproof


def test_pendulum_eps_star_by_hand():
    # unit pendulum: d_m = d_M = 1, k_c = 0, k_g = 9.81, K = 8, Kp = 30, Ki = 10:
    # mu = 20.19 - 10 t, delta_max = min(8, 32 mu / (64 + 4 mu), sqrt(mu)); on the optimum the middle
    # one binds, so eps* = max_t t * 8 mu / (16 + mu) (numerically, with scipy's scalar optimizer)
    from scipy.optimize import minimize_scalar

    best = minimize_scalar(lambda t: -t * 8 * (20.19 - 10 * t) / (16 + 20.19 - 10 * t), bounds=(0, 2.019),
                           method="bounded")
    model, f = _check(PENDULUM, "gains")
    cond = f.evidence["conditions"]["eps < eps* (Kelly's Lyapunov function, explicit)"]
    assert cond["holds"] is True
    assert cond["star_bound"] == pytest.approx(-best.fun, rel=2e-3)


def test_the_identity_check_catches_an_inconsistent_template():
    # delta must be eps / t for the zeta terms to cancel; with another delta V' keeps a zeta term
    model = load_spec(PENDULUM).model
    L = Loop(model)
    template, _ = G.template(model, sp.Rational(1, 2), sp.Rational(3, 2), KELLY)  # eps / t = 2
    tau, _ = forces(model)
    vdot, _ = time_derivative(model, template, tau)
    assert identically_zero_with_free_atoms(vdot - model.numeric(template.target), model.numeric(L.norm_sq)) is not True
    template, _ = G.template(model, sp.Rational(1, 2), sp.Integer(2), KELLY)
    vdot, _ = time_derivative(model, template, tau)
    assert identically_zero_with_free_atoms(vdot - model.numeric(template.target), model.numeric(L.norm_sq)) is True


def test_upright_pendulum_with_weak_spring_never_passes(tmp_path):
    # q_d = pi (upright) with Kp = 5 < m g l: the set-point is unstable (the linearization has a
    # positive eigenvalue), so neither the gains nor GAS may pass
    text = (open(PENDULUM).read().replace("kp = [30]", "kp = [5]").replace("q_d = [0.5]", "q_d = [3.14159]")
            + '\n[[claims]]\nid = "gas"\nkind = "energy_lyapunov"\nproperty = "GAS"\n')
    _, gas = _check(PENDULUM, "gas", text, tmp_path)
    assert gas.holds is not True
    _, gains = _check(PENDULUM, "gains", text, tmp_path)
    assert gains.holds is False


@pytest.mark.parametrize("edit, reason", [
    ('potential = "m*g0*l*(1 - cos(q))"', "friction"),
])
def test_outside_the_derivation_is_inconclusive_with_the_reason(tmp_path, edit, reason):
    text = (open(PENDULUM).read().replace(edit, edit + '\nfriction = ["0.3*dq**3"]')
            + '\n[[claims]]\nid = "gas"\nkind = "energy_lyapunov"\nproperty = "GAS"\n')
    _, gas = _check(PENDULUM, "gas", text, tmp_path)
    assert gas.holds is None and reason in (gas.reason or "")


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_saturation_lemma(n):
    # sum_i |sat(x_i)| |x_i| >= |sat(x)| |x| / sqrt(n): the bound Arimoto's decrease rests on
    rng = np.random.default_rng(n)
    x = rng.normal(size=(20000, n)) * 10 ** rng.uniform(-2, 3, size=(20000, n))
    s = np.clip(x, -1, 1)
    lhs = (np.abs(s) * np.abs(x)).sum(axis=1)
    rhs = np.linalg.norm(s, axis=1) * np.linalg.norm(x, axis=1) / math.sqrt(n)
    assert np.all(lhs >= rhs * (1 - 1e-12))
    worst = np.array([1e6] + [1.0] * (n - 1))  # (R, 1, ..., 1): the constant 1/sqrt(n) is tight
    sw = np.clip(worst, -1, 1)
    ratio = (np.abs(sw) * worst).sum() / (np.linalg.norm(sw) * np.linalg.norm(worst)) * math.sqrt(n)
    assert ratio == pytest.approx(1, abs=1e-5)


def test_shape_constants_bound_sqrt_n_on_the_safe_side():
    for n in range(1, 10):
        s = G.shape_of("pid_saturated", n)
        assert s.gamma**2 * n <= 1 <= s.kappa**2 / n


def test_saturated_identity_check_catches_an_inconsistent_template():
    model = load_spec(SAT_SPEC).model
    L = Loop(model)
    shape = G.shape_of("pid_saturated", 2)
    tau, _ = forces(model)
    for delta, expected in ((sp.Rational(3, 2), None), (sp.Integer(2), True)):  # eps / t = 2
        template, _ = G.template(model, sp.Rational(1, 2), delta, shape)
        vdot, _ = time_derivative(model, template, tau)
        assert identically_zero_with_free_atoms(vdot - model.numeric(template.target), model.numeric(L.norm_sq)) is expected


def test_saturated_ki_too_large_fails_and_gas_is_not_claimed(tmp_path):
    text = open(SAT_SPEC).read().replace("ki = [17.5, 25]", "ki = [70, 100]")  # sigma* ~ 0.37 of these
    _, gains = _check(SAT_SPEC, "gains", text, tmp_path)
    assert gains.holds is False
    _, gas = _check(SAT_SPEC, "global", text, tmp_path)
    assert gas.holds is None


def test_saturated_needs_diagonal_gains(tmp_path):
    text = open(SAT_SPEC).read().replace("kp = [60, 60]", "kp = [[60, 5], [5, 60]]")
    _, gas = _check(SAT_SPEC, "global", text, tmp_path)
    assert gas.holds is None and "diagonal" in gas.reason
