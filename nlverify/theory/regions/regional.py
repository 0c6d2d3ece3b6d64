"""LAS on a region for the pd_observer (Prop. 8) and pi2d (Prop. 7) loops, in the article's coordinates.

c is the largest level with {V ≤ c} ⊆ R (exact: c = λ_min-bound · r² for a ball,
min_i h_i² / (P⁻¹)_ii for a box, rounded down), and −V' > 0 on {V ≤ c} \\ {0} is proven first by
``quadratic_part.QuadraticPart`` (one positive-definiteness check, no subdivision), else by the box
cover of ``interval.prover.SublevelProver`` in whitened coordinates.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from flint import arb

from nlverify.budget import Budget
from nlverify.exact.rounding import as_fmpq
from nlverify.interval.balls import Unsupported
from nlverify.interval.boxes import Region
from nlverify.interval.outward import round_up
from nlverify.interval.prover import SublevelProver
from nlverify.model.system import Model
from nlverify.proof import Certificate, Decrease, Step
from nlverify.symbols.printer import format_expr
from nlverify.theory.regions.coordinates import Coordinates, article_coordinates, jacobian_at_zero, transformed_field
from nlverify.theory.regions.float_screen import FloatScreen
from nlverify.theory.regions.quadratic_part import QP_MARGINS, FieldHessians, QuadraticPart, quadratic_part_weights
from nlverify.theory.regions.quadratic_v import hurwitz_or_refuse, level_inside, quadratic_v, weights_text
from nlverify.theory.regions.refused import Refused
from nlverify.theory.regions.results import RegionalProof
from nlverify.theory.regions.whitening import field_size_guard, size_guard, whiten

__all__ = ["prove_regional"]


def _sublevel_step(region: Region, c: sp.Rational, names) -> Step:
    return Step("sublevel set inside the region", True,
                f"{{V <= {c}}} ⊆ {region.describe(names)} (exact: " +
                ("c = mu r^2, mu <= lambda_min(P) by exact LDL')" if region.kind == "ball"
                 else "c = min h_i^2 / (P^-1)_ii, the ellipsoid's box hull)"))


def _hull_text(c: sp.Rational, P: sp.Matrix, names) -> str:
    """The per-coordinate extent of {V <= c}: |x_i| <= √(c (P⁻¹)_ii) (rounded up)."""
    Pinv = sp.Matrix(P).inv()
    return ", ".join(f"|{nm}| <= {round_up(float(arb(as_fmpq(c * Pinv[i, i])).sqrt().upper())):.4g}"
                     for i, nm in enumerate(names))


def _certificate(coords: Coordinates, V: sp.Expr, c: sp.Rational, how: str) -> Certificate:
    """The proven V (over ξ) as a certificate over the loop's own states: V' < 0 on {V <= c} minus 0."""
    return Certificate(coords.in_states(V), coords.states, Decrease.SUBLEVEL, c,
                       f"quadratic V of the linearization in the article's coordinates; {how}")


def prove_regional(model: Model, region: Region, budget: Budget) -> RegionalProof:
    """LAS of a pd_observer / pi2d loop on ``region`` (in the article's coordinates ξ).

    First the quadratic-part bound (``QuadraticPart``: κV against a Lagrange remainder, one interval
    Hessian per field component, no subdivision), with weights chosen for it; when it does not
    reach the region's level, the box cover of ``interval.prover`` (interval Hessian of −V' near 0,
    lower bounds of −V' elsewhere) with weights chosen for that, within ``budget``.
    """
    steps: list[Step] = []
    el = model.plant.structure
    if any(sp.Matrix(el.F).has(f) for f in (sp.sign, sp.Abs, sp.Heaviside)):
        steps.append(Step("smooth closed loop", None, "the friction F(q') is not differentiable at q' = 0 (Coulomb "
                          "sign or |.|): the linearization, hence this quadratic V, does not apply; the UUB claim "
                          "(property = \"UUB\") takes such friction as a bounded input via friction_bound"))
        return RegionalProof(None, tuple(steps))
    try:
        coords = article_coordinates(model)
        F = transformed_field(model, coords)
        A = jacobian_at_zero(F, coords.xi)
        why = hurwitz_or_refuse(A)
    except Refused as exc:
        steps.append(Step("quadratic V of the linearization", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    Af = np.array(A.evalf(30), dtype=float)
    names = list(coords.names)
    steps.append(Step("set-point is an equilibrium; linearization Hurwitz", True,
                      f"F(X0) = 0 (exact); A = dF/dx(0): {why}"))
    tried: dict = {}
    # 1. the quadratic-part bound: cheap, and near 0 it is what the box cover struggles with
    try:
        field_size_guard(F)
        hessians = FieldHessians(coords.xi, F)
        H0 = hessians.at_zero()
        attempts, seen = [], []
        for margin in QP_MARGINS:
            weights, estimate = quadratic_part_weights(Af, H0, region, margin)
            if weights is None or estimate <= 1 or any(np.array_equal(weights, w) for w in seen):
                continue  # (estimate <= 1: a float hint that the bound cannot reach the level)
            seen.append(weights)
            Q = quadratic_v(A, coords.xi, weights, why)
            c = level_inside(region, Q.P, Q.mu_min)
            qp = QuadraticPart(hessians, sp.Matrix(Q.P), A).prove(c)
            attempts.append(f"W = diag{weights_text(weights)}: {qp.detail}")
            if qp.holds:
                steps.append(Step("V = x'Px positive definite", True, (
                    f"P rational (proposed by the float Lyapunov equation A'P + PA = -W, W = diag{weights_text(weights)} "
                    f"chosen for the quadratic-part bound on float estimates, rounded); {Q.pd}")))
                steps.append(_sublevel_step(region, c, names))
                steps.append(Step("-V' > 0 on the sublevel set", True, qp.detail))
                radius = math.sqrt(float(c / Q.mu_max)) * (1 - 1e-9)
                evidence = {"coordinates": coords.meaning, "P": [[str(v) for v in row] for row in Q.P.tolist()],
                            "V": format_expr(Q.V), "level": str(c), "region": region.describe(names),
                            "method": "quadratic part against a matrix bound of the Lagrange remainder (no box subdivision)",
                            "level_max_hint": f"{qp.level_max:.4g} (float estimate with this box's Hessians)",
                            "sublevel_hull": _hull_text(c, Q.P, names), "attempts": len(attempts),
                            "boxes": 0,
                            "ball_inside": f"{{V <= {c}}} contains the ball |x| <= {radius:.6g} (P <= {Q.mu_max} I)"}
                cert = _certificate(coords, Q.V, c, "-V' > 0 by the quadratic-part bound")
                return RegionalProof(True, tuple(steps), c, 0, evidence, (cert,))
        tried = {"quadratic_part": attempts or ["no weights with an estimated margin"]}
    except Refused as exc:
        tried = {"quadratic_part": [str(exc)]}
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    # 2. the box cover
    try:
        screen = FloatScreen(coords.xi, F, None, 0.0, 0.0, (), Af)
        weights, _ = screen.best_las(region)
        Q = quadratic_v(A, coords.xi, weights, why)
    except Refused as exc:
        steps.append(Step("quadratic V of the linearization", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    steps.append(Step("V = x'Px positive definite", True, f"P rational (proposed by the float Lyapunov equation "
                      f"A'P + PA = -W, W = diag{weights_text(weights)} chosen on float samples, rounded); {Q.pd}"))
    c = level_inside(region, Q.P, Q.mu_min)
    try:
        # the proof runs in whitened coordinates u (x = T u, T'PT ~ I): same V, same level c
        wh = whiten(coords.xi, F, None, sp.Matrix(Q.P), A, ())
        size_guard(wh)
        u = sp.Matrix(wh.u)
        minus_vdot = -2 * (u.T * (wh.P * wh.F0))[0]  # product form: compiled as is, no expansion
        prover = SublevelProver(wh.u, wh.P, wh.V, minus_vdot, budget)
    except Refused as exc:
        steps.append(Step("interval proof set-up", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    ok, why = prover.prove(c)
    evidence = {"coordinates": coords.meaning, "P": [[str(v) for v in row] for row in Q.P.tolist()],
                "V": format_expr(Q.V), "level": str(c), "region": region.describe(names),
                "method": "box cover (interval Hessian of -V' near 0, lower bounds of -V' elsewhere)",
                "whitening": "the interval proof runs in u with x = T u, T = " + str(wh.T.tolist()),
                "sublevel_hull": _hull_text(c, Q.P, names),
                "boxes": prover.boxes, **tried}
    steps.append(_sublevel_step(region, c, names))
    if not ok and tried.get("quadratic_part"):
        why = f"{why}; before it, the quadratic-part bound: {tried['quadratic_part'][-1]}"
    steps.append(Step("-V' > 0 on the sublevel set", True if ok else None, why))
    if not ok:
        return RegionalProof(None, tuple(steps), None, prover.boxes, evidence)
    radius = math.sqrt(float(c / Q.mu_max)) * (1 - 1e-9)
    evidence["ball_inside"] = f"{{V <= {c}}} contains the ball |x| <= {radius:.6g} (P <= {Q.mu_max} I)"
    cert = _certificate(coords, Q.V, c, "-V' > 0 by the interval box cover")
    return RegionalProof(True, tuple(steps), c, prover.boxes, evidence, (cert,))
