"""LAS on a region for Kelly's normalized PID (Eqs. (64)-(65)), whose loop is not C² at ỹ = 0.

The integrator is v' = −ε Ki ỹ/(1 + ‖ỹ‖). Write the loop in error coordinates e = X − X0 as
F = F_s + R, where F_s is the loop with the normalization replaced by ỹ (``build_controller(...,
linear=True)``, smooth) and R = ε Ki ỹ‖ỹ‖/(1 + ‖ỹ‖) sits in the integrator rows only, with

    ‖R(e)‖ ≤ k ‖ỹ‖²,   k ≥ ‖ε Ki‖ (spectral norm, a rational upper bound proven exactly).

For V = eᵀPe (P from the linearization of F_s, which is also F's derivative at 0) and w = (Pe)_v,
the integrator rows of Pe: −V' = −2eᵀP F_s − 2wᵀR ≥ −2eᵀP F_s − 2‖w‖ k ‖ỹ‖², and by
2ab ≤ a²/κ + κ b² with a = ‖w‖‖ỹ‖, b = ‖ỹ‖ (any κ > 0)

    −V' ≥ g(e) := −2eᵀP F_s(e) − k (κ ‖ỹ‖² + ‖w‖² ‖ỹ‖² / κ).

g is smooth, g(0) = 0, ∇g(0) = 0, and its Hessian at 0 is −(AᵀP + PA) − 2kκ Πᵀ BBᵀ Π (Π picks q̃),
positive definite for κ small. So the interval prover of ``interval.prover`` (Hessian > 0 near 0,
lower bounds elsewhere) applies to g: g > 0 on {V ≤ c} \\ {0} gives −V' > 0 there, and {V ≤ c}
(compact, invariant) is in the region of attraction. A float only proposes P and κ.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from nlverify.budget import Budget
from nlverify.exact.eigen import norm_bound
from nlverify.exact.rounding import as_sympy as rational, nearest
from nlverify.interval.boxes import Region
from nlverify.interval.prover import SublevelProver
from nlverify.model.closed_loop import close_loop
from nlverify.model.system import Model
from nlverify.model.el_control import build_controller
from nlverify.symbols.printer import format_expr
from nlverify.proof import Certificate, Decrease, Step
from nlverify.theory.regions.coordinates import jacobian_at_zero
from nlverify.theory.regions.quadratic_v import level_inside, quadratic_v
from nlverify.theory.regions.refused import Refused
from nlverify.theory.regions.results import RegionalProof
from nlverify.theory.regions.whitening import size_guard, whiten

__all__ = ["prove_normalized_pid"]


def prove_normalized_pid(model: Model, region: Region, budget: Budget) -> RegionalProof:
    """LAS on ``region`` through the smooth lower bound g of −V' (see above), within ``budget``
    (shared by the κ values tried)."""
    steps: list[Step] = []
    control, plant = model.controller.structure, model.plant
    el = plant.structure
    loop = model.closed_loop
    smooth = close_loop(plant, build_controller(plant, control, linear=True))
    num = model.numeric
    n_v = len(control.states)
    states = list(loop.states)
    e = tuple(sp.Symbol(f"{s.name}_err", real=True) for s in states)
    shift = {s: num(x0) + ei for s, x0, ei in zip(states, loop.equilibrium, e)}
    F = sp.Matrix([num(fi) for fi in loop.f]).xreplace(shift)
    Fs = sp.Matrix([num(fi) for fi in smooth.f]).xreplace(shift)
    # the two loops differ in the integrator rows only (checked exactly on the others)
    rows_q = len(states) - n_v
    if any(sp.simplify(F[i] - Fs[i]) != 0 for i in range(rows_q)):
        steps.append(Step("normalization confined to the integrator", None,
                          "the loop and its smooth part differ outside the integrator rows"))
        return RegionalProof(None, tuple(steps))
    # ... and there they differ by exactly R = eps Ki y~ |y~| / (1 + |y~|) (proven, not assumed)
    y = sp.Matrix(num(el.B)).T * sp.Matrix(e[:el.n])
    norm = sp.sqrt(sum((c**2 for c in y), sp.Integer(0)))
    R = sp.Matrix(num(control.gains["eps"][0, 0] * control.gains["ki"])) * y * norm / (1 + norm)
    if any(sp.simplify(F[rows_q + i] - Fs[rows_q + i] - R[i]) != 0 for i in range(n_v)):
        steps.append(Step("the normalization's remainder", None,
                          "could not prove that the loop minus its smooth part is eps Ki y~ |y~| / (1 + |y~|)"))
        return RegionalProof(None, tuple(steps))
    try:
        A = jacobian_at_zero(Fs, e)
        Q = quadratic_v(A, e)
        # k >= |eps Ki| (spectral norm), proven by k^2 I - (eps Ki)'(eps Ki) >= 0 (exact LDL')
        k = norm_bound(sp.Matrix(num(control.gains["eps"][0, 0] * control.gains["ki"])))
        if k is None:
            raise Refused("could not bound the norm of eps*Ki exactly")
    except Refused as exc:
        steps.append(Step("quadratic V of the linearization", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    steps.append(Step("V = e'Pe positive definite; linearization Hurwitz", True,
                      f"{Q.hurwitz}; {Q.pd}; the normalization's remainder |R| <= k |y~|^2 with k = {k} >= |eps Ki|"))
    c = level_inside(region, Q.P, Q.mu_min)
    try:
        wh = whiten(e, Fs, None, sp.Matrix(Q.P), A, ())
        size_guard(wh)
        u = sp.Matrix(wh.u)
        x = wh.T * u                                   # e in terms of u
        y = sp.Matrix(num(el.B)).T * x[:el.n, 0]       # y~ = B'(q - q_d)
        w = (sp.Matrix(Q.P) * x)[rows_q:, 0]
        y2 = sp.expand((y.T * y)[0])
        w2 = sp.expand((w.T * w)[0])
        # kappa trades the quadratic loss k kappa |y~|^2 (which must leave Hess g(0) > 0) against
        # the quartic k |w|^2 |y~|^2 / kappa; about the largest |w| on {V <= c} balances them. A float
        # hint, swept over a few values: any kappa > 0 is sound
        PvT = np.array((sp.Matrix(Q.P) * wh.T)[rows_q:, :].evalf(30), dtype=float)
        guess = max(float(np.linalg.norm(PvT, 2)) * math.sqrt(float(c)), 1e-12)
        tried = []
        for factor in (1, 0.25, 0.0625, 4):
            kappa = rational(nearest(guess * factor)) or sp.Rational(1, 10**9)
            g = -2 * (u.T * wh.P * wh.F0)[0] - k * (kappa * y2 + w2 * y2 / kappa)
            prover = SublevelProver(wh.u, wh.P, wh.V, g, budget)
            ok, why = prover.prove(c)
            tried.append(f"kappa = {float(kappa):.3g}: {why}")
            if ok or prover.exhausted:
                break
    except Refused as exc:
        steps.append(Step("interval proof set-up", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    if not ok:
        why = "; ".join(tried)
    names = [str(s) for s in e]
    evidence = {"P": [[str(v) for v in row] for row in Q.P.tolist()], "V": format_expr(Q.V), "level": str(c),
                "region": region.describe(names), "remainder_bound": f"|R| <= {k} |y~|^2",
                "kappa": str(kappa), "boxes": prover.boxes,
                "coordinates": "e = X - X0 over the loop's states (q, q', v), X0 = (q_d, 0, u*)"}
    steps.append(Step("sublevel set inside the region", True, f"{{V <= {c}}} ⊆ {region.describe(names)} (exact)"))
    steps.append(Step("-V' >= g > 0 on the sublevel set", True if ok else None, why))
    if not ok:
        return RegionalProof(None, tuple(steps), None, prover.boxes, evidence)
    radius = math.sqrt(float(c / Q.mu_max)) * (1 - 1e-9)
    evidence["ball_inside"] = f"{{V <= {c}}} contains the ball |e| <= {radius:.6g} (P <= {Q.mu_max} I)"
    # V over the loop's own states: e = X - X0
    V = sp.expand(Q.V.xreplace({ei: s - num(x0) for s, x0, ei in zip(states, loop.equilibrium, e)}))
    cert = Certificate(V, tuple(states), Decrease.SUBLEVEL, c,
                       "quadratic V of the linearization; -V' >= g > 0 (the normalization's remainder bounded) "
                       "by the interval box cover")
    return RegionalProof(True, tuple(steps), c, prover.boxes, evidence, (cert,))
