"""Dissipation propagation (Prop. 4, condition 1): with the actuated output y = Bᵀq constant, q is constant.

The dirty-derivative controller damps only the filter state ϑ, so on {V' = 0} LaSalle learns
ϑ = 0, hence y' = 0; dissipation propagation carries that to the unactuated coordinates. Both
Prop. 4's gain conditions and the energy certificate's LaSalle step rest on it.
"""

from __future__ import annotations

from itertools import combinations

import sympy as sp

from nlverify.model.euler_lagrange import ELData
from nlverify.model.system import Model
from nlverify.proof import Step

__all__ = ["NAME", "dissipation_propagation"]

NAME = "dissipation propagation (Prop. 4, 1)"


def dissipation_propagation(model: Model, el: ELData) -> Step:
    """Prop. 4, condition 1 — a structural argument, checked symbolically (None: not shown)."""
    if el.fully_actuated:
        return Step(NAME, True, "theta = 0 with qc constant gives B_f y constant, so y and, with B square, "
                    "q are constant")
    B = sp.Matrix(el.B)
    selected = []
    for j in range(B.cols):
        col = list(B.col(j))
        nz = [i for i, c in enumerate(col) if c != 0]
        if len(nz) != 1 or col[nz[0]] != 1:
            return Step(NAME, None, f"{NAME}: only checked for actuation by unit columns")
        selected.append(nz[0])
    rest = [i for i in range(el.n) if i not in selected]
    D = sp.Matrix(el.D)
    coupled = any(sp.simplify(D[i, j]) != 0 for i in selected for j in rest)
    Cy = (sp.Matrix(el.C) * sp.Matrix(el.dq)).extract(selected, [0]).xreplace({el.dq[i]: 0 for i in selected})
    if coupled or any(sp.simplify(e) != 0 for e in Cy):
        return Step(NAME, None, f"{NAME}: inertia couples actuated and unactuated coordinates; check by hand")
    # with y constant: g_y(q) = u constant; isolated level sets in z if dg_y/dz has a constant nonzero minor
    gy = sp.Matrix(model.numeric(sp.Matrix(el.g))).extract(selected, [0])
    Jz = gy.jacobian([el.q[i] for i in rest])
    k = len(rest)
    if Jz.rows < k:
        return Step(NAME, None, f"{NAME}: fewer actuated than unactuated coordinates")
    for rows in combinations(range(Jz.rows), k):
        minor = sp.simplify(Jz.extract(list(rows), list(range(k))).det())
        if minor.is_number and minor != 0:
            return Step(NAME, True, f"{NAME}: with y and u constant, dV/dy(z, y) = u has the constant "
                        f"nonzero Jacobian minor {minor} in the unactuated z, so z is constant too")
    return Step(NAME, None, f"{NAME}: could not show isolated solutions in the unactuated coordinates")
