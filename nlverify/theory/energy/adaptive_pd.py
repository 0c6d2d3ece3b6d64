"""Tomei's adaptive PD (Eqs. (60)-(61)): his Lyapunov function as a certificate (issue 4, §5).

The loop (B u = −Kp q̃ − Kd q' + Φ(q) θ̂, Φ(q) θ = g(q), θ̃ = θ̂ − θ, K = Kd + R, no friction):
    D q'' = −Kp q̃ − K q' − C(q, q') q' + Φ(q) θ̃,   θ̂' = −Φ(q)ᵀ(γ q' + h),   h = 2q̃ / (1 + 2‖q̃‖²).
With V = γ(½ q'ᵀD q' + ½ q̃ᵀKp q̃) + hᵀD q' + ½‖θ̃‖² the θ̃ terms cancel (P1: Ḋ = C + Cᵀ):
    V' = −γ q'ᵀK q' + ḣᵀD q' + hᵀCᵀ(q, q') q' − hᵀKp q̃ − hᵀK q'.
That identity is proven on the spec's loop here (it also checks Φθ = g: otherwise a residual is
left). The inequality part is γ > γ* (``gamma_star``: V positive definite and radially
unbounded, V' ≤ −W(q̃, q'), W positive definite, with the sound d_m, d_M, k_c); the gain
conditions report the same decision as Tomei's "γ suitably defined" made explicit.

Conclusions. ``convergence`` (Tomei's result): V is non-increasing, so every solution is bounded
(θ̂ included), and on the autonomous loop LaSalle puts the ω-limit set in {q̃ = 0, q' = 0}: the
position error and the velocity tend to 0 from every initial state. ``GAS`` needs more, since θ̂
need not tend to θ: on the invariant set D q'' = Φ(q_d) θ̃ = 0, so when Φ(q_d) has full column
rank (decided exactly) the set-point (q_d, 0, θ) is the only invariant point and it is GAS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import sympy as sp

from nlverify.exact.decide import exact_rank
from nlverify.model.system import Model
from nlverify.proof import Proof, Step
from nlverify.symbols.printer import format_expr
from nlverify.theory.energy.constants import bound_values, eigenvalue, toward_bound
from nlverify.theory.energy.derivative import forces, identically_zero_with_free_atoms, time_derivative
from nlverify.theory.energy.loop import Loop, global_certificate, numeric_gains, quadratic_form
from nlverify.theory.energy.templates import Template
from nlverify.theory.euler_lagrange.bounds import Bound

__all__ = ["BOUND_NAMES", "GAMMA_CONDITION", "GammaStar", "gamma_star", "tomei_template", "prove_tomei"]

BOUND_NAMES = ("d_m", "d_M", "k_c")
GAMMA_CONDITION = "gamma > gamma* (Tomei's Lyapunov function, explicit)"


@dataclass(frozen=True)
class GammaStar:
    """γ > γ* decided: holds (None: undecided), the detail, γ − γ* and the numbers it rests on."""

    holds: bool | None
    detail: str
    margin: float | None = None
    evidence: Mapping = field(default_factory=dict)


def gamma_star(model: Model, gains: Mapping[str, sp.Matrix], bounds: Mapping[str, Bound]) -> GammaStar:
    """γ > γ*, the explicit form of Tomei's "γ suitably defined" (Eqs. (60)-(61)).

    Derivation (regulation, B u = −Kp q̃ − Kd q' + Φθ̂, Φθ = g, θ̃ = θ̂ − θ, K = Kd + R, Kp = Kpᵀ):
    with h(q̃) = 2q̃ / (1 + 2‖q̃‖²) take V = γ(½q'ᵀDq' + ½q̃ᵀKp q̃) + hᵀD q' + ½‖θ̃‖². Using
    D q'' = −Kp q̃ − K q' − C q' + Φθ̃ and P1 (Ḋ = C + Cᵀ), the θ̃ terms cancel against θ̂' and
        V' = −γ q'ᵀKq' + ḣᵀD q' + hᵀCᵀ(q, q')q' − hᵀKp q̃ − hᵀK q'.
    With r = ‖q̃‖, ρ = r²/(1 + 2r²): ‖h‖ ≤ 1/√2, ‖h‖ ≤ 2√ρ, ‖∂h/∂q̃‖ ≤ 2, hᵀKp q̃ ≥ 2λ_p ρ,
    ‖C(q, q')‖ ≤ k_c ‖q'‖ (Eq. (50)), and Young on the hᵀKq' term:
        V' ≤ −(γ λ_K − 2 d_M − k_c/√2 − ‖K‖²/λ_p) ‖q'‖² − λ_p ρ,
    V ≥ (γ/2)(d_m ‖q'‖² + λ_p r²) − 2 d_M r ‖q'‖ + ½‖θ̃‖².
    So (1) γ λ_K > 2 d_M + k_c/√2 + ‖K‖²/λ_p and (2) γ² λ_p d_m > 4 d_M² make V positive
    definite and radially unbounded with V' ≤ −W(q̃, q'), W positive definite: by
    LaSalle–Yoshizawa q̃ → 0 and q' → 0 from every initial state (θ̂ stays bounded).
    λ_K = λ_min(sym K), λ_p = λ_min(Kp), ‖K‖ the spectral norm. Decided exactly against
    rational bounds (holds) and against the sampled d_m, d_M, k_c (fails: the true γ* is at least
    that large). ``gains`` are the numeric gains (``loop.numeric_gains``).
    """
    name = GAMMA_CONDITION
    el = model.plant.structure
    if any(sp.simplify(model.numeric(e)) != 0 for e in el.F):
        return GammaStar(None, f"{name}: the derivation assumes no friction F(q'); this plant has some")
    Kp = sp.Matrix(gains["kp"])
    K = sp.Matrix(gains["kd"]) + sp.Matrix(model.numeric(el.R))
    gamma = gains["gamma"][0, 0]
    if not all(e.is_Rational for e in list(Kp) + list(K)) or not gamma.is_Rational:
        return GammaStar(None, f"{name}: gains are not rational; cannot decide exactly")
    if Kp != Kp.T:
        return GammaStar(None, f"{name}: the derivation needs Kp = Kp'")
    sound = bound_values(bounds, BOUND_NAMES, sampled=False)
    if isinstance(sound, str):
        return GammaStar(None, f"{name}: {sound}")
    Ks = (K + K.T) / 2
    lam_p, lam_K = eigenvalue(Kp, "lower", sound=True), eigenvalue(Ks, "lower", sound=True)
    norm2 = eigenvalue(K.T * K, "upper", sound=True)  # ≥ ‖K‖²
    if lam_p is None or lam_K is None or norm2 is None or not (lam_p > 0 and lam_K > 0):
        return GammaStar(None, f"{name}: Kp and sym(Kd + R) must be positive definite")
    d_m, d_M, k_c = (sound[b] for b in BOUND_NAMES)
    inv_sqrt2 = sp.Rational(70711, 100000)  # ≥ 1/√2: 0.70711² > 1/2
    need1 = (2 * d_M + k_c * inv_sqrt2 + norm2 / lam_p) / lam_K
    need2_sq = 4 * d_M**2 / (lam_p * d_m) if d_m > 0 else None
    star = max(float(need1), float(sp.sqrt(need2_sq)) if need2_sq is not None else math.inf)
    ev = {"gamma": float(gamma), "gamma_star_bound": star, "d_m": float(d_m), "d_M": float(d_M), "k_c": float(k_c)}
    if need2_sq is not None and gamma > need1 and gamma**2 > need2_sq:
        return GammaStar(True, f"{name}: gamma = {float(gamma):g} > gamma* <= {star:.6g} (decrease: "
                         f"{float(need1):.6g}; positivity: {math.sqrt(float(need2_sq)):.6g}); with Kp, Kd > 0 and "
                         "g = Phi theta the position error converges to 0 from every initial state",
                         float(gamma) - star, ev)
    samples = [bounds[b].best_sample for b in BOUND_NAMES]
    if None not in samples and samples[0] > 0:
        s_m, s_M, s_c = samples
        # the refuting side: lambda_p, lambda_K at least, |K|^2 at most the true values (exact Rayleigh
        # quotients; a float eigenvalue below the true one made the sampled gamma* too large)
        lp, lK = float(eigenvalue(Kp, "lower", sound=False)), float(eigenvalue(Ks, "lower", sound=False))
        nK2 = float(eigenvalue(K.T * K, "upper", sound=False))
        sampled = max((2 * s_M + s_c / math.sqrt(2) + nK2 / lp) / lK, 2 * s_M / math.sqrt(lp * s_m))
        ev["gamma_star_sampled"] = sampled
        if float(gamma) <= toward_bound(sampled):
            return GammaStar(False, f"{name}: gamma = {float(gamma):g} is not above gamma*, which is at least "
                             f"{sampled:.6g} (sampled d_m, d_M, k_c); the sufficient condition fails — the design "
                             "may still converge", float(gamma) - sampled, ev)
    return GammaStar(None, f"{name}: gamma = {float(gamma):g} lies between the sampled and the sound gamma* "
                     f"(<= {star:.6g}); tighten the bounds", float(gamma) - star, ev)


def tomei_template(model: Model) -> tuple[Template, sp.Matrix]:
    """Tomei's V and its claimed V' on the loop's symbols; also θ̃."""
    L = Loop(model)
    el, k = L.el, L.gains
    D, C = sp.Matrix(el.D), sp.Matrix(el.C)
    K = k["kd"] + sp.Matrix(el.R)
    gamma = k["gamma"][0, 0]
    q_t, dq = L.q_tilde, L.dq
    h = 2 * q_t / (1 + 2 * L.norm_sq)
    hdot = h.jacobian(el.q) * dq
    theta_err = L.xc - sp.Matrix(L.control.theta)
    kinetic = sp.Rational(1, 2) * quadratic_form(dq, D)
    potential = sp.Rational(1, 2) * quadratic_form(q_t, k["kp"])
    cross = (h.T * D * dq)[0, 0]
    estimate = sp.Rational(1, 2) * (theta_err.T * theta_err)[0, 0]
    target = (-gamma * quadratic_form(dq, K) + (hdot.T * D * dq)[0, 0] + (h.T * C.T * dq)[0, 0]
              - (h.T * k["kp"] * q_t)[0, 0] - (h.T * K * dq)[0, 0])
    parts = {"gamma x kinetic energy": gamma * kinetic, "gamma x 1/2 q~'Kp q~": gamma * potential,
             "normalized cross term h'D q'": cross, "parameter error 1/2 |theta_hat - theta|^2": estimate}
    V = gamma * (kinetic + potential) + cross + estimate
    return Template("tomei", V, gamma * dq + h, potential, parts, target), theta_err


def prove_tomei(model: Model, bounds: Mapping[str, Bound], prop: str) -> Proof:
    """Convergence (or GAS, ``prop``) of the adaptive PD loop from Tomei's V."""
    L = Loop(model)
    steps: list[Step] = []
    if L.B.rows != L.B.cols or L.B.det() == 0:
        return Proof(None, (Step("scope", None, "the derivation needs a square invertible actuation B"),))
    if L.el.ranges:
        # d_m, d_M, k_c over plant.ranges bound nothing outside them, and nothing keeps q inside:
        # D = 2 - q^2 with q in [-1, 1] passed "converges from every state" (D < 0 beyond sqrt 2)
        return Proof(None, (Step("scope", None, "the plant declares coordinate ranges: bounds over the ranges are "
                                 "not bounds for all q, and the conclusion is global"),))
    control = L.control
    gamma = gamma_star(model, numeric_gains(model), bounds)
    steps.append(Step("gamma > gamma*", gamma.holds, gamma.detail))
    template, theta_err = tomei_template(model)
    tau, s = forces(model)
    steps.append(s)
    vdot, s = time_derivative(model, template, tau)
    steps.append(s)
    same = identically_zero_with_free_atoms(vdot - model.numeric(template.target), model.numeric(L.norm_sq))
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
    certificates = global_certificate(model, template.V, "Tomei's Lyapunov function") if holds else ()
    return Proof(True if holds else None, tuple(steps), evidence, certificates)
