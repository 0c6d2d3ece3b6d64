"""The sufficient gain conditions of the article's propositions, with sound bounds and margins.

Per controller kind (``spec.el_controllers``):

- ``pd_gravity`` (Takegaki–Arimoto): Kp = Kpᵀ ≻ 0, Kd + Kdᵀ ≻ 0 ⇒ GAS (energy shaping + damping).
- ``computed_torque`` (Eq. (34)): the loop is q̃'' = −Kp q̃ − Kd q̃' (proven symbolically) and
  [[0, I], [−Kp, −Kd]] is Hurwitz (exact Routh–Hurwitz) ⇒ GES.
- ``pid`` (Prop. 5), ``pid_saturated`` (Prop. 6), ``pid_normalized`` (Kelly): Kp > k_g I and
  "K_I sufficiently small". The explicit bound computed for the latter is the gain at which the
  linearization loses stability along the ray σ K_I: stability is decided exactly (ball
  arithmetic Routh–Hurwitz) at σ = 1 — which proves local exponential stability, the
  conclusion of Prop. 5 — and the boundary is bracketed by bisection between a proven-stable
  and a proven-unstable σ. For ``pid_normalized`` also ε < ε*, the explicit form of Kelly's
  "ε > 0 small", and for ``pid_saturated`` Ki < σ* Ki, from their Lyapunov functions
  (``theory.energy.global_pid``), which give GAS.
- ``pi2d`` (Prop. 7): B > 4 d_M I / d_m (Eq. (72), ERRATA 7), Kp > (4 k_g + 1) I (Eq. (73)), all
  gains diagonal positive definite; plus the local bound along σ K_I as above (the proposition
  is semiglobal: "there exist gains").
- ``dirty_derivative`` (Prop. 4): A, B, Kd diagonal ≻ 0 (F_c dissipates: α > 0), dissipation
  propagation, and energy shaping: ∂²V/∂q² + B Kp Bᵀ ≻ 0 for all q (a strongly convex shaped
  potential has the unique, proper minimum the proposition asks for); Kp > k_g I is the
  fully actuated form of the same.
- ``pd_observer`` (Prop. 8): all gains ≻ 0 and "gains sufficiently large": the explicit bound is
  the observer scale σ ((σ² Lp, σ Ld), the high-gain scaling) below which the linearization is
  no longer Hurwitz, bracketed as above.
- ``pd_adaptive`` (Tomei, Eqs. (60)-(61)): Kp, Kd ≻ 0, γ > 0, Φ(q) θ = g(q) (symbolic), and
  γ "suitably defined" made explicit: γ > γ* from Tomei's Lyapunov function (derived in
  ``_tomei_gamma``), with γ* computed from the sound d_m, d_M, k_c.

Every comparison with a bound is one-sided and sound: a condition holds when it holds for the
sound bound (k_g ≤ our upper bound, so Kp ≻ k_g_upper I proves Kp ≻ k_g I); it fails only when it
fails for a sampled value of the true quantity (which lies on the other side).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.exact.eigen import eigenvalue_bound as proven_eigenvalue_bound
from nlverify.exact.eigen import rayleigh_quotient
from nlverify.exact.ldl import positive_definite
from nlverify.model.closed_loop import close_loop
from nlverify.model.euler_lagrange import ELData
from nlverify.model.system import Model
from nlverify.model.el_control import ELControl, build_controller
from nlverify.symbols.printer import format_matrix
from nlverify.interval.hurwitz import ball_routh_hurwitz
from nlverify.theory.euler_lagrange.bounds import Bound, eigenvalue_bound
from nlverify.interval.hurwitz import routh_hurwitz

__all__ = ["Condition", "GainReport", "evaluate_gain_conditions", "exact_positive_definite", "stability_ray"]


@dataclass(frozen=True)
class Condition:
    """One condition: ``role`` is 'proposition' (as stated in the article), 'explicit' (a bound
    computed here where the article says "sufficiently small/large") or 'hypothesis'."""

    name: str
    holds: bool | None
    detail: str
    role: str = "proposition"
    margin: float | None = None
    evidence: Mapping = field(default_factory=dict)

    def as_evidence(self) -> dict:
        out = {"holds": self.holds, "role": self.role, "detail": self.detail, "margin": self.margin}
        out.update(self.evidence)
        return out


@dataclass(frozen=True)
class GainReport:
    proposition: str
    conclusion: str
    conditions: tuple[Condition, ...]


# -- exact matrix facts -------------------------------------------------------------------------
def exact_positive_definite(M: sp.MatrixBase) -> bool | None:
    """M = Mᵀ ≻ 0 (None when an entry is not rational, False when M is not symmetric): the
    kernel's ``exact.ldl.positive_definite(M).holds``."""
    return positive_definite(M).holds


