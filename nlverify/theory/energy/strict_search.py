"""Kelly's strict function for PID (Prop. 5): the candidate ε, and the linear zone of Arimoto's sat.

``epsilon_candidates`` ranks ε by a float proxy of the decay rate (a hint: ``strict_las`` proves);
``linear_zone`` says whether a region keeps ỹ where sat(ỹ) = ỹ, so that a saturated loop is the
PID loop there.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from nlverify.exact import rounding
from nlverify.interval.boxes import Region
from nlverify.model.system import Model
from nlverify.theory.energy.templates import EPS

__all__ = ["DEFAULT_BALLS", "epsilon_candidates", "linear_zone"]

#: Radii of the balls in e = (q̃, q') tried when the claim states no region, largest first.
DEFAULT_BALLS = (0.5, 0.2, 0.1)


def epsilon_candidates(minus_vdot: sp.Expr, W: sp.Expr, e_vars, region: Region, count: int = 3,
                       samples: int = 200) -> list[sp.Rational]:
    """Rational ε ranked by a float proxy of the decay rate over the region: the smallest
    λ_min(Hess(−V')) at the set-point and at sampled points of the region, over λ_max(Hess W) at
    the set-point. A hint only: the proof decides."""
    zero = {v: 0 for v in e_vars}
    H_f = sp.hessian(minus_vdot, e_vars)
    H_W = sp.hessian(W, e_vars).xreplace(zero)
    hf = sp.lambdify((EPS,) + tuple(e_vars), H_f, "numpy")
    hw = sp.lambdify((EPS,), H_W, "numpy")
    rng = np.random.default_rng(0)
    k = len(e_vars)
    pts = [np.zeros(k)]
    lo, hi = np.array([a for a, _ in region.root(k)]), np.array([b for _, b in region.root(k)])
    for _ in range(samples):
        x = rng.uniform(lo, hi)
        if region.kind == "ball" and np.linalg.norm(x) > region.size[0]:
            x *= region.size[0] / np.linalg.norm(x)
        pts.append(x)
    scored = []
    for x in np.geomspace(1e-3, 1e2, 61):
        # short rationals keep the proof's LDL' pivots short; below 1e-2 a finer denominator keeps
        # the grid's points apart
        e = rounding.as_sympy(rounding.nearest(x, 1000 if x >= 1e-2 else 10**4))
        if e <= 0:
            continue
        try:
            lw = np.linalg.eigvalsh(np.array(hw(float(e)), dtype=float))
            if lw.min() <= 0:
                continue
            worst = min(np.linalg.eigvalsh(np.array(hf(float(e), *p), dtype=float)).min() for p in pts)
        except (ValueError, TypeError, ZeroDivisionError, np.linalg.LinAlgError):
            continue
        at0 = np.linalg.eigvalsh(np.array(hf(float(e), *pts[0]), dtype=float)).min()
        if at0 > 0:
            scored.append((worst / lw.max(), e))
    scored.sort(key=lambda t: -t[0])
    out: list[sp.Rational] = []
    for _, e in scored:
        if e not in out:
            out.append(e)
        if len(out) == count:
            break
    return out

def linear_zone(model: Model, region: Region) -> tuple[bool, str]:
    """Does the region keep every |ỹ_i| ≤ 1, where Arimoto's sat(ỹ) (Eq. (66)) is ỹ itself?
    |(Bᵀq̃)_i| ≤ Σ_j |B_ji| h_j with h the region's half-widths in q̃ (the radius for a ball)."""
    el = model.plant.structure
    B = sp.Matrix(model.numeric(el.B))
    h = [sp.Rational(region.size[0])] * el.n if region.kind == "ball" else [sp.Rational(x) for x in region.size[:el.n]]
    worst = max(sum((abs(B[j, i]) * h[j] for j in range(el.n)), sp.Integer(0)) for i in range(B.cols))
    if worst <= 1:
        return True, f"the region keeps |y~_i| <= {float(worst):g} <= 1, where sat(y~) = y~: the loop is the PID loop there"
    return False, (f"the region allows |y~_i| up to {float(worst):g} > 1, outside sat's linear zone "
                   "(the global saturated function of Arimoto is not implemented)")
