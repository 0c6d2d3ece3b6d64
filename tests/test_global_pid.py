"""GAS of Kelly's normalized PID (theory/global_pid.py): the explicit eps* against hand algebra,
the certificate against the true loop (a hand-coded Pelican arm, not the code under test), and
designs that must not pass."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from nlverify.claims.registry import lookup
from nlverify.spec.loader import load_spec
from nlverify.theory import global_pid as G

GAS_SPEC = "specs/pelican-pid-normalized-gas.toml"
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
    est, t, upper = G.epsilon_star(np.eye(1), np.eye(1), c, cells=2000)
    assert est == pytest.approx(6 - 4 * math.sqrt(2), rel=1e-5)
    assert t == pytest.approx(2 - math.sqrt(2), abs=1e-3)
    assert est <= 6 - 4 * math.sqrt(2) <= upper


def test_exact_conditions_of_a_hand_solved_case():
    c = G.Constants(*(sp.Integer(v) for v in (1, 1, 0, 0, 2, 4)))
    one = sp.eye(1)
    # t = 1/2, mu = 1/2 (Kp - t Ki - mu = 0 is only PSD, so mu must be just below): delta = 2 eps
    ok, _ = G._check_exact(sp.Rational(1, 6), sp.Rational(1, 2), sp.Rational(49, 100), one, one, c)
    assert ok  # delta = 1/3 < 2 mu / (1 + mu) = 0.658
    ok, checks = G._check_exact(sp.Rational(1, 2), sp.Rational(1, 2), sp.Rational(49, 100), one, one, c)
    assert not ok and not checks["(C) 4 alpha mu > delta |K|^2"]  # delta = 1: 4 * 1 * 0.49 < 4
    ok, checks = G._check_exact(sp.Rational(1, 6), sp.Rational(1, 2), sp.Rational(1, 2), one, one, c)
    assert not checks["(A) Kp - t Ki - (k_g + mu) I > 0"]


def _pelican():
    l1, lc1, lc2, m1, m2, I1, I2, g0 = 0.26, 0.0983, 0.0229, 6.5225, 2.0458, 0.1213, 0.0116, 9.81

    def D(q):
        c2 = math.cos(q[1])
        d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
        return np.array([[m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2, d12],
                         [d12, m2 * lc2**2 + I2]])

    def C(q, dq):
        h = -m2 * l1 * lc2 * math.sin(q[1])
        return np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])

    a, b = (m1 * lc1 + m2 * l1) * g0, m2 * lc2 * g0

    def U(q):
        return a * (1 - math.cos(q[0])) + b * (1 - math.cos(q[0] + q[1]))

    def g(q):
        return np.array([a * math.sin(q[0]) + b * math.sin(q[0] + q[1]), b * math.sin(q[0] + q[1])])

    return D, C, U, g


def test_certificate_decreases_along_the_true_pelican_loop_far_from_the_set_point():
    model, f = _check(GAS_SPEC, "global")
    assert f.holds is True, f.reason
    t, delta = float(sp.Rational(f.evidence["t"])), float(sp.Rational(f.evidence["delta"]))
    assert delta == pytest.approx(0.25 / t)
    D, C, U, g = _pelican()
    Kp, Kd, Ki, eps = np.diag([60.0, 60.0]), np.diag([7.0, 3.0]), np.diag([70.0, 100.0]), 0.25
    qd = np.array([0.785, 1.571])
    gd = g(qd)

    def field(x):
        q, dq, v = x[:2], x[2:4], x[4:]
        e = q - qd
        u = -Kp @ e - Kd @ dq + v
        ddq = np.linalg.solve(D(q), -C(q, dq) @ dq - g(q) + u)
        return np.concatenate([dq, ddq, -eps * Ki @ e / (1 + np.linalg.norm(e))])

    def V(x):
        q, dq, v = x[:2], x[2:4], x[4:]
        e = q - qd
        h = e / (1 + np.linalg.norm(e))
        zeta = v - t * Ki @ e - gd
        return (0.5 * dq @ D(q) @ dq + U(q) - U(qd) - e @ gd + 0.5 * e @ (Kp - t * Ki) @ e
                + delta * h @ D(q) @ dq + zeta @ np.linalg.inv(Ki) @ zeta / (2 * t))

    rng = np.random.default_rng(7)
    for _ in range(3000):
        scale = 10 ** rng.uniform(-1.5, 1.3)
        e, dq = rng.normal(size=2) * scale, rng.normal(size=2) * scale * rng.uniform(0, 1)
        x = np.concatenate([qd + e, dq, gd + rng.normal(size=2) * 10 ** rng.uniform(-2, 2.5)])
        fx = field(x)
        s = 1e-6 / max(1.0, np.linalg.norm(fx))
        vdot = (V(x + s * fx) - V(x - s * fx)) / (2 * s)
        assert V(x) > 0
        assert vdot < 0, (x, vdot)


def test_epsilon_above_eps_star_fails_the_gain_condition_and_gas_is_not_claimed(tmp_path):
    # eps* is about 0.37 for these gains (its sampled upper bound below 0.38)
    text = open(GAS_SPEC).read().replace("eps = 0.25", "eps = 0.5")
    _, gains = _check(GAS_SPEC, "gains", text, tmp_path)
    assert gains.holds is False
    cond = gains.evidence["conditions"]["eps < eps* (Kelly's Lyapunov function, explicit)"]
    assert cond["holds"] is False and 0.36 < cond["eps_star_upper_sampled"] < 0.38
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
    assert cond["eps_star_bound"] == pytest.approx(-best.fun, rel=2e-3)


def test_the_identity_check_catches_an_inconsistent_template():
    # delta must be eps / t for the zeta terms to cancel; with another delta V' keeps a zeta term
    model = load_spec(PENDULUM).model
    L = G._Loop(model)
    template, _ = G.normalized_template(model, sp.Rational(1, 2), sp.Rational(3, 2))  # eps / t = 2
    tau, _ = G.forces(model)
    vdot, _ = G.time_derivative(model, template, tau)
    assert G._identity(vdot - model.numeric(template.target), model.numeric(G._norm_sq(L))) is not True
    template, _ = G.normalized_template(model, sp.Rational(1, 2), sp.Integer(2))
    vdot, _ = G.time_derivative(model, template, tau)
    assert G._identity(vdot - model.numeric(template.target), model.numeric(G._norm_sq(L))) is True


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
