"""Tomei's adaptive PD as an energy_lyapunov certificate (theory/energy/adaptive_pd.py): the certificate
against a hand-coded Pelican loop, and the cases that must not pass."""

from __future__ import annotations

import numpy as np


import hand_pelican as hp

SPEC = "specs/pelican-pd-adaptive.toml"
REGRESSOR = 'regressor = [["g0*sin(q1)", "g0*sin(q1 + q2)"], [0, "g0*sin(q1 + q2)"]]'


def test_shipped_claims_pass(check_claim):
    assert check_claim(SPEC, "converges").holds is True
    assert check_claim(SPEC, "global").holds is True


def test_tomei_function_decreases_along_the_hand_coded_loop():
    # D, C, g of the Pelican arm by hand; V = gamma (1/2 q'D q' + 1/2 q~'Kp q~) + h'D q' + 1/2 |theta~|^2
    # with h = 2 q~/(1 + 2 |q~|^2); V' by the chain rule (dD/dq2 by central differences)
    Kp, Kd, gamma = np.diag([30.0, 30.0]), np.diag([7.0, 3.0]), 2.0
    qd = np.array([0.785, 1.571])
    D, C, Phi = hp.D, hp.C, hp.Phi

    rng = np.random.default_rng(11)
    for _ in range(3000):
        scale = 10 ** rng.uniform(-1.5, 1.3)
        e, dq = rng.normal(size=2) * scale, rng.normal(size=2) * scale * rng.uniform(0, 1)
        th_err = rng.normal(size=2) * 10 ** rng.uniform(-2, 2)
        q = qd + e
        n2 = e @ e
        h = 2 * e / (1 + 2 * n2)
        jac = 2 * np.eye(2) / (1 + 2 * n2) - 8 * np.outer(e, e) / (1 + 2 * n2) ** 2
        Dq = D(q)
        V = gamma * (0.5 * dq @ Dq @ dq + 0.5 * e @ Kp @ e) + h @ Dq @ dq + 0.5 * th_err @ th_err
        ddq = np.linalg.solve(Dq, -Kp @ e - Kd @ dq - C(q, dq) @ dq + Phi(q) @ th_err)
        dth = -Phi(q).T @ (gamma * dq + h)
        step = 1e-6
        dD = [np.zeros((2, 2)), (D(q + [0, step]) - D(q - [0, step])) / (2 * step)]
        grad_q = np.array([gamma * 0.5 * dq @ dD[k] @ dq + h @ dD[k] @ dq for k in range(2)])
        grad_q += gamma * Kp @ e + jac.T @ Dq @ dq
        vdot = grad_q @ dq + (gamma * Dq @ dq + Dq @ h) @ ddq + th_err @ dth
        assert V > 0
        assert vdot < 0, (e, dq, th_err, vdot)


def test_rank_deficient_regressor_at_q_d_converges_but_gas_is_not_claimed(check_claim, write_spec):
    # q1d + q2d = 0: Phi(q_d) = [[g0 sin(q1d), 0], [0, 0]] has rank 1, theta_hat can settle anywhere
    # on theta + ker Phi(q_d) (a line of equilibria): convergence of q~, q' holds, GAS does not
    text = open(SPEC).read().replace("q_d = [0.785, 1.571]", "q_d = [0.785, -0.785]")
    assert check_claim(write_spec(text), "converges").holds is True
    f = check_claim(write_spec(text), "global")
    assert f.holds is None and "rank" in f.reason


def test_a_regressor_that_is_wrong_away_from_q_d_never_passes(check_claim, write_spec):
    # Phi theta = g at q_d (so q_d is still an equilibrium) but not elsewhere: the V' identity fails
    text = open(SPEC).read().replace(REGRESSOR, REGRESSOR.replace('"g0*sin(q1)"', '"g0*sin(q1) + (q1 - 0.785)**2"'))
    assert text != open(SPEC).read()
    f = check_claim(write_spec(text), "converges")
    assert f.holds is None and "identity" in f.summary


def test_gamma_below_gamma_star_never_passes(check_claim, write_spec):
    text = open(SPEC).read().replace("gamma = 2", "gamma = 0.5")  # gamma* is about 1.27 (and above 1.2)
    f = check_claim(write_spec(text), "converges")
    assert f.holds is None and "gamma" in f.summary
