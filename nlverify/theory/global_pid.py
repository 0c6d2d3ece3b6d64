"""Global asymptotic stability of Kelly's normalized PID (Eqs. (64)-(65)) by an explicit Lyapunov
function with the normalized cross term (issue 4, §4 and §5).

The loop (fully actuated, B = I, no friction; R a constant dissipation matrix, K = Kd + R):
    D q'' + C(q, q') q' + R q' + g(q) = u,   u = −Kp q̃ − Kd q' + v,   v' = −ε Ki h,
    h = q̃ / (1 + ‖q̃‖),   r = ‖q̃‖,   u* = g(q_d).
Kelly's cross term δ hᵀ D q' leaves a free δ > 0 once the integrator is shifted to
ζ = v − t Ki q̃ − u* with t = ε/δ: then
    D q'' = −C q' − K q' − (g(q) − g(q_d)) − Kp' q̃ + ζ,   Kp' = Kp − t Ki,   ζ' = −ε Ki h − t Ki q',
and with U' = V(q) − V(q_d) − q̃ᵀg(q_d) + ½ q̃ᵀKp' q̃ the function
    V = ½ q'ᵀD q' + U' + δ hᵀD q' + (1/(2t)) ζᵀKi⁻¹ζ
has (P1: Ḋ = C + Cᵀ; the ζ terms cancel exactly — the reason for t = ε/δ)
    V' = −q'ᵀK q' + δ ḣᵀD q' + δ hᵀCᵀ(q, q') q' − δ hᵀK q' − δ hᵀ(g(q) − g(q_d) + Kp' q̃).
That identity is not assumed: it is proven on the spec's loop (expanded symbolic difference).

Bounds, with d_m, d_M, k_c, k_g of Eqs. (48)-(51) (sound, ``theory.bounds``), a = ‖h‖ = r/(1 + r):
‖∂h/∂q̃‖ = 1/(1 + r) ≤ 1, a ≤ 1, a ≤ r, ‖C(q, x)‖ ≤ k_c ‖x‖, ‖g(q) − g(q_d)‖ ≤ k_g r and
V(q) − V(q_d) − q̃ᵀg(q_d) ≥ −½ k_g r². With μ = λ_min(Kp') − k_g, λ_K = λ_min(sym K):
    V' ≤ −(λ_K − δ(d_M + k_c)) ‖q'‖² + δ ‖K‖ a ‖q'‖ − δ μ a²,
    V ≥ ½ d_m ‖q'‖² − δ d_M r ‖q'‖ + ½ μ r² + (1/(2t)) ζᵀKi⁻¹ζ.
So (A) μ > 0, (B) α = λ_K − δ(d_M + k_c) > 0, (C) 4 α μ > δ ‖K‖², (D) d_m μ > δ² d_M² make V
positive definite and radially unbounded with V' ≤ −W(q̃, q'), W positive definite. On {W = 0}
(q̃ = 0, q' = 0) the loop gives D q'' = ζ, so the largest invariant set is the set-point and LaSalle
gives GAS (V is C¹: h is C¹, with ∂h = I at 0).

For a given ε the choice is t (δ = ε/t): each condition bounds δ from above by a function of μ(t),
which decreases in t, so ε* = sup_t t·δ_max(t) is the explicit admissible bound on ε. Every
"holds" is exact rational arithmetic (LDLᵀ for μ, the scalar inequalities); floats only choose t.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.model.system import Model
from nlverify.spec.printer import format_expr
from nlverify.theory.bounds import Bound
from nlverify.theory.energy import Step, Template, _Loop, _quad, _shift, _sym, _zero, forces, time_derivative
from nlverify.theory.gain_conditions import _rational_eig_bound, exact_positive_definite

__all__ = ["Constants", "GlobalProof", "constants_from", "epsilon_star", "normalized_template", "prove_normalized_gas"]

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
class GlobalProof:
    holds: bool | None
    steps: tuple[Step, ...]
    evidence: Mapping = field(default_factory=dict)


# -- the scalar conditions ------------------------------------------------------------------------
def _mu(Kp: np.ndarray, Ki: np.ndarray, t: float, k_g: float) -> float:
    return float(np.linalg.eigvalsh(Kp - t * Ki).min()) - k_g


def delta_max(mu: float, c: Mapping[str, float]) -> float:
    """The largest δ that (B), (C), (D) allow for this μ (0 when μ ≤ 0)."""
    if mu <= 0:
        return 0.0
    spread = c["d_M"] + c["k_c"]
    b = c["lam_K"] / spread
    cc = 4 * mu * c["lam_K"] / (c["norm2_K"] + 4 * mu * spread)
    d = math.sqrt(c["d_m"] * mu) / c["d_M"]
    return min(b, cc, d)


def _t_range(Kp: np.ndarray, Ki: np.ndarray, k_g: float) -> float:
    """t_max: μ(t) = λ_min(Kp − t Ki) − k_g reaches 0 there (concave, decreasing for Ki ≻ 0)."""
    lo, hi = 0.0, 1.0
    while _mu(Kp, Ki, hi, k_g) > 0 and hi < 1e12:
        lo, hi = hi, 2 * hi
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if _mu(Kp, Ki, mid, k_g) > 0 else (lo, mid)
    return lo


def epsilon_star(Kp: np.ndarray, Ki: np.ndarray, c: Mapping[str, float], cells: int = 400) -> tuple[float, float, float]:
    """(ε* estimate, the t attaining it, an upper bound on ε*) for the constants ``c``.

    t·δ_max(t) is maximized on a grid of (0, t_max); since δ_max decreases in t, on a cell
    [t_i, t_i+1] the product is at most t_i+1·δ_max(μ(t_i)), which bounds ε* from above."""
    if _mu(Kp, Ki, 0.0, c["k_g"]) <= 0:
        return 0.0, 0.0, 0.0
    t_max = _t_range(Kp, Ki, c["k_g"])
    grid = np.linspace(0.0, t_max, cells + 1)
    dm = [delta_max(_mu(Kp, Ki, t, c["k_g"]), c) for t in grid]
    values = [t * d for t, d in zip(grid, dm)]
    best = int(np.argmax(values))
    upper = max(grid[i + 1] * dm[i] for i in range(cells))
    return float(values[best]), float(grid[best]), float(upper)


def _check_exact(eps: sp.Rational, t: sp.Rational, mu: sp.Rational, Kp: sp.Matrix, Ki: sp.Matrix,
                 c: Constants) -> tuple[bool, dict[str, bool]]:
    """Conditions (A)-(D) in exact rationals for δ = ε/t and the claimed μ."""
    delta = eps / t
    n = Kp.rows
    alpha = c.lam_K - delta * (c.d_M + c.k_c)
    checks = {
        "(A) Kp - t Ki - (k_g + mu) I > 0": mu > 0 and exact_positive_definite(Kp - t * Ki - (c.k_g + mu) * sp.eye(n)) is True,
        "(B) alpha = lam_K - delta (d_M + k_c) > 0": alpha > 0,
        "(C) 4 alpha mu > delta |K|^2": 4 * alpha * mu > delta * c.norm2_K,
        "(D) d_m mu > delta^2 d_M^2": c.d_m * mu > delta**2 * c.d_M**2,
    }
    return all(checks.values()), checks


def _rational_below(x: float) -> sp.Rational:
    return sp.Rational(Fraction(x).limit_denominator(10**6)) if x > 0 else sp.Integer(0)


def choose(eps: sp.Rational, Kp: sp.Matrix, Ki: sp.Matrix, c: Constants, cells: int = 400):
    """t (rational) with the largest relative slack δ_max(μ(t))/δ − 1 for δ = ε/t, μ proven by
    exact LDLᵀ just below the float λ_min; returns (t, μ, δ, checks) or None."""
    Kpf, Kif = _np(Kp), _np(Ki)
    cf = c.floats()
    if _mu(Kpf, Kif, 0.0, cf["k_g"]) <= 0:
        return None
    t_max = _t_range(Kpf, Kif, cf["k_g"])
    e = float(eps)
    scored = []
    for t in np.linspace(t_max / cells, t_max, cells, endpoint=False):
        slack = delta_max(_mu(Kpf, Kif, t, cf["k_g"]), cf) / (e / t) - 1
        scored.append((slack, t))
    scored.sort(reverse=True)
    for slack, t in scored[:5]:
        if slack <= 0:
            break
        tq = _rational_below(t) or sp.Rational(1, 10**6)
        mu_f = _mu(Kpf, Kif, float(tq), cf["k_g"])
        for shrink in (1e-6, 1e-3, 1e-2):
            mu = _rational_below(mu_f * (1 - shrink))
            ok, checks = _check_exact(eps, tq, mu, Kp, Ki, c)
            if ok:
                return tq, mu, eps / tq, checks
    return None


def _np(M: sp.Matrix) -> np.ndarray:
    A = np.array(sp.Matrix(M).evalf(), dtype=float)
    return (A + A.T) / 2


# -- the template and the identity ------------------------------------------------------------------
def normalized_template(model: Model, t: sp.Rational, delta: sp.Rational) -> tuple[Template, sp.Expr]:
    """V and the claimed V' (module docstring) for t and δ, on the loop's own symbols."""
    L = _Loop(model)
    el, k = L.el, L.gains
    D, C = sp.Matrix(el.D), sp.Matrix(el.C)
    K = k["kd"] + sp.Matrix(el.R)
    q_t, dq = L.q_tilde, L.dq
    r = sp.sqrt(sum((c**2 for c in q_t), sp.Integer(0)))
    h = q_t / (1 + r)
    hdot = h.jacobian(el.q) * dq
    g, g_d = sp.Matrix(el.g), sp.Matrix(el.g).xreplace(dict(zip(el.q, L.control.q_d)))
    Kp_shaped = k["kp"] - t * k["ki"]
    U = _shift(el.V - (q_t.T * g_d)[0, 0], el.q, L.q_d) + sp.Rational(1, 2) * _quad(q_t, Kp_shaped)
    zeta = L.xc - t * k["ki"] * q_t - L.u_star
    kinetic = sp.Rational(1, 2) * _quad(dq, D)
    cross = delta * (h.T * D * dq)[0, 0]
    integral = _quad(zeta, k["ki"].inv()) / (2 * t)
    target = (-_quad(dq, K) + delta * (hdot.T * D * dq)[0, 0] + delta * (h.T * C.T * dq)[0, 0]
              - delta * (h.T * K * dq)[0, 0] - delta * (h.T * (g - g_d + Kp_shaped * q_t))[0, 0])
    parts = {"kinetic energy": kinetic, "shaped potential": U, "normalized cross term": cross,
             "integrator energy": integral}
    template = Template("normalized", kinetic + U + cross + integral, dq + delta * h, U, parts, target)
    return template, zeta


def _norm_sq(L: _Loop) -> sp.Expr:
    return sum((c**2 for c in L.q_tilde), sp.Integer(0))


def _identity(expr: sp.Expr, norm_sq: sp.Expr) -> bool | None:
    """expr == 0, with ‖q̃‖ = sqrt(norm_sq) replaced by a free symbol ρ first: an identity in a
    free ρ holds in particular at ρ = ‖q̃‖, and it is a rational-function identity that cancel
    decides (simplify on the radicals is slow and may miss it)."""
    rho = sp.Dummy("rho", positive=True)
    target = sp.expand(norm_sq)

    def is_root(x) -> bool:
        return x.is_Pow and x.exp.is_Rational and x.exp.q == 2 and sp.expand(x.base - target) == 0

    e = sp.expand(expr).replace(is_root, lambda x: rho ** int(2 * x.exp))
    if sp.cancel(sp.together(e)) == 0:
        return True
    return _zero(expr)


def _applicable(model: Model) -> str | None:
    """Why the derivation does not cover this loop (None: it does)."""
    L = _Loop(model)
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
        M = sp.Matrix(k[key])
        if not all(e.is_Rational for e in M):
            return f"{key} is not rational: cannot decide exactly"
    for key in ("kp", "ki"):
        if k[key] != k[key].T:
            return f"the derivation needs a symmetric {key}"
    if exact_positive_definite(k["ki"]) is not True:
        return "Ki must be symmetric positive definite"
    if not k["eps"][0, 0].is_Rational:
        return "eps is not rational: cannot decide exactly"
    return None


def constants_from(model: Model, bounds: Mapping[str, Bound], sampled: bool = False) -> Constants | str:
    """The sound constants (or, with ``sampled``, the best sampled ones, for refuting), or why not."""
    L = _Loop(model)
    K = L.gains["kd"] + sp.Matrix(model.numeric(sp.Matrix(L.el.R)))
    missing = [b for b in BOUND_NAMES if (bounds[b].best_sample if sampled else bounds[b].value) is None]
    if missing:
        return f"no {'sampled' if sampled else 'sound'} {', '.join(missing)}"
    lam_K = _rational_eig_bound(_sym(K), upper=False)
    norm2 = _rational_eig_bound(K.T * K, upper=True)
    if lam_K is None or norm2 is None or not lam_K > 0:
        return "sym(Kd + R) must be positive definite"
    vals = {b: sp.Rational(Fraction(bounds[b].best_sample if sampled else bounds[b].value)) for b in BOUND_NAMES}
    if not vals["d_m"] > 0:
        return "no positive d_m"
    return Constants(vals["d_m"], vals["d_M"], vals["k_c"], vals["k_g"], lam_K, norm2)


def prove_normalized_gas(model: Model, bounds: Mapping[str, Bound]) -> GlobalProof:
    """GAS of the normalized PID loop: conditions (A)-(D) for a chosen t, and the V' identity."""
    steps: list[Step] = []
    why = _applicable(model)
    if why is not None:
        return GlobalProof(None, (Step("scope", None, why),))
    c = constants_from(model, bounds)
    if isinstance(c, str):
        return GlobalProof(None, (Step("constants", None, c),))
    L = _Loop(model)
    k = L.gains
    eps = k["eps"][0, 0]
    est, t_best, _ = epsilon_star(_np(k["kp"]), _np(k["ki"]), c.floats())
    evidence: dict = {"constants": c.floats(), "epsilon": float(eps), "epsilon_star_estimate": est,
                      "t_at_epsilon_star": t_best}
    chosen = choose(eps, k["kp"], k["ki"], c)
    if chosen is None:
        steps.append(Step("conditions (A)-(D)", None, f"no t makes (A)-(D) hold for eps = {float(eps):g}: eps must be "
                          f"below eps* ~ {est:.4g} for these gains and bounds"))
        return GlobalProof(None, tuple(steps), evidence)
    t, mu, delta, checks = chosen
    steps.append(Step("conditions (A)-(D)", True, f"t = {t}, delta = eps/t = {delta}, mu = {mu}: " +
                      "; ".join(checks) + " (exact rationals)"))
    template, zeta = normalized_template(model, t, delta)
    tau, s = forces(model)
    steps.append(s)
    vdot, s = time_derivative(model, template, tau)
    steps.append(s)
    same = _identity(vdot - model.numeric(template.target), model.numeric(_norm_sq(L)))
    steps.append(Step("V' identity", same, "V' equals the claimed form on this loop (the zeta terms cancel)" if same
                      else "could not prove V' equals the claimed form on this loop"))
    # LaSalle: at q = q_d, q' = 0 the loop's forces are exactly zeta
    at_rest = {**dict(zip(L.el.q, L.control.q_d)), **{s_: 0 for s_ in L.el.dq}}
    rest = sp.Matrix(tau).xreplace(at_rest) - sp.Matrix(zeta).xreplace(at_rest)
    invariant = all(_zero(model.numeric(e)) for e in rest)
    steps.append(Step("LaSalle: D q'' = zeta at q~ = 0, q' = 0", invariant or None,
                      "so the largest invariant set in {W = 0} is zeta = 0, the set-point" if invariant
                      else "could not prove the forces at rest equal zeta"))
    holds = all(st.holds is True for st in steps)
    evidence.update({"t": str(t), "delta": str(delta), "mu": str(mu), "V": format_expr(model.numeric(template.V)),
                     "parts": {k_: format_expr(model.numeric(v)) for k_, v in template.parts.items()},
                     "V_dot": format_expr(model.numeric(template.target))})
    return GlobalProof(True if holds else None, tuple(steps), evidence)
