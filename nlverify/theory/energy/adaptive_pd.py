"""Tomei's adaptive PD (Eqs. (60)-(61)): his Lyapunov function as a certificate (issue 4, §5).

The loop (B u = −Kp q̃ − Kd q' + Φ(q) θ̂, Φ(q) θ = g(q), θ̃ = θ̂ − θ, K = Kd + R, no friction):
    D q'' = −Kp q̃ − K q' − C(q, q') q' + Φ(q) θ̃,   θ̂' = −Φ(q)ᵀ(γ q' + h),   h = 2q̃ / (1 + 2‖q̃‖²).
With V = γ(½ q'ᵀD q' + ½ q̃ᵀKp q̃) + hᵀD q' + ½‖θ̃‖² the θ̃ terms cancel (P1: Ḋ = C + Cᵀ):
    V' = −γ q'ᵀK q' + ḣᵀD q' + hᵀCᵀ(q, q') q' − hᵀKp q̃ − hᵀK q'.
That identity is proven on the spec's loop here (it also checks Φθ = g: otherwise a residual is
left). The inequality part is γ > γ* (``gain_conditions._tomei_gamma``: V positive definite and
radially unbounded, V' ≤ −W(q̃, q'), W positive definite, with the sound d_m, d_M, k_c).

Conclusions. ``convergence`` (Tomei's result): V is non-increasing, so every solution is bounded
(θ̂ included), and on the autonomous loop LaSalle puts the ω-limit set in {q̃ = 0, q' = 0}: the
position error and the velocity tend to 0 from every initial state. ``GAS`` needs more, since θ̂
need not tend to θ: on the invariant set D q'' = Φ(q_d) θ̃ = 0, so when Φ(q_d) has full column
rank (decided exactly) the set-point (q_d, 0, θ) is the only invariant point and it is GAS.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from nlverify.model.system import Model
from nlverify.symbols.printer import format_expr
from nlverify.theory.euler_lagrange.bounds import Bound
from nlverify.theory.energy.templates import Step, Template, _Loop, _quad, forces, time_derivative
from nlverify.exact.decide import exact_rank
from nlverify.theory.energy.global_pid import GlobalProof, _identity, _norm_sq

__all__ = ["BOUND_NAMES", "tomei_template", "prove_tomei"]

BOUND_NAMES = ("d_m", "d_M", "k_c")


def tomei_template(model: Model) -> tuple[Template, sp.Matrix]:
    """Tomei's V and its claimed V' on the loop's symbols; also θ̃."""
    L = _Loop(model)
    el, k = L.el, L.gains
    D, C = sp.Matrix(el.D), sp.Matrix(el.C)
    K = k["kd"] + sp.Matrix(el.R)
    gamma = k["gamma"][0, 0]
    q_t, dq = L.q_tilde, L.dq
    h = 2 * q_t / (1 + 2 * _norm_sq(L))
    hdot = h.jacobian(el.q) * dq
    theta_err = L.xc - sp.Matrix(L.control.theta)
    kinetic = sp.Rational(1, 2) * _quad(dq, D)
    potential = sp.Rational(1, 2) * _quad(q_t, k["kp"])
    cross = (h.T * D * dq)[0, 0]
    estimate = sp.Rational(1, 2) * (theta_err.T * theta_err)[0, 0]
    target = (-gamma * _quad(dq, K) + (hdot.T * D * dq)[0, 0] + (h.T * C.T * dq)[0, 0]
              - (h.T * k["kp"] * q_t)[0, 0] - (h.T * K * dq)[0, 0])
    parts = {"gamma x kinetic energy": gamma * kinetic, "gamma x 1/2 q~'Kp q~": gamma * potential,
             "normalized cross term h'D q'": cross, "parameter error 1/2 |theta_hat - theta|^2": estimate}
    V = gamma * (kinetic + potential) + cross + estimate
    return Template("tomei", V, gamma * dq + h, potential, parts, target), theta_err


def prove_tomei(model: Model, bounds: Mapping[str, Bound], prop: str) -> GlobalProof:
    """Convergence (or GAS, ``prop``) of the adaptive PD loop from Tomei's V."""
    from nlverify.theory.gains.conditions import _gains, _tomei_gamma

    L = _Loop(model)
    steps: list[Step] = []
    if L.B.rows != L.B.cols or L.B.det() == 0:
        return GlobalProof(None, (Step("scope", None, "the derivation needs a square invertible actuation B"),))
    if L.el.ranges:
        # d_m, d_M, k_c over plant.ranges bound nothing outside them, and nothing keeps q inside:
        # D = 2 - q^2 with q in [-1, 1] passed "converges from every state" (D < 0 beyond sqrt 2)
        return GlobalProof(None, (Step("scope", None, "the plant declares coordinate ranges: bounds over the ranges are "
                                       "not bounds for all q, and the conclusion is global"),))
    control = L.control
    gamma = _tomei_gamma(model, control, L.el, _gains(model, control), bounds)
    steps.append(Step("gamma > gamma*", gamma.holds, gamma.detail))
    template, theta_err = tomei_template(model)
    tau, s = forces(model)
    steps.append(s)
    vdot, s = time_derivative(model, template, tau)
    steps.append(s)
    same = _identity(vdot - model.numeric(template.target), model.numeric(_norm_sq(L)))
    steps.append(Step("V' identity", same, "V' equals Tomei's form on this loop (the theta~ terms cancel, so "
                      "Phi theta = g holds here)" if same else
                      "could not prove V' equals Tomei's form on this loop (is g = Phi theta?)"))
    evidence: dict = {"V": format_expr(model.numeric(template.V)),
                      "parts": {k: format_expr(model.numeric(v)) for k, v in template.parts.items()},
                      "V_dot": format_expr(model.numeric(template.target)), **dict(gamma.evidence)}
    if prop == "GAS":
        Phi_d = sp.Matrix(model.numeric(sp.Matrix(control.regressor).xreplace(dict(zip(L.el.q, control.q_d)))))
        rank = exact_rank(Phi_d)
        full = rank == Phi_d.cols
        evidence["rank_Phi_q_d"] = rank
        steps.append(Step("Phi(q_d) full column rank", True if full else None,
                          f"rank Phi(q_d) = {rank} = number of parameters: on the invariant set Phi(q_d) theta~ = 0 "
                          "forces theta_hat = theta" if full else
                          f"rank Phi(q_d) = {rank} (of {Phi_d.cols}): theta_hat may converge to another point of "
                          "theta + ker Phi(q_d), so the set-point is not an isolated equilibrium; claim "
                          "property = \"convergence\""))
    holds = all(st.holds is True for st in steps)
    return GlobalProof(True if holds else None, tuple(steps), evidence)
