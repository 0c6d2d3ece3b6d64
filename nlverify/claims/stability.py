"""``local_exponential_stability``: the closed loop's Jacobian at the equilibrium is Hurwitz.

Lyapunov's indirect method: a Hurwitz linearization proves local exponential stability. The
Jacobian is evaluated exactly (parameters substituted as rationals) and the Hurwitz property is
decided by the Routh–Hurwitz determinants, never by a floating-point eigenvalue.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from nlverify.claims.autonomy import refuse_time_varying
from nlverify.claims.registry import Claim, ClaimKind, Finding, register
from nlverify.model.system import Model
from nlverify.spec.printer import format_matrix
from nlverify.theory.exact import routh_hurwitz
from nlverify.theory.smoothness import kink_at


def check_local_exponential_stability(model: Model, claim: Claim) -> Finding:
    if (refused := refuse_time_varying(model, "local exponential stability")) is not None:
        return refused
    loop = model.closed_loop
    kink = kink_at(loop.f, dict(zip(loop.states, loop.equilibrium)), model.numeric)
    if kink is not None:  # sympy's Jacobian of |x| at 0 is sign(0) = 0: a linearization of nothing
        return Finding(None, "the closed loop is not differentiable at the equilibrium", {"nonsmooth": kink},
                       f"{kink}; use a claim that does not linearize (lyapunov, simulation)")
    jac = sp.Matrix(model.numeric(loop.at_equilibrium(loop.jacobian())))
    jac = jac.applyfunc(sp.simplify)
    if any(entry.has(sp.nan, sp.zoo, sp.oo, -sp.oo) for entry in jac):
        # e.g. a Euclidean norm in the law (Kelly's PID): sympy's derivative is 0/0 at the origin
        return Finding(None, "the closed-loop Jacobian is not defined at the equilibrium",
                       {"jacobian": format_matrix(jac)},
                       "the vector field is not differentiable there as written (a norm or abs at the "
                       "equilibrium?); use a claim that does not linearize")
    hurwitz, why = routh_hurwitz(jac)
    eigenvalues = [complex(v) for v in np.linalg.eigvals(np.array(jac.evalf(), dtype=float))]
    evidence = {
        "jacobian": format_matrix(jac),
        "criterion": why,
        "eigenvalues_float": [f"{v.real:.6g}{v.imag:+.6g}j" for v in eigenvalues],
        "eigenvalues_note": "floating-point eigenvalues are shown for reading only; the decision is exact",
    }
    if hurwitz is None:
        return Finding(None, "could not decide whether the linearization is Hurwitz", evidence, why)
    if hurwitz:
        margin = -max(v.real for v in eigenvalues) if eigenvalues else None
        extra = f" (slowest eigenvalue real part about {-margin:.4g})" if margin is not None else ""
        return Finding(True, f"the closed-loop linearization is Hurwitz{extra}: locally exponentially stable",
                       evidence)
    return Finding(False, f"the closed-loop linearization is not Hurwitz: {why}", evidence)


register(ClaimKind(
    name="local_exponential_stability",
    description="the closed-loop Jacobian at the equilibrium is Hurwitz (exact Routh-Hurwitz test)",
    check=check_local_exponential_stability,
    needs_closed_loop=True,
))