def _is_diagonal(M: sp.MatrixBase) -> bool:
    M = sp.Matrix(M)
    return all(M[i, j] == 0 for i in range(M.rows) for j in range(M.cols) if i != j)


def _min_eig(M: sp.MatrixBase) -> float:
    A = np.array(sp.Matrix(M).evalf(), dtype=float)
    return float(np.linalg.eigvalsh((A + A.T) / 2).min())


def _pd_condition(name: str, M: sp.MatrixBase, diagonal: bool = False, symmetric_part: bool = False) -> Condition:
    M = sp.Matrix(M)
    if diagonal and not _is_diagonal(M):
        return Condition(name, False, f"{name}: the proposition asks for a diagonal matrix; got {format_matrix(M)}")
    target = (M + M.T) / 2 if symmetric_part else M
    pd = exact_positive_definite(target)
    what = "symmetric part " if symmetric_part else ""
    if not symmetric_part and M != M.T and all(e.is_Rational for e in M):
        # no eigenvalue margin: the symmetric part's would read as a positive margin of a failure
        return Condition(name, False, f"{name}: not symmetric ({format_matrix(M)}); the proposition asks for a "
                         "symmetric positive definite matrix")
    margin = _min_eig(target) if M.rows else None
    if pd is None:
        return Condition(name, None, f"{name}: entries are not rational; cannot decide exactly", margin=margin)
    if pd:
        return Condition(name, True, f"{name}: {what}positive definite (exact LDL')", margin=margin)
    return Condition(name, False, f"{name}: {what}not positive definite", margin=margin)


def _scaled_identity_gap(name: str, M: sp.MatrixBase, lower: float, sampled: float | None,
                         what: str) -> Condition:
    """Is M ≻ c I, where c lies in [sampled, lower]: decided exactly against both ends."""
    M = sp.Matrix(M)
    margin = _min_eig((M + M.T) / 2) - lower
    ev = {"threshold_bound": lower, "threshold_sampled": sampled}
    if exact_positive_definite(M - sp.Rational(lower) * sp.eye(M.rows)):
        return Condition(name, True, f"{name}: lambda_min = {margin + lower:.6g} > {what} <= {lower:.6g} "
                         f"(margin {margin:.4g})", margin=margin, evidence=ev)
    if sampled is not None and exact_positive_definite(M - sp.Rational(sampled) * sp.eye(M.rows)) is False:
        return Condition(name, False, f"{name}: lambda_min = {margin + lower:.6g} is not above {what} "
                         f"(the true value is at least {sampled:.6g}; margin {margin:.4g})", margin=margin, evidence=ev)
    return Condition(name, None, f"{name}: between the sampled value {sampled} and the sound bound {lower:.6g}: "
                     "the gains sit too close to the threshold to decide with these bounds", margin=margin, evidence=ev)


# -- linearization along a ray of gains ---------------------------------------------------------
def _linearization(model: Model, control: ELControl, gains: Mapping[str, sp.MatrixBase]) -> sp.Matrix:
    controller = build_controller(model.plant, control, gains, linear=True)
    loop = close_loop(model.plant, controller)
    return sp.Matrix(model.numeric(loop.at_equilibrium(loop.jacobian())))


def stability_ray(model: Model, control: ELControl, scale: Callable[[sp.Symbol], Mapping[str, sp.MatrixBase]],
                  direction: str) -> Condition:
    """Decide the linearization at σ = 1 and bracket where stability is lost along σ.

    ``scale(σ)`` gives the gains at σ; ``direction`` is 'small' (stability for σ below a bound,
    e.g. K_I) or 'large' (above a bound, e.g. observer gains).
    """
    from nlverify.model.linearization import kink_at

    which = "sigma * K_I" if direction == "small" else "observer gains (sigma^2 Lp, sigma Ld)"
    # on the loop that is linearized: pid_normalized's |y~| is replaced by its derivative there
    loop = close_loop(model.plant, build_controller(model.plant, control, control.gains, linear=True))
    kink = kink_at(loop.f, dict(zip(loop.states, loop.equilibrium)), model.numeric)
    if kink is not None:  # a Jacobian at a kink decides nothing (and a False here would fail the claim)
        return Condition(f"local stability along {which}", None, f"no linearization: {kink}", role="explicit")
    sigma = sp.Symbol("sigma_gain", positive=True)
    J = _linearization(model, control, scale(sigma))

    def stable(value: sp.Rational) -> bool | None:
        Jv = J.xreplace({sigma: value})
        verdict = ball_routh_hurwitz(Jv)
        if verdict is None:
            verdict = routh_hurwitz(Jv)[0]
        return verdict

    at_one = stable(sp.Integer(1))
    evidence: dict = {"linearization_at_sigma_1": format_matrix(J.xreplace({sigma: 1}).evalf(8))}
    bracket = _bracket(stable, direction, at_one)
    evidence.update(bracket)
    text = (f"along {which}: linearization Hurwitz at sigma = 1 is {at_one}; "
            f"stability is lost between sigma = {bracket.get('sigma_stable')} and {bracket.get('sigma_unstable')}")
    margin = None
    if bracket.get("sigma_unstable_float") is not None:
        # how far the given gains are from the boundary, as a factor on the scaled gains
        margin = (bracket["sigma_unstable_float"] - 1.0) if direction == "small" else (1.0 - bracket["sigma_unstable_float"])
    if at_one is True:
        return Condition(f"local stability along {which}", True,
                         "the linearization at the given gains is Hurwitz (decided exactly): the loop is locally "
                         "exponentially stable, which is the proposition's (local) conclusion; " + text,
                         role="explicit", margin=margin, evidence=evidence)
    if at_one is False:
        return Condition(f"local stability along {which}", False,
                         "the linearization at the given gains is not Hurwitz; " + text,
                         role="explicit", margin=margin, evidence=evidence)
    return Condition(f"local stability along {which}", None, "could not decide the linearization; " + text,
                     role="explicit", evidence=evidence)


