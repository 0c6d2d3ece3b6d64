"""UUB by ellipsoids about the rest point, in stages (``EllipsoidUUB`` for each one's bound).

P is chosen on floats for the smallest estimated η, then the bound is re-run with P rational. The
proven ultimate ellipsoid of one stage is invariant, so it is the initial set of the next; every
stage is a complete proof of its own, and the reported ultimate box is their intersection.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from flint import arb

from nlverify.exact.rounding import as_fmpq
from nlverify.interval.balls import Unsupported
from nlverify.interval.outward import round_down, round_up
from nlverify.proof import Certificate, Decrease, Step
from nlverify.symbols.printer import format_expr
from nlverify.theory.regions.ellipsoid import EllipsoidUUB
from nlverify.theory.regions.quadratic_v import (QuadraticV, float_lyapunov, quadratic_v, rational_quadratic_v,
                                                 weights_text)
from nlverify.theory.regions.refused import Refused
from nlverify.theory.regions.results import UUBProof
from nlverify.theory.regions.uub_system import UUBSystem

__all__ = ["MAX_UUB_STAGES", "prove_uub_ellipsoid"]


def _group_bounds(c1: sp.Rational, P: sp.Matrix, center, names) -> dict[str, float]:
    """Per group of coordinates (plant e, e' / observer or filter states): ‖x_g‖ ≤ ‖x*_g‖ +
    √(c1 λ_max((P⁻¹)_gg)) on the ellipsoid {(x − x*)ᵀP(x − x*) ≤ c1} (Gershgorin, exact rationals)."""
    Pinv = sp.Matrix(P).inv()
    k = len(names)
    half = k // 2
    out = {}
    for label, idx in (("plant (first half of x)", range(half)), ("controller (second half of x)", range(half, k))):
        idx = list(idx)
        top = max(sum(abs(Pinv[a, b]) for b in idx) for a in idx)
        c_norm = math.sqrt(sum(float(center[i]) ** 2 for i in idx))
        out[label + ": " + ", ".join(names[i] for i in idx)] = round_up(c_norm * (1 + 1e-12) + round_up(
            float(arb(as_fmpq(c1 * top)).sqrt().upper())))
    return out


MAX_UUB_STAGES = 4


def _stage_v(proposal: np.ndarray, A: sp.Matrix, xi) -> QuadraticV:
    """The rational V of a float proposal: a full P (Gramian) or weights for A'P + PA = -diag(w)."""
    if proposal.ndim == 2:
        return rational_quadratic_v(proposal, xi)
    return quadratic_v(A, xi, proposal, why="P proposed at the rest point")


def _proposal_text(proposal: np.ndarray) -> str:
    if proposal.ndim == 2:
        return "P from the invariant-ellipsoid Gramian of the linear part at x*"
    return f"P from A'P + PA = -W at x*, W = diag{weights_text(proposal)}"


def _certificates(sys_: UUBSystem, y: sp.Matrix, stages) -> tuple[Certificate, ...]:
    """Each stage's V = (x − x*)'P(x − x*) over the loop's own states, with {V <= c2} invariant.

    Only when the spec's own loop is one of the analysed family: with u* dropped (δ0 = −B u* ≠ 0)
    the proof is about the law without u*, whose inputs δ − δ0 are bounded around −B u*; the
    spec's loop (δ = 0) is not among them, so nothing is handed on."""
    if sys_.delta0 is not None and any(e != 0 for e in sys_.delta0):
        return ()
    return tuple(Certificate(sys_.coords.in_states((y.T * sp.Matrix(Q.P) * y)[0]), sys_.coords.states,
                             Decrease.INVARIANT, bd.c2_exact,
                             f"UUB, stage {k + 1} of {len(stages)}: ellipsoid about the rest point x*, matrix bounds; "
                             f"V' < 0 on {{{bd.c1_exact} <= V <= {bd.c2_exact}}} for every bounded input")
                 for k, (_, Q, bd) in enumerate(stages))


def prove_uub_ellipsoid(sys_: UUBSystem, r0: float) -> UUBProof:
    """UUB by ``EllipsoidUUB``: P chosen on floats for the smallest η, then the bound with P rational.

    Then in stages: the proven ultimate ellipsoid {V_k ≤ c1_k} is invariant, so it can serve as the
    initial set of a new V_{k+1} (c2_{k+1} = λ c1_k with λP_k − P_{k+1} ≻ 0, exact): its box hull is
    small, the interval Jacobian nearly the linear one, and the next ultimate set smaller. Each stage
    is a complete proof; every stage's ellipsoid contains the trajectories from its t1 on, so the
    ultimate box is their intersection and t1 the sum."""
    name = "V' < 0 outside an ellipsoid about the rest point (matrix bounds)"
    stages: list[tuple] = []  # (weights, QuadraticV, EllipsoidBound)
    try:
        E = EllipsoidUUB(sys_)
        A = sp.Matrix(E.A.tolist())
        start = None
        while len(stages) < MAX_UUB_STAGES:
            grid = (0.01, 0.1, 1.0, 10.0, 100.0) if not stages else (0.01, 1.0, 100.0)
            weights, hint = E.weights(r0, start=start, grid=grid)
            gram, gram_hint = E.gramian_candidates(r0, start=start)
            if gram is not None and (hint is None or gram_hint.eta < hint.eta):
                weights, hint = gram, gram_hint  # a full float P, not weights
            if weights is None:
                if not stages:
                    return UUBProof(None, (Step(name, None, "no Lyapunov weight tried gives a float estimate of the "
                                                "bound with c1 < c2 (the interval Jacobian on the hull of the initial "
                                                "level set is too wide, or the inputs too large)"),))
                break
            if stages and not hint.eta < 0.98 * stages[-1][2].eta:
                break  # the float estimate says the next stage would not shrink eta by 2 %
            try:
                Q = _stage_v(weights, A, sys_.coords.xi)
            except Refused:
                if not stages:
                    raise
                break  # the earlier stages stand on their own
            bd = E.bound(Q.P, r0, (Q.mu_min, Q.mu_max), start=start)
            if not bd.holds:
                if not stages:
                    return UUBProof(None, (Step(name, None, f"with P rational: {bd.detail}"),))
                break
            stages.append((weights, Q, bd))
            start = (sp.Matrix(Q.P), bd.c1_exact)
        # one more V from the last ellipsoid, chosen for the position error (the ultimate box is
        # the intersection of all the proven ellipsoids, so a V that is good for e alone helps)
        if stages:
            reach = E.position_reach
            weights, hint = E.weights(r0, objective=reach, start=start, grid=(0.01, 1.0, 100.0))
            gram, gram_hint = E.gramian_candidates(r0, start=start, objective=reach)
            if gram is not None and (hint is None or reach(gram_hint, gram) < reach(hint, float_lyapunov(E.A, weights))):
                weights, hint = gram, gram_hint
            best_reach = min(reach(st[2], st[1].P) for st in stages)
            if weights is not None and reach(hint, weights if weights.ndim == 2 else float_lyapunov(E.A, weights)) < 0.98 * best_reach:
                try:
                    Q = _stage_v(weights, A, sys_.coords.xi)
                    bd = E.bound(Q.P, r0, (Q.mu_min, Q.mu_max), start=start)
                    if bd.holds:
                        stages.append((weights, Q, bd))
                except Refused:
                    pass  # the earlier stages stand on their own
    except Refused as exc:
        return UUBProof(None, (Step(name, None, str(exc)),))
    except Unsupported as exc:
        return UUBProof(None, (Step(name, None, f"interval evaluation: {exc}"),))
    names = list(sys_.coords.names)
    center = E.center
    y = sp.Matrix([s - c for s, c in zip(sys_.coords.xi, center)])
    lo_box = [-math.inf] * len(names)
    hi_box = [math.inf] * len(names)
    steps: list[Step] = []
    evidence_stages = []
    t1 = 0.0
    for k, (weights, Q, bd) in enumerate(stages):
        c1, c2 = bd.c1_exact, bd.c2_exact
        Pinv = sp.Matrix(Q.P).inv()
        for i in range(len(names)):
            h = round_up(float(arb(as_fmpq(c1 * Pinv[i, i])).sqrt().upper()))
            lo_box[i] = max(lo_box[i], round_down(float(center[i]) - h))
            hi_box[i] = min(hi_box[i], round_up(float(center[i]) + h))
        t1 = round_up(t1 + bd.t1)
        label = f"stage {k + 1}: "
        if k == 0:
            steps.append(Step("V = (x - x*)'P(x - x*) positive definite", True,
                              f"x* = ({', '.join(format_expr(c) for c in center)}) rational, near the rest point of the "
                              "loop without u* (a float root proposes it; the residual F(x*) is kept as a bounded term); "
                              f"{_proposal_text(weights)}, chosen on float estimates of eta, rounded; {Q.pd}"))
            steps.append(Step("initial ball inside {V <= c2}", True,
                              f"sqrt(c2) >= sqrt(lambda_max(P)) r0 + |x*|_P with lambda_max(P) <= {Q.mu_max} "
                              f"(exact LDL'), r0 = {r0:g}"))
        else:
            steps.append(Step(label + "the previous ultimate ellipsoid inside {V <= c2}", True,
                              f"V_{k + 1}, {_proposal_text(weights)}: lambda P_{k} - P_{k + 1} > 0 (exact LDL') "
                              f"and c2 = lambda c1_{k}; {Q.pd}"))
        steps.append(Step(label + name, True, bd.detail))
        steps.append(Step(label + "ultimate bound", True,
                          f"{{V <= {c1}}} ⊆ {{|x| <= {bd.eta:.6g}}} (|x*| + sqrt(c1 / lambda_min(P)), lambda_min(P) >= "
                          f"{Q.mu_min}); {{V <= {c2}}} is invariant and {{V <= {c1}}} is reached within {bd.t1:.4g} s "
                          "(V - v* decays at least like exp(-kappa t)) and never left"))
        evidence_stages.append({"P": [[str(v) for v in row] for row in Q.P.tolist()], "c1": str(c1), "c2": str(c2),
                                "eta": bd.eta, "t1": bd.t1, "kappa": bd.kappa, "b": bd.b,
                                "proposal": _proposal_text(weights)})
    weights, Q, bd = stages[-1]
    eta = min(st[2].eta for st in stages)
    c1, c2 = bd.c1_exact, bd.c2_exact
    V = sp.expand((y.T * sp.Matrix(Q.P) * y)[0])
    box = ", ".join(f"{nm} in [{lo:.4g}, {hi:.4g}]" for nm, lo, hi in zip(names, lo_box, hi_box))
    evidence = {"coordinates": sys_.coords.meaning, "bounded_inputs": list(sys_.inputs),
                "method": (f"ellipsoid about the rest point in {len(stages)} stage(s): interval Jacobian on the box "
                           "hull of {V <= c2}, matrix bounds (no box cover)"),
                "center": [format_expr(c) for c in center],
                "P": [[str(v) for v in row] for row in Q.P.tolist()], "V": format_expr(V),
                "c1": str(c1), "c2": str(c2), "eta": eta, "initial_radius": float(r0),
                "t1_bound": t1, "decay_rate": bd.kappa_eff, "kappa": bd.kappa, "b": bd.b,
                "ultimate_box": box, "stages": evidence_stages,
                "eta_groups": {k: round(v, 6) for k, v in _group_bounds(c1, Q.P, center, names).items()},
                "annulus": f"{{{c1} <= V <= {c2}}}", "boxes": 0}
    return UUBProof(True, tuple(steps), c1, c2, eta, float(r0), bd.kappa_eff, 0, evidence,
                    _certificates(sys_, y, stages))
