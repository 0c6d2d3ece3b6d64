"""Global asymptotic stability of the nonlinear PIDs — Kelly's normalized PID (Eqs. (64)-(65))
and Arimoto's saturated PID (Eqs. (66)-(67), Prop. 6) — by explicit Lyapunov functions with the
normalized / saturated cross term (issue 4, §4 and §5).

The loop (fully actuated, B = I, no friction; R a constant dissipation matrix, K = Kd + R):
    D q'' + C(q, q') q' + R q' + g(q) = u,   u = −Kp q̃ − Kd q' + v,   v' = −ε Ki h(q̃),
with h = q̃ / (1 + ‖q̃‖) (Kelly) or h = sat(q̃) componentwise and ε = 1 (Arimoto); u* = g(q_d).
The cross term δ hᵀ D q' leaves a free δ > 0 once the integrator is shifted to
ζ = v − t Ki q̃ − u* with t = ε/δ: then
    D q'' = −C q' − K q' − (g(q) − g(q_d)) − Kp' q̃ + ζ,   Kp' = Kp − t Ki,   ζ' = −ε Ki h − t Ki q',
and with U' = V(q) − V(q_d) − q̃ᵀg(q_d) + ½ q̃ᵀKp' q̃ the function
    V = ½ q'ᵀD q' + U' + δ hᵀD q' + (1/(2t)) ζᵀKi⁻¹ζ
has (P1: Ḋ = C + Cᵀ; the ζ terms cancel exactly — the reason for t = ε/δ)
    V' = −q'ᵀK q' + δ ḣᵀD q' + δ hᵀCᵀ(q, q') q' − δ hᵀK q' − δ hᵀ(g(q) − g(q_d) + Kp' q̃).
That identity is not assumed: it is proven on the spec's loop (a symbolic identity in which
‖q̃‖, sat(·) and sat' are free symbols).

Bounds, with d_m, d_M, k_c, k_g of Eqs. (48)-(51) (sound, ``theory.euler_lagrange.bounds``), a = ‖h‖, r = ‖q̃‖,
λ = λ_min(Kp'), λ_K = λ_min(sym K), ‖C(q, x)‖ ≤ k_c ‖x‖, ‖g(q) − g(q_d)‖ ≤ k_g r and
V(q) − V(q_d) − q̃ᵀg(q_d) ≥ −½ k_g r²:
- normalized: ‖∂h/∂q̃‖ = 1/(1 + r) ≤ 1, a ≤ min(1, r), hᵀKp'q̃ ≥ λ a r; so hᵀ(g − g_d + Kp'q̃) ≥ μ a²
  with μ = λ − k_g, and the Coriolis term is at most δ k_c ‖q'‖² (κ = 1);
- saturated (Kp, Ki diagonal, so Kp' is): ‖ḣ‖ ≤ ‖q'‖ (sat' ∈ {0, 1} almost everywhere), a ≤ min(√n, r),
  and Σ|sat(q̃_i)||q̃_i| ≥ a r/√n (proven in docs/euler-lagrange.md), so hᵀKp'q̃ ≥ λ a r/√n and
  μ = λ/√n − k_g; the Coriolis term is at most δ k_c √n ‖q'‖² (κ = √n).
Then
    V' ≤ −(λ_K − δ(d_M + κ k_c)) ‖q'‖² + δ ‖K‖ a ‖q'‖ − δ μ a²,
    V ≥ ½ d_m ‖q'‖² − δ d_M r ‖q'‖ + ½ (λ − k_g) r² + (1/(2t)) ζᵀKi⁻¹ζ,
so (A) μ > 0, (B) α = λ_K − δ(d_M + κ k_c) > 0, (C) 4 α μ > δ ‖K‖², (D) d_m (λ − k_g) > δ² d_M² make
V positive definite and radially unbounded with V' ≤ −W(q̃, q'), W positive definite. On
{W = 0} (q̃ = 0, q' = 0) the loop gives D q'' = ζ, so the largest invariant set is the set-point
and LaSalle gives GAS. (Kelly's V is C¹; Arimoto's is locally Lipschitz and V(x(t)) is absolutely
continuous with the derivative above almost everywhere, which is all the invariance argument needs.)

For a given ε the choice is t (δ = ε/t): each condition bounds δ from above by a function of λ(t),
which decreases in t, so ε* = sup_t t·δ_max(t) is the explicit admissible bound — on ε for
Kelly, on a scale σ of Ki (σ Ki with σ = 1 the given gain) for Arimoto. Every "holds" is exact
rational arithmetic (LDLᵀ for λ, rational bounds on √n, the scalar inequalities); floats only
choose t.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.exact.ldl import positive_definite
from nlverify.exact.rounding import above, as_sympy, below
from nlverify.model.system import Model
from nlverify.proof import Proof, Step
from nlverify.symbols.parse import sat
from nlverify.symbols.printer import format_expr
from nlverify.theory.energy.constants import bound_values, eigenvalue
from nlverify.theory.energy.derivative import (forces, identically_zero, identically_zero_with_free_atoms,
                                               time_derivative)
from nlverify.theory.energy.loop import Loop, global_certificate, quadratic_form, shifted, symmetric_part
from nlverify.theory.energy.templates import Template
from nlverify.theory.euler_lagrange.bounds import Bound

__all__ = ["BOUND_NAMES", "Constants", "Shape", "shape_of", "delta_max", "epsilon_star", "exact_conditions", "choose",
           "float_symmetric", "law_epsilon", "template", "out_of_scope", "constants_from", "prove_gas"]

BOUND_NAMES = ("d_m", "d_M", "k_c", "k_g")


@dataclass(frozen=True)
class Constants:
    """The plant and gain numbers the conditions (A)-(D) use (rationals for the exact check)."""

    d_m: sp.Rational
    d_M: sp.Rational
    k_c: sp.Rational
    k_g: sp.Rational
    lam_K: sp.Rational    # ≤ λ_min(sym(Kd + R))
    norm2_K: sp.Rational  # ≥ ‖Kd + R‖²

    def floats(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in ("d_m", "d_M", "k_c", "k_g", "lam_K", "norm2_K")}


@dataclass(frozen=True)
class Shape:
    """What the nonlinearity h changes in the conditions: μ = γ λ − k_g in the decrease and the
    factor κ on k_c (γ = κ = 1 for Kelly; γ ≤ 1/√n, κ ≥ √n, rational, for Arimoto's sat)."""

    kind: str
    gamma: sp.Rational
    kappa: sp.Rational

    @property
    def saturated(self) -> bool:
        return self.kind == "pid_saturated"


def shape_of(kind: str, n: int) -> Shape:
    """Kelly's h: γ = κ = 1; Arimoto's sat on n coordinates: γ ≤ 1/√n ≤ √n ≤ κ, rational."""
    if kind == "pid_normalized":
        return Shape(kind, sp.Integer(1), sp.Integer(1))
    root = math.sqrt(n)
    gamma, kappa = as_sympy(below(1 / root, 9)), as_sympy(above(root, 10))
    # the directed roundings of a float that is off by < 1e-15: checked exactly, as the proof needs
    assert gamma**2 * n <= 1 <= kappa**2 / n
    return Shape(kind, gamma, kappa)


# -- the scalar conditions ------------------------------------------------------------------------
def _lam(Kp: np.ndarray, Ki: np.ndarray, t: float) -> float:
    return float(np.linalg.eigvalsh(Kp - t * Ki).min())


def delta_max(lam: float, c: Mapping[str, float], shape: Shape) -> float:
    """The largest δ that (B), (C), (D) allow for λ = λ_min(Kp − t Ki) (0 when (A) fails)."""
    mu, mu_pos = float(shape.gamma) * lam - c["k_g"], lam - c["k_g"]
    if mu <= 0:
        return 0.0
    spread = c["d_M"] + float(shape.kappa) * c["k_c"]
    b = c["lam_K"] / spread
    cc = 4 * mu * c["lam_K"] / (c["norm2_K"] + 4 * mu * spread)
    d = math.sqrt(c["d_m"] * mu_pos) / c["d_M"]
    return min(b, cc, d)


def _t_range(Kp: np.ndarray, Ki: np.ndarray, c: Mapping[str, float], shape: Shape) -> tuple[float, float]:
    """(t_lo, t_hi) with μ(t_lo) > 0 ≥ μ(t_hi), t_hi/t_lo − 1 ~ 2⁻⁸⁰, for μ(t) = γ λ_min(Kp − t Ki) − k_g
    (concave, decreasing for Ki ≻ 0); (inf, inf) when no t_hi is found below 1e300.

    The bracket is searched by doubling and halving from t = 1, so it is relative to the scale of
    Ki: stopping the doubling at t = 1e12 (as this did) left the root of a loop written with Ki =
    1e-12, eps = 3.19e13 (the same law as Ki = 10, eps = 3.19) uncovered, and eps < eps* was
    "refuted" with an upper bound of eps* that was not one."""
    def mu(t: float) -> float:
        return float(shape.gamma) * _lam(Kp, Ki, t) - c["k_g"]

    lo = hi = 1.0
    if mu(1.0) > 0:
        while mu(hi) > 0:
            if hi > 1e300:
                return math.inf, math.inf
            lo, hi = hi, 2 * hi
    else:
        while not mu(lo) > 0:
            if lo < 1e-300:
                return 0.0, hi
            lo, hi = lo / 2, lo
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if mu(mid) > 0 else (lo, mid)
    return lo, hi


def epsilon_star(Kp: np.ndarray, Ki: np.ndarray, c: Mapping[str, float], shape: Shape,
                 cells: int = 400) -> tuple[float, float, float]:
    """(ε* estimate, the t attaining it, an upper bound on ε*) for the constants ``c``.

    t·δ_max(t) is maximized on a grid of (0, t_lo]; since δ_max decreases in t, on a cell
    [t_i, t_i+1] the product is at most t_i+1·δ_max(λ(t_i)), and on the last cell [t_lo, t_hi]
    at most t_hi·δ_max(λ(t_lo)); beyond t_hi, μ ≤ 0 and δ_max = 0. That bounds ε* from above."""
    if float(shape.gamma) * _lam(Kp, Ki, 0.0) - c["k_g"] <= 0:
        return 0.0, 0.0, 0.0
    t_lo, t_hi = _t_range(Kp, Ki, c, shape)
    if not math.isfinite(t_hi):
        return 0.0, 0.0, math.inf
    grid = np.linspace(0.0, t_lo, cells + 1)
    dm = [delta_max(_lam(Kp, Ki, t), c, shape) for t in grid]
    values = [t * d for t, d in zip(grid, dm)]
    best = int(np.argmax(values))
    upper = max(max(grid[i + 1] * dm[i] for i in range(cells)), t_hi * dm[-1])
    return float(values[best]), float(grid[best]), float(upper)


def exact_conditions(eps: sp.Rational, t: sp.Rational, lam: sp.Rational, Kp: sp.Matrix, Ki: sp.Matrix,
                 c: Constants, shape: Shape) -> tuple[bool, dict[str, bool]]:
    """Conditions (A)-(D) in exact rationals for δ = ε/t and a claimed λ ≤ λ_min(Kp − t Ki)."""
    delta = eps / t
    n = Kp.rows
    mu, mu_pos = shape.gamma * lam - c.k_g, lam - c.k_g
    alpha = c.lam_K - delta * (c.d_M + shape.kappa * c.k_c)
    checks = {
        # δ > 0 and t > 0 are part of the derivation (the ζ terms cancel for t = ε/δ; (B)-(D) hold
        # trivially for δ < 0, so a negative ε must not get here on the float scoring alone)
        "delta = eps/t > 0, t > 0": bool(delta > 0 and t > 0),
        "Kp - t Ki - lambda I > 0": positive_definite(Kp - t * Ki - lam * sp.eye(n)).holds is True,
        "(A) mu = gamma lambda - k_g > 0": mu > 0,
        "(B) alpha = lam_K - delta (d_M + kappa k_c) > 0": alpha > 0,
        "(C) 4 alpha mu > delta |K|^2": 4 * alpha * mu > delta * c.norm2_K,
        "(D) d_m (lambda - k_g) > delta^2 d_M^2": c.d_m * mu_pos > delta**2 * c.d_M**2,
    }
    return all(checks.values()), checks


def _proposal(x: float) -> sp.Rational:
    """The rational with 9 significant digits nearest x > 0 (relative: t ~ 1e-12 for Ki ~ 1e13 must
    not round to 0) — the closer of ``exact.rounding``'s ``below`` and ``above`` — and 0 for x <= 0.
    Only a proposal: the exact checks decide."""
    if not x > 0:
        return sp.Integer(0)
    lo, hi = below(x, 9), above(x, 9)
    return as_sympy(lo if Fraction(x) - lo <= hi - Fraction(x) else hi)


def choose(eps: sp.Rational, Kp: sp.Matrix, Ki: sp.Matrix, c: Constants, shape: Shape, cells: int = 400):
    """t (rational) with the largest relative slack δ_max(λ(t))/δ − 1 for δ = ε/t, λ proven by
    exact LDLᵀ just below the float λ_min; returns (t, λ, δ, checks) or None."""
    Kpf, Kif = float_symmetric(Kp), float_symmetric(Ki)
    cf = c.floats()
    if float(shape.gamma) * _lam(Kpf, Kif, 0.0) - cf["k_g"] <= 0:
        return None
    t_max, _ = _t_range(Kpf, Kif, cf, shape)
    if not 0 < t_max < math.inf:
        return None
    e = float(eps)
    scored = sorted(((delta_max(_lam(Kpf, Kif, t), cf, shape) / (e / t) - 1, t)
                     for t in np.linspace(t_max / cells, t_max, cells, endpoint=False)), reverse=True)
    for slack, t in scored[:5]:
        if slack <= 0:
            break
        tq = _proposal(t) or sp.Rational(1, 10**6)
        lam_f = _lam(Kpf, Kif, float(tq))
        for shrink in (1e-6, 1e-3, 1e-2):
            lam = _proposal(lam_f - shrink * abs(lam_f))
            ok, checks = exact_conditions(eps, tq, lam, Kp, Ki, c, shape)
            if ok:
                return tq, lam, eps / tq, checks
    return None


def float_symmetric(M: sp.Matrix) -> np.ndarray:
    """The symmetric part of M in floats (for the estimates that only choose t)."""
    A = np.array(sp.Matrix(M).evalf(), dtype=float)
    return (A + A.T) / 2


def law_epsilon(model: Model) -> sp.Rational:
    """ε of v' = −ε Ki h: the spec's eps for Kelly, 1 for Arimoto."""
    gains = model.controller.structure.gains
    return sp.Matrix(gains["eps"])[0, 0] if "eps" in gains else sp.Integer(1)


# -- the template and the identity ------------------------------------------------------------------
def template(model: Model, t: sp.Rational, delta: sp.Rational, shape: Shape) -> tuple[Template, sp.Expr]:
    """V and the claimed V' (module docstring) for t and δ, on the loop's own symbols."""
    L = Loop(model)
    el, k = L.el, L.gains
    D, C = sp.Matrix(el.D), sp.Matrix(el.C)
    K = k["kd"] + sp.Matrix(el.R)
    q_t, dq = L.q_tilde, L.dq
    if shape.saturated:
        h = q_t.applyfunc(sat)
    else:
        h = q_t / (1 + sp.sqrt(L.norm_sq))
    hdot = h.jacobian(el.q) * dq
    g, g_d = sp.Matrix(el.g), sp.Matrix(el.g).xreplace(dict(zip(el.q, L.control.q_d)))
    Kp_shaped = k["kp"] - t * k["ki"]
    U = shifted(el.V - (q_t.T * g_d)[0, 0], el.q, L.q_d) + sp.Rational(1, 2) * quadratic_form(q_t, Kp_shaped)
    zeta = L.xc - t * k["ki"] * q_t - L.u_star
    kinetic = sp.Rational(1, 2) * quadratic_form(dq, D)
    cross = delta * (h.T * D * dq)[0, 0]
    integral = quadratic_form(zeta, k["ki"].inv()) / (2 * t)
    target = (-quadratic_form(dq, K) + delta * (hdot.T * D * dq)[0, 0] + delta * (h.T * C.T * dq)[0, 0]
              - delta * (h.T * K * dq)[0, 0] - delta * (h.T * (g - g_d + Kp_shaped * q_t))[0, 0])
    parts = {"kinetic energy": kinetic, "shaped potential": U,
             ("saturated" if shape.saturated else "normalized") + " cross term": cross, "integrator energy": integral}
    return Template(shape.kind, kinetic + U + cross + integral, dq + delta * h, U, parts, target), zeta


def out_of_scope(model: Model) -> str | None:
    """Why the derivation does not cover this loop (None: it does)."""
    L = Loop(model)
    el, k = L.el, L.gains
    num = model.numeric
    if L.B != sp.eye(el.n):
        return "the derivation is for a fully actuated arm with actuation B = I"
    if any(sp.simplify(num(e)) != 0 for e in el.F):
        return "the derivation assumes no friction F(q'); this plant has some"
    if el.ranges:
        return "the plant declares coordinate ranges: bounds over the ranges are not bounds for all q"
    R = sp.Matrix(num(sp.Matrix(el.R)))
    if R.free_symbols or not all(e.is_Rational for e in R):
        return "the derivation needs a constant rational dissipation matrix R"
    for key in ("kp", "ki", "kd"):
        if not all(e.is_Rational for e in sp.Matrix(k[key])):
            return f"{key} is not rational: cannot decide exactly"
    for key in ("kp", "ki"):
        if k[key] != k[key].T:
            return f"the derivation needs a symmetric {key}"
        if L.control.kind == "pid_saturated" and not k[key].is_diagonal():
            return f"Arimoto's bound sat(q~)'Kp' q~ >= lambda |sat(q~)| |q~| / sqrt(n) needs a diagonal {key}"
    if positive_definite(k["ki"]).holds is not True:
        return "Ki must be symmetric positive definite"
    if not law_epsilon(model).is_Rational:
        return "eps is not rational: cannot decide exactly"
    return None


def constants_from(model: Model, bounds: Mapping[str, Bound], sampled: bool = False) -> Constants | str:
    """The sound constants (or, with ``sampled``, the best sampled ones, for refuting), or why not."""
    L = Loop(model)
    K = L.gains["kd"] + sp.Matrix(model.numeric(sp.Matrix(L.el.R)))
    vals = bound_values(bounds, BOUND_NAMES, sampled=sampled)
    if isinstance(vals, str):
        return vals
    # refuting needs the optimistic side: λ_K ≥ λ_min(sym K), ‖K‖² ≤ λ_max(KᵀK) (Rayleigh
    # quotients, exact), not the proven bounds, which lie on the other side
    lam_K = eigenvalue(symmetric_part(K), "lower", sound=not sampled)
    norm2 = eigenvalue(K.T * K, "upper", sound=not sampled)
    if lam_K is None or norm2 is None or not lam_K > 0:
        return "sym(Kd + R) must be positive definite"
    if not vals["d_m"] > 0:
        return "no positive d_m"
    return Constants(vals["d_m"], vals["d_M"], vals["k_c"], vals["k_g"], lam_K, norm2)


def prove_gas(model: Model, bounds: Mapping[str, Bound]) -> Proof:
    """GAS of the nonlinear PID loop: conditions (A)-(D) for a chosen t, and the V' identity."""
    steps: list[Step] = []
    why = out_of_scope(model)
    if why is not None:
        return Proof(None, (Step("scope", None, why),))
    c = constants_from(model, bounds)
    if isinstance(c, str):
        return Proof(None, (Step("constants", None, c),))
    L = Loop(model)
    k = L.gains
    shape = shape_of(L.control.kind, L.n)
    eps = law_epsilon(model)
    est, t_best, _ = epsilon_star(float_symmetric(k["kp"]), float_symmetric(k["ki"]), c.floats(), shape)
    what = "sigma (Ki scale)" if shape.saturated else "eps"
    evidence: dict = {"constants": c.floats(), "law_epsilon": float(eps), "epsilon_star_estimate": est,
                      "t_at_epsilon_star": t_best, "gamma": str(shape.gamma), "kappa": str(shape.kappa)}
    chosen = choose(eps, k["kp"], k["ki"], c, shape)
    if chosen is None:
        steps.append(Step("conditions (A)-(D)", None, f"no t makes (A)-(D) hold: {what} = {float(eps):g} must be "
                          f"below {est:.4g} for these gains and bounds"))
        return Proof(None, tuple(steps), evidence)
    t, lam, delta, checks = chosen
    steps.append(Step("conditions (A)-(D)", True, f"t = {t}, delta = eps/t = {delta}, lambda = {lam}: " +
                      "; ".join(checks) + " (exact rationals)"))
    tpl, zeta = template(model, t, delta, shape)
    tau, s = forces(model)
    steps.append(s)
    vdot, s = time_derivative(model, tpl, tau)
    steps.append(s)
    same = identically_zero_with_free_atoms(vdot - model.numeric(tpl.target), model.numeric(L.norm_sq))
    steps.append(Step("V' identity", same, "V' equals the claimed form on this loop (the zeta terms cancel)" if same
                      else "could not prove V' equals the claimed form on this loop"))
    # LaSalle: at q = q_d, q' = 0 the loop's forces are exactly zeta
    at_rest = {**dict(zip(L.el.q, L.control.q_d)), **{s_: 0 for s_ in L.el.dq}}
    rest = sp.Matrix(tau).xreplace(at_rest) - sp.Matrix(zeta).xreplace(at_rest)
    invariant = all(identically_zero(model.numeric(e)) for e in rest)
    steps.append(Step("LaSalle: D q'' = zeta at q~ = 0, q' = 0", invariant or None,
                      "so the largest invariant set in {W = 0} is zeta = 0, the set-point" if invariant
                      else "could not prove the forces at rest equal zeta"))
    holds = all(st.holds is True for st in steps)
    evidence.update({"t": str(t), "delta": str(delta), "lambda": str(lam), "V": format_expr(model.numeric(tpl.V)),
                     "parts": {k_: format_expr(model.numeric(v)) for k_, v in tpl.parts.items()},
                     "V_dot": format_expr(model.numeric(tpl.target))})
    certificates = global_certificate(model, tpl.V, "Lyapunov function with the normalized / saturated cross term")
    return Proof(True if holds else None, tuple(steps), evidence, certificates if holds else ())