def _bracket(stable: Callable, direction: str, at_one: bool | None, steps: int = 14) -> dict:
    """σ_stable (proven Hurwitz) and σ_unstable (proven not) adjacent up to bisection."""
    grow = 2 if direction == "small" else sp.Rational(1, 2)
    good, bad = None, None
    if at_one:
        good, probe = sp.Integer(1), sp.Integer(1)
        for _ in range(12):
            probe = probe * grow
            verdict = stable(probe)
            if verdict is False:
                bad = probe
                break
            if verdict is None:
                return {"sigma_stable": str(good), "sigma_unstable": None, "note": f"undecided at sigma = {probe}"}
            good = probe
        if bad is None:
            return {"sigma_stable": str(good), "sigma_unstable": None,
                    "note": f"still Hurwitz at sigma = {good}: no boundary found in this range"}
    elif at_one is False:
        bad, probe = sp.Integer(1), sp.Integer(1)
        for _ in range(12):
            probe = probe / grow
            verdict = stable(probe)
            if verdict is True:
                good = probe
                break
            bad = probe
        if good is None:
            return {"sigma_stable": None, "sigma_unstable": str(bad),
                    "note": "no Hurwitz gain found along the ray"}
    else:
        return {"sigma_stable": None, "sigma_unstable": None}
    for _ in range(steps):
        mid = (good + bad) / 2
        verdict = stable(mid)
        if verdict is None:
            break
        if verdict:
            good = mid
        else:
            bad = mid
    return {"sigma_stable": str(good), "sigma_unstable": str(bad),
            "sigma_stable_float": float(good), "sigma_unstable_float": float(bad)}


# -- energy shaping -----------------------------------------------------------------------------
def _shaping_condition(model: Model, control: ELControl, el: ELData) -> Condition:
    """∂²V/∂q² + B Kp Bᵀ ≻ 0 for all q: the shaped potential is strongly convex."""
    from nlverify.theory.euler_lagrange.bounds import gradient_jump_reason

    name = "shaped potential strongly convex: d2V/dq2 + B Kp B' > 0 for all q"
    jump = gradient_jump_reason(model.numeric(el.V))
    if jump is not None:
        return Condition(name, None, f"{name}: {jump}", role="hypothesis")
    Kp = sp.Matrix(model.numeric(control.gains["kp"]))
    H = model.numeric(sp.hessian(el.V, el.q)) + sp.Matrix(el.B) * ((Kp + Kp.T) / 2) * sp.Matrix(el.B).T
    H = sp.Matrix(model.numeric(H))
    b = eigenvalue_bound("shaped Hessian", H, el, "lower", 1e-3, 3000, "")
    if b.value is None:
        return Condition(name, None, f"{name}: {b.reason}", role="hypothesis")
    if b.value > 0:
        return Condition(name, True, f"{name}: lambda_min >= {b.value:.6g} (sound)", role="hypothesis",
                         margin=b.value)
    if b.best_sample is not None and b.best_sample < -1e-9:
        return Condition(name, False, f"{name}: fails, lambda_min about {b.best_sample:.6g} at some q",
                         role="hypothesis", margin=b.best_sample)
    return Condition(name, None, f"{name}: the sound bound {b.value:.6g} is not positive", role="hypothesis",
                     margin=b.value)


