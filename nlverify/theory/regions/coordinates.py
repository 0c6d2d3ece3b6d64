"""The article's coordinates of the output-feedback EL loops and the field in them (seed Props. 7, 8).

- pd_observer (Eqs. (75)-(77)): ξ = (e, e', ê, ê'), e = ỹ = Bᵀ(q − q_d), the x of Prop. 8
  (w = ê' − Ld(e − ê));
- pi2d (Eqs. (68)-(71)): ξ = (q̃, q', ϑ, v − u*), the x of Prop. 7 (qc = ϑ − B_f y, u* = g(q_d)).

X = X0 + Mξ with M exact and invertible, so ξ' = M⁻¹F(X0 + Mξ) is the same loop, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from nlverify.exact.decide import decide_zero
from nlverify.model.system import Model
from nlverify.symbols.names import as_sympy
from nlverify.theory.regions.refused import Refused

__all__ = ["REGION_KINDS", "Coordinates", "numeric_matrix", "article_coordinates", "transformed_field",
           "jacobian_at_zero"]


REGION_KINDS = ("pd_observer", "pi2d")


@dataclass(frozen=True)
class Coordinates:
    """X = X0 + M ξ: the loop's states X (plant then controller) in the article's coordinates ξ."""

    xi: tuple[sp.Symbol, ...]
    names: tuple[str, ...]
    X0: tuple[sp.Expr, ...]
    M: sp.ImmutableMatrix
    meaning: str
    #: the loop's own states X, in the order of X0 (what a certificate's V is written in)
    states: tuple[sp.Symbol, ...] = ()

    def substitution(self, states) -> dict:
        shift = sp.Matrix(self.M) * sp.Matrix(self.xi)
        return {s: x0 + d for s, x0, d in zip(states, self.X0, shift)}

    def in_states(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` over ξ written over the loop's states X, exactly: ξ = M⁻¹(X − X0)."""
        if len(self.states) != len(self.xi):
            raise ValueError(f"the coordinates know {len(self.states)} loop states; expected {len(self.xi)}")
        xi = sp.Matrix(self.M).inv() * (sp.Matrix(self.states) - sp.Matrix(self.X0))
        return sp.expand(expr.xreplace(dict(zip(self.xi, xi))))


def numeric_matrix(model: Model, M) -> sp.Matrix:
    return sp.Matrix(model.numeric(sp.Matrix(M)))


def article_coordinates(model: Model) -> Coordinates:
    """Prop. 8's x = (e, e', ê, ê') for pd_observer; Prop. 7's x = (q̃, q', ϑ, v − u*) for pi2d."""
    el = model.plant.structure
    control = model.controller.structure
    loop = model.closed_loop
    n, m = el.n, el.m
    if n != m:
        raise Refused("the article's coordinates need a fully actuated arm (m = n); this plant has "
                      f"m = {m} < n = {n}")
    Bt = numeric_matrix(model, el.B).T
    k = {key: numeric_matrix(model, v) for key, v in control.gains.items()}
    X0 = tuple(sp.nsimplify(model.numeric(as_sympy(v))) if model.numeric(as_sympy(v)).has(sp.Float)
               else model.numeric(as_sympy(v)) for v in loop.equilibrium)
    Z, I = sp.zeros(n, n), sp.eye(n)
    qn = [s.name for s in el.q]
    if control.kind == "pd_observer":
        # w = ê' − Ld(Bᵀq̃ − ê): rows (q̃, q', ê, w) in terms of ξ = (e, e', ê, ê'), with q̃ = B⁻ᵀ e
        Binv_t = Bt.inv()
        M = sp.Matrix.vstack(sp.Matrix.hstack(Binv_t, Z, Z, Z), sp.Matrix.hstack(Z, Binv_t, Z, Z),
                             sp.Matrix.hstack(Z, Z, I, Z), sp.Matrix.hstack(-k["ld"], Z, k["ld"], I))
        names = ([f"e{i + 1}" for i in range(n)] + [f"de{i + 1}" for i in range(n)]
                 + [f"e_hat{i + 1}" for i in range(n)] + [f"de_hat{i + 1}" for i in range(n)])
        meaning = ("x = (e, e', e_hat, e_hat') of Proposition 8: e = B'(q - q_d), e_hat the estimate, "
                   "e_hat' = w + Ld(e - e_hat)")
    elif control.kind == "pi2d":
        # qc − qc0 = ϑ − B_f Bᵀ q̃, v − u* = z: rows (q̃, q', v, qc) in terms of ξ = (q̃, q', ϑ, z)
        M = sp.Matrix.vstack(sp.Matrix.hstack(I, Z, Z, Z), sp.Matrix.hstack(Z, I, Z, Z),
                             sp.Matrix.hstack(Z, Z, Z, I), sp.Matrix.hstack(-k["b"] * Bt, Z, I, Z))
        names = ([f"{q}_err" for q in qn] + [s.name for s in el.dq] + [f"theta{i + 1}" for i in range(n)]
                 + [f"z{i + 1}" for i in range(n)])
        meaning = ("x = (q - q_d, q', theta, v - u*) of Proposition 7: theta = qc + B_f y the filter output, "
                   "u* = g(q_d)")
    else:
        raise Refused(f"no article coordinates for controller kind '{control.kind}'")
    if not all(e.is_Rational for e in M):
        raise Refused("the gains are not exact rationals after substituting parameters")
    xi = tuple(sp.Symbol(f"xi_{nm}", real=True) for nm in names)
    return Coordinates(xi, tuple(names), X0, sp.ImmutableMatrix(M), meaning, tuple(loop.states))


def transformed_field(model: Model, coords: Coordinates, field_: sp.Matrix | None = None) -> sp.Matrix:
    """ξ' = M⁻¹ F(X0 + Mξ), parameters substituted (exact)."""
    loop = model.closed_loop
    F = sp.Matrix(model.numeric(sp.Matrix(loop.f if field_ is None else field_)))
    if F.has(sp.Float):
        F = F.applyfunc(lambda e: sp.nsimplify(e, rational=True))
    sub = coords.substitution(loop.states)
    Fx = F.xreplace(sub)
    out = sp.Matrix(coords.M).inv() * Fx
    extra = set().union(*(e.free_symbols for e in out)) - set(coords.xi)
    if extra:
        raise Refused(f"the loop has symbols other than its states after substituting parameters: "
                      f"{sorted(map(str, extra))}")
    return out


def jacobian_at_zero(F: sp.Matrix, xi) -> sp.Matrix:
    zero = {s: 0 for s in xi}
    for i, fi in enumerate(F):
        if decide_zero(sp.simplify(fi.xreplace(zero))) is not True:
            raise Refused(f"component {i + 1} of the loop's field is not proven zero at the set-point")
    return F.jacobian(xi).xreplace(zero)
