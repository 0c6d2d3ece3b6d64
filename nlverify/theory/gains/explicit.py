"""Explicit thresholds where the article says "sufficiently small" or "suitably defined".

- Kelly's normalized PID (Eqs. (64)-(65)): ε < ε*, the explicit form of "ε > 0 a small constant";
- Arimoto's saturated PID (Prop. 6): Ki < σ* Ki, the explicit form of "K_I sufficiently small";
- Tomei's adaptive PD (Eqs. (60)-(61)): γ > γ*, the explicit form of "γ suitably defined".

Each comes from the Lyapunov function of the cited proof (``theory.energy.global_pid`` and
``theory.energy.adaptive_pd`` hold the derivations): it holds when the conditions are proven
exactly with the sound bounds, and fails only when the gain is beyond the threshold computed with
the optimistic (sampled) constants, which is beyond the true threshold too.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import sympy as sp

from nlverify.model.system import Model
from nlverify.theory.energy import global_pid as G
from nlverify.theory.energy.adaptive_pd import BOUND_NAMES as TOMEI_BOUNDS
from nlverify.theory.energy.adaptive_pd import GAMMA_CONDITION, gamma_star
from nlverify.theory.euler_lagrange.bounds import Bound
from nlverify.theory.gains.condition import Condition

__all__ = ["nonlinear_pid_bound", "tomei_gamma", "TOMEI_BOUNDS"]


def nonlinear_pid_bound(model: Model, gains: Mapping[str, sp.Matrix],
                        bounds_for: Callable[[tuple[str, ...]], Mapping[str, Bound]]) -> Condition:
    """eps < eps* (Kelly, Eqs. (64)-(65): "eps > 0 a small constant") or σ = 1 < σ* for Ki
    (Arimoto, Prop. 6: "K_I sufficiently small"), explicit from their Lyapunov functions. Holds
    when conditions (A)-(D) are proven exactly with the sound bounds; fails when the gain is above
    an upper bound of the threshold computed with the best sampled d_m, d_M, k_c, k_g (the
    threshold only shrinks as the bounds loosen, so the true one is below it too). A loop outside
    the derivation's scope is undecided with ``out_of_scope`` in the evidence."""
    control = model.controller.structure
    saturated = control.kind == "pid_saturated"
    name = ("Ki < sigma* Ki (Arimoto's Lyapunov function, explicit)" if saturated
            else "eps < eps* (Kelly's Lyapunov function, explicit)")
    what = "sigma" if saturated else "eps"
    why = G.out_of_scope(model)
    if why is not None:
        return Condition(name, None, f"{name}: {why}", role="explicit", evidence={"out_of_scope": why})
    bounds = bounds_for(G.BOUND_NAMES)
    sound = G.constants_from(model, bounds)
    if isinstance(sound, str):
        return Condition(name, None, f"{name}: {sound}", role="explicit")
    shape = G.shape_of(control.kind, sp.Matrix(gains["kp"]).rows)
    eps = G.law_epsilon(model)
    Kp, Ki = G.float_symmetric(gains["kp"]), G.float_symmetric(gains["ki"])
    star, t_star, _ = G.epsilon_star(Kp, Ki, sound.floats(), shape)
    ev = {"parameter": what, "value": float(eps), "star_bound": star, "t_at_star": t_star,
          **{f"{n}_sound": v for n, v in sound.floats().items()}}
    chosen = G.choose(eps, gains["kp"], gains["ki"], sound, shape)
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


def tomei_gamma(model: Model, gains: Mapping[str, sp.Matrix], bounds: Mapping[str, Bound]) -> Condition:
    """γ > γ* as a gain condition (the decision is ``adaptive_pd.gamma_star``'s)."""
    decided = gamma_star(model, gains, bounds)
    return Condition(GAMMA_CONDITION, decided.holds, decided.detail, role="explicit", margin=decided.margin,
                     evidence=decided.evidence)