def _propagation_condition(model: Model, control: ELControl, el: ELData) -> Condition:
    """Prop. 4, condition 1 (dissipation propagation) — structural argument, checked symbolically."""
    name = "dissipation propagation (Prop. 4, 1)"
    if el.fully_actuated:
        return Condition(name, True, "theta = 0 with qc constant gives B_f y constant, so y and, with B square, "
                         "q are constant", role="hypothesis")
    B = sp.Matrix(el.B)
    selected = []
    for j in range(B.cols):
        col = list(B.col(j))
        nz = [i for i, c in enumerate(col) if c != 0]
        if len(nz) != 1 or col[nz[0]] != 1:
            return Condition(name, None, f"{name}: only checked for actuation by unit columns", role="hypothesis")
        selected.append(nz[0])
    rest = [i for i in range(el.n) if i not in selected]
    D = sp.Matrix(el.D)
    coupled = any(sp.simplify(D[i, j]) != 0 for i in selected for j in rest)
    Cy = (sp.Matrix(el.C) * sp.Matrix(el.dq)).extract(selected, [0]).xreplace({el.dq[i]: 0 for i in selected})
    if coupled or any(sp.simplify(e) != 0 for e in Cy):
        return Condition(name, None, f"{name}: inertia couples actuated and unactuated coordinates; "
                         "check by hand", role="hypothesis")
    # with y constant: g_y(q) = u constant; isolated level sets in z if dg_y/dz has a constant nonzero minor
    gy = sp.Matrix(model.numeric(sp.Matrix(el.g))).extract(selected, [0])
    Jz = gy.jacobian([el.q[i] for i in rest])
    k = len(rest)
    if Jz.rows < k:
        return Condition(name, None, f"{name}: fewer actuated than unactuated coordinates", role="hypothesis")
    from itertools import combinations

    for rows in combinations(range(Jz.rows), k):
        minor = sp.simplify(Jz.extract(list(rows), list(range(k))).det())
        if minor.is_number and minor != 0:
            return Condition(name, True, f"{name}: with y and u constant, dV/dy(z, y) = u has the constant "
                             f"nonzero Jacobian minor {minor} in the unactuated z, so z is constant too",
                             role="hypothesis")
    return Condition(name, None, f"{name}: could not show isolated solutions in the unactuated coordinates",
                     role="hypothesis")


# -- per controller kind ------------------------------------------------------------------------
def _gains(model: Model, control: ELControl) -> dict[str, sp.Matrix]:
    gains = {k: sp.Matrix(model.numeric(v)) for k, v in control.gains.items()}
    B = sp.Matrix(model.numeric(model.plant.structure.B))
    if "kp" in gains and B.rows == B.cols:
        gains["kp_effective"] = B * gains["kp"] * B.T
    return gains


def _below(sampled: float) -> float:
    """A sampled value (float-evaluated) moved safely towards the bound's side before it is
    used to refute a condition: float evaluation error is far below this margin."""
    return sampled - 1e-9 * max(1.0, abs(sampled))


def _kg_condition(k: Mapping, bounds: Mapping[str, Bound], factor=1, offset=0, label="Kp > k_g I",
                  hessian: sp.Matrix | None = None) -> Condition:
    kg = bounds["k_g"]
    what = "k_g" if factor == 1 else "4 k_g + 1"
    exact = _kg_exact(k["kp_effective"], hessian, factor, offset, label, what)
    if exact is not None:
        return exact
    if kg.value is None:
        return Condition(label, None, f"{label}: no sound k_g ({kg.reason})")
    lower = float(np.nextafter(factor * kg.value + offset, np.inf))
    sampled = None if kg.best_sample is None else _below(factor * kg.best_sample + offset)
    # the stiffness the plant feels is B Kp B' (the law acts on y = B'q, the torque is B u)
    return _scaled_identity_gap(label, k["kp_effective"], lower, sampled, what)


def _kg_exact(M: sp.Matrix, H: sp.Matrix | None, factor, offset, label: str, what: str) -> Condition | None:
    """M ≻ (factor·k_g + offset) I decided exactly when ∂²V/∂q² = H is a constant rational matrix
    (springs, no gravity) and M is diagonal: then the tightest k_g is ρ(H), and with
    r = (λ_min(M) − offset)/factor rational, ρ(H) < r ⇔ rI − H ≻ 0 and rI + H ≻ 0 (exact LDLᵀ).
    At the boundary (Kp = k_g I exactly) a bound and a sample can never decide; this can."""
    if H is None or not all(e.is_Rational for e in H) or not _is_diagonal(M) or not all(e.is_Rational for e in M):
        return None
    lam = min(M[i, i] for i in range(M.rows))
    r = (lam - offset) / factor
    n = H.rows
    holds = r > 0 and exact_positive_definite(r * sp.eye(n) - H) is True and exact_positive_definite(r * sp.eye(n) + H) is True
    margin = _min_eig(M) - (factor * float(max(abs(v) for v in np.linalg.eigvalsh(np.array(H.evalf(), dtype=float)))) + offset)
    ev = {"hessian_of_V": f"constant: k_g = spectral radius of {format_matrix(H)}", "decided": "exactly"}
    if holds:
        return Condition(label, True, f"{label}: lambda_min(Kp) = {float(lam):g} > {what} (exact: the potential's "
                         f"Hessian is constant, rI -+ H > 0 for r = {r})", margin=margin, evidence=ev)
    return Condition(label, False, f"{label}: lambda_min(Kp) = {float(lam):g} is not above {what} (exact: the "
                     f"potential's Hessian is constant and its spectral radius is at least {r})", margin=margin,
                     evidence=ev)


def _potential_hessian(model: Model, el: ELData) -> sp.Matrix | None:
    """∂²V/∂q², or None when it does not bound g (a sat in V: ``bounds.gradient_jump_reason``)."""
    from nlverify.theory.euler_lagrange.bounds import gradient_jump_reason

    if gradient_jump_reason(model.numeric(el.V)) is not None:
        return None
    return sp.Matrix(model.numeric(sp.hessian(el.V, el.q)))


def evaluate_gain_conditions(model: Model, bounds_for: Callable[[tuple[str, ...]], Mapping[str, Bound]]) -> GainReport:
    control: ELControl = model.controller.structure
    el: ELData = model.plant.structure
    k = _gains(model, control)
    kind = control.kind
    conds: list[Condition] = []
    if kind == "pd_gravity":
        conds += [_pd_condition("Kp = Kp' > 0", k["kp"]), _pd_condition("Kd + Kd' > 0", k["kd"], symmetric_part=True)]
        return GainReport("Takegaki-Arimoto PD + gravity compensation (energy shaping + damping injection)",
                          "globally asymptotically stable set-point", tuple(conds))
    if kind == "computed_torque":
        conds.append(_computed_torque_exactness(model, control, el))
        n = el.n
        A = sp.Matrix(sp.BlockMatrix([[sp.zeros(n), sp.eye(n)], [-k["kp"], -k["kd"]]]).as_explicit())
        ok, why = routh_hurwitz(A)
        conds.append(Condition("[[0, I], [-Kp, -Kd]] Hurwitz", ok, f"error dynamics q'' = -Kp q~ - Kd q': {why}",
                               margin=-max(np.linalg.eigvals(np.array(A.evalf(), dtype=float)).real)))
        return GainReport("computed torque, Eq. (34)", "globally exponentially stable (exact model)", tuple(conds))
    if kind in ("pid", "pid_saturated", "pid_normalized"):
        bounds = bounds_for(("k_g",))
        conds += [_pd_condition("Kd + Kd' > 0", k["kd"], symmetric_part=True), _pd_condition("Ki > 0", k["ki"])]
        if el.fully_actuated:
            conds.append(_kg_condition(k, bounds, hessian=_potential_hessian(model, el)))
        else:
            conds.append(_shaping_condition(model, control, el))
        if kind == "pid_normalized":
            conds.append(_pd_condition("eps > 0", k["eps"]))
        scope = None
        if kind != "pid":
            explicit = _nonlinear_pid_bound(model, bounds_for) if el.fully_actuated else None
            scope = "underactuated plant" if explicit is None else explicit.evidence.get("out_of_scope")
            if scope is None:
                conds.append(explicit)
        conds.append(stability_ray(model, control, lambda s: {**control.gains, "ki": control.gains["ki"] * s}, "small"))
        prop = {"pid": "Proposition 5 (PID, Eqs. (58)-(59))", "pid_saturated": "Proposition 6 (Arimoto, Eqs. (66)-(67); Prop. 6's conditions and Ki < sigma* Ki)",
                "pid_normalized": "Kelly's normalized PID, Eqs. (64)-(65) (Prop. 5's conditions and eps < eps*)"}[kind]
        concl = {"pid": "locally asymptotically stable",
                 "pid_saturated": "globally asymptotically stable (Ki < sigma* Ki: Arimoto's Lyapunov function)",
                 "pid_normalized": "globally asymptotically stable (eps < eps*: Kelly's Lyapunov function)"}[kind]
        if scope is not None:
            concl = (f"locally asymptotically stable; the explicit global bound ({'eps < eps*' if kind == 'pid_normalized' else 'Ki < sigma* Ki'}) "
                     f"does not cover this loop ({scope}), so the global claim of the cited proof is not checked")
        return GainReport(prop, concl, tuple(conds))
    if kind == "pi2d":
        bounds = bounds_for(("d_m", "d_M", "k_g"))
        for key in ("kp", "kd", "ki", "a", "b"):
            conds.append(_pd_condition(f"{key} diagonal > 0", k[key], diagonal=True))
        d_m, d_M = bounds["d_m"], bounds["d_M"]
        if d_m.value is None or d_M.value is None or not d_m.value > 0:
            conds.append(Condition("B > 4 d_M I / d_m (Eq. (72))", None, "no sound d_m > 0 and d_M"))
        else:
            ratio = 4 * d_M.value / d_m.value
            ratio = float(np.nextafter(ratio, np.inf))
            sampled = _below(4 * d_M.best_sample / d_m.best_sample)
            conds.append(_scaled_identity_gap("B > 4 d_M I / d_m (Eq. (72))", k["b"], ratio, sampled, "4 d_M / d_m"))
        if el.fully_actuated:
            conds.append(_kg_condition(k, bounds, factor=4, offset=1, label="Kp > (4 k_g + 1) I (Eq. (73))",
                                       hessian=_potential_hessian(model, el)))
        else:
            conds.append(_shaping_condition(model, control, el))
        conds.append(stability_ray(model, control, lambda s: {**control.gains, "ki": control.gains["ki"] * s}, "small"))
        return GainReport("Proposition 7 (PI2D, Eqs. (68)-(73))",
                          "semiglobally asymptotically stable (for gains large enough for the initial conditions)",
                          tuple(conds))
    if kind == "dirty_derivative":
        for key in ("kd", "a", "b"):
            conds.append(_pd_condition(f"{key} diagonal > 0", k[key], diagonal=True))
        conds.append(_propagation_condition(model, control, el))
        if not control.gravity_compensation:
            # "not zero" must be proven (a certified magnitude), never read off simplify(): a false
            # here fails the claim, and expect = false would turn that into a pass
            from nlverify.exact.decide import decide_zero

            zeros = [decide_zero(model.numeric(e)) for e in control.u_star]
            if any(z is False for z in zeros):
                conds.append(Condition("energy shaping at q_d", False, "without gravity compensation the shaped "
                                       "potential's minimum is not at q_d", role="hypothesis"))
            elif any(z is None for z in zeros):
                conds.append(Condition("energy shaping at q_d", None, "could not decide whether g(q_d) vanishes "
                                       "(without gravity compensation it must)", role="hypothesis"))
        conds.append(_shaping_condition(model, control, el))
        if el.fully_actuated:
            c = _kg_condition(k, bounds_for(("k_g",)), hessian=_potential_hessian(model, el))
            conds.append(Condition(c.name + " (implies the shaping condition)", c.holds, c.detail, role="hypothesis",
                                   margin=c.margin, evidence=c.evidence))
        return GainReport("Proposition 4 (EL controller: dirty-derivative filter, Eqs. (54)-(57))",
                          "global output-feedback stabilization of q_d", tuple(conds))
    if kind == "pd_observer":
        for key in ("kp", "kd", "lp", "ld"):
            conds.append(_pd_condition(f"{key} > 0", k[key]))
        ray = stability_ray(model, control, lambda s: {**control.gains, "lp": control.gains["lp"] * s**2,
                                                       "ld": control.gains["ld"] * s}, "large")
        data = {"friction_bound_kf1_kf2": None if el.friction_bound is None else [str(v) for v in el.friction_bound],
                "disturbance_bound_kt": None if el.disturbance_bound is None else str(el.disturbance_bound),
                "ultimate_bound": "not computed: the UUB radius of Prop. 8 depends on k_f1, k_f2, k_t and the "
                                  "initial-condition set; this check covers the local (Hurwitz) part"}
        conds.append(Condition(ray.name, ray.holds, ray.detail, ray.role, ray.margin, {**ray.evidence, **data}))
        return GainReport("Proposition 8 (PD with observer, Eqs. (75)-(77))",
                          "uniformly ultimately bounded (semiglobal); locally exponentially stable where the "
                          "linearization is Hurwitz", tuple(conds))
    if kind == "pd_adaptive":
        conds += [_pd_condition("Kp > 0", k["kp"]), _pd_condition("Kd + Kd' > 0", k["kd"], symmetric_part=True),
                  _pd_condition("gamma > 0", k["gamma"])]
        Phi, theta = sp.Matrix(control.regressor), sp.Matrix(control.theta)
        residual = sp.simplify(model.numeric(Phi * theta - sp.Matrix(el.g)))
        conds.append(_regressor_condition(residual, el))
        conds.append(_tomei_gamma(model, control, el, k, bounds_for(("d_m", "d_M", "k_c"))))
        return GainReport("Tomei's adaptive PD, Eqs. (60)-(61)", "globally convergent position error", tuple(conds))
    raise ValueError(f"no gain conditions for controller kind {kind!r}")


def _regressor_condition(residual: sp.Matrix, el: ELData) -> Condition:
    """g(q) = Phi(q) theta: holds when the residual simplifies to 0; fails only at a rational
    witness q where a residual entry is proven non-zero. A residual sympy cannot simplify
    ((cos(pi/7) - cos(2 pi/7) + cos(3 pi/7) - 1/2) sin q, identically 0) was "fails", and
    gain_conditions with expect = false passed on conditions that hold."""
    from nlverify.exact.decide import decide_zero

    name = "g(q) = Phi(q) theta"
    if residual == sp.zeros(el.n, 1):
        return Condition(name, True, "the regressor reproduces the gravity vector (symbolic)", role="hypothesis")
    text = f"Phi theta - g = {format_matrix(residual)}"
    for k in range(1, 6):
        point = {q: sp.Rational(k * (i + 2), 7 * (i + 1)) for i, q in enumerate(el.q)}
        for entry in residual:
            if decide_zero(entry.xreplace(point)) is False:
                where = ", ".join(f"{q} = {v}" for q, v in point.items())
                return Condition(name, False, f"{text}, non-zero at {where} (exact)", role="hypothesis")
    return Condition(name, None, f"{text}: not simplified to 0, and no rational point shows it non-zero",
                     role="hypothesis")


def _tomei_gamma(model: Model, control: ELControl, el: ELData, k: Mapping, bounds: Mapping[str, Bound]) -> Condition:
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
    that large).
    """
    name = "gamma > gamma* (Tomei's Lyapunov function, explicit)"
    if any(sp.simplify(model.numeric(e)) != 0 for e in el.F):
        return Condition(name, None, f"{name}: the derivation assumes no friction F(q'); this plant has some",
                         role="explicit")
    Kp = sp.Matrix(k["kp"])
    K = sp.Matrix(k["kd"]) + sp.Matrix(model.numeric(el.R))
    gamma = k["gamma"][0, 0]
    if not all(e.is_Rational for e in list(Kp) + list(K)) or not gamma.is_Rational:
        return Condition(name, None, f"{name}: gains are not rational; cannot decide exactly", role="explicit")
    if Kp != Kp.T:
        return Condition(name, None, f"{name}: the derivation needs Kp = Kp'", role="explicit")
    missing = [b for b in ("d_m", "d_M", "k_c") if bounds[b].value is None]
    if missing:
        return Condition(name, None, f"{name}: no sound {', '.join(missing)}", role="explicit")
    Ks = (K + K.T) / 2
    # proven strict bounds (μ < λ_min, μ > λ_max), the kernel's contract for the proving side
    lam_p = proven_eigenvalue_bound(Kp, "lower", strict=True)
    lam_K = proven_eigenvalue_bound(Ks, "lower", strict=True)
    norm2 = proven_eigenvalue_bound(K.T * K, "upper", strict=True)  # ≥ ‖K‖²
    if lam_p is None or lam_K is None or norm2 is None or not (lam_p > 0 and lam_K > 0):
        return Condition(name, None, f"{name}: Kp and sym(Kd + R) must be positive definite", role="explicit")
    d_m, d_M, k_c = (sp.Rational(Fraction(bounds[b].value)) for b in ("d_m", "d_M", "k_c"))
    inv_sqrt2 = sp.Rational(70711, 100000)  # ≥ 1/√2: 0.70711² > 1/2
    need1 = (2 * d_M + k_c * inv_sqrt2 + norm2 / lam_p) / lam_K
    need2_sq = 4 * d_M**2 / (lam_p * d_m) if d_m > 0 else None
    star = max(float(need1), float(sp.sqrt(need2_sq)) if need2_sq is not None else math.inf)
    ev = {"gamma": float(gamma), "gamma_star_bound": star, "d_m": float(d_m), "d_M": float(d_M), "k_c": float(k_c)}
    if need2_sq is not None and gamma > need1 and gamma**2 > need2_sq:
        return Condition(name, True, f"{name}: gamma = {float(gamma):g} > gamma* <= {star:.6g} (decrease: "
                         f"{float(need1):.6g}; positivity: {math.sqrt(float(need2_sq)):.6g}); with Kp, Kd > 0 and "
                         "g = Phi theta the position error converges to 0 from every initial state",
                         role="explicit", margin=float(gamma) - star, evidence=ev)
    samples = [bounds[b].best_sample for b in ("d_m", "d_M", "k_c")]
    if None not in samples and samples[0] > 0:
        s_m, s_M, s_c = samples
        # the refuting side: lambda_p, lambda_K at least, |K|^2 at most the true values (exact Rayleigh
        # quotients; a float eigenvalue below the true one made the sampled gamma* too large)
        lp, lK = float(rayleigh_quotient(Kp, "lower")), float(rayleigh_quotient(Ks, "lower"))
        nK2 = float(rayleigh_quotient(K.T * K, "upper"))
        sampled = max((2 * s_M + s_c / math.sqrt(2) + nK2 / lp) / lK, 2 * s_M / math.sqrt(lp * s_m))
        ev["gamma_star_sampled"] = sampled
        if float(gamma) <= _below(sampled):
            return Condition(name, False, f"{name}: gamma = {float(gamma):g} is not above gamma*, which is at least "
                             f"{sampled:.6g} (sampled d_m, d_M, k_c); the sufficient condition fails — the design "
                             "may still converge", role="explicit", margin=float(gamma) - sampled, evidence=ev)
    return Condition(name, None, f"{name}: gamma = {float(gamma):g} lies between the sampled and the sound gamma* "
                     f"(<= {star:.6g}); tighten the bounds", role="explicit", margin=float(gamma) - star, evidence=ev)


def _nonlinear_pid_bound(model: Model, bounds_for: Callable) -> Condition:
    """eps < eps* (Kelly, Eqs. (64)-(65): "eps > 0 a small constant") or σ = 1 < σ* for Ki
    (Arimoto, Prop. 6: "K_I sufficiently small"), explicit from their Lyapunov functions
    (``theory.energy.global_pid`` has the derivation). Holds when conditions (A)-(D) are proven exactly
    with the sound bounds; fails when the gain is above an upper bound of the threshold computed
    with the best sampled d_m, d_M, k_c, k_g (the threshold only shrinks as the bounds loosen, so
    the true one is below it too)."""
    from nlverify.theory.energy import global_pid as G

    control = model.controller.structure
    saturated = control.kind == "pid_saturated"
    name = ("Ki < sigma* Ki (Arimoto's Lyapunov function, explicit)" if saturated
            else "eps < eps* (Kelly's Lyapunov function, explicit)")
    what = "sigma" if saturated else "eps"
    why = G._applicable(model)
    if why is not None:
        return Condition(name, None, f"{name}: {why}", role="explicit", evidence={"out_of_scope": why})
    bounds = bounds_for(G.BOUND_NAMES)
    sound = G.constants_from(model, bounds)
    if isinstance(sound, str):
        return Condition(name, None, f"{name}: {sound}", role="explicit")
    k = _gains(model, control)
    shape = G.shape_of(control.kind, sp.Matrix(k["kp"]).rows)
    eps = G.law_epsilon(model)
    Kp, Ki = G._np(k["kp"]), G._np(k["ki"])
    star, t_star, _ = G.epsilon_star(Kp, Ki, sound.floats(), shape)
    ev = {"parameter": what, "value": float(eps), "star_bound": star, "t_at_star": t_star,
          **{f"{n}_sound": v for n, v in sound.floats().items()}}
    chosen = G.choose(eps, k["kp"], k["ki"], sound, shape)
    if chosen is not None:
        t, lam, delta, _ = chosen
        ev.update({"t": str(t), "delta": str(delta), "lambda": str(lam)})
        return Condition(name, True, f"{name}: {what} = {float(eps):g} < {what}* ~ {star:.4g} (t = {float(t):.4g}, "
                         f"delta = {float(delta):.4g}; exact with the sound bounds): the set-point is globally "
                         "asymptotically stable", role="explicit", margin=star - float(eps), evidence=ev)
    sampled = G.constants_from(model, bounds, sampled=True)
    if not isinstance(sampled, str):
        _, _, upper = G.epsilon_star(Kp, Ki, sampled.floats(), shape)
        ev["star_upper_sampled"] = upper
        if float(eps) > upper * (1 + 1e-6) + 1e-12:
            return Condition(name, False, f"{name}: {what} = {float(eps):g} is above {what}*, which is at most "
                             f"{upper:.4g} (with the sampled d_m, d_M, k_c, k_g); the sufficient condition fails — "
                             "the design may still be stable", role="explicit", margin=upper - float(eps), evidence=ev)
    return Condition(name, None, f"{name}: {what} = {float(eps):g} lies between the sound {what}* (~ {star:.4g}) "
                     "and its sampled upper bound; tighten the bounds", role="explicit", margin=star - float(eps),
                     evidence=ev)


def _computed_torque_exactness(model: Model, control: ELControl, el: ELData) -> Condition:
    """The computed-torque loop is exactly q'' = −Kp q̃ − Kd q' (Eq. (34) cancels D, C, g, R, F)."""
    loop = model.closed_loop
    n = el.n
    accel = sp.Matrix(loop.f)[n:2 * n, :]
    target = -sp.Matrix(control.gains["kp"]) * (sp.Matrix(el.q) - sp.Matrix(control.q_d)) \
        - sp.Matrix(control.gains["kd"]) * sp.Matrix(el.dq)
    residual = (accel - target).applyfunc(lambda e: sp.simplify(sp.together(e)))
    ok = residual == sp.zeros(n, 1)
    return Condition("feedback linearization is exact", ok if ok else None,
                     "the closed loop reduces to q'' = -Kp (q - q_d) - Kd q' (symbolic)" if ok
                     else "could not reduce the closed loop to the linear error dynamics", role="hypothesis")
