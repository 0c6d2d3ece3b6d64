"""The closed EL loop as matrices, and the quadratic-form helpers every energy template is built from.

The loop is D(q) q'' + C(q, q') q' + g(q) + R q' + F(q') = B u with one of the article's EL
controllers (``model.el_control``): ``Loop`` names its pieces over (q, q', controller states) —
q̃ = q − q_d, y = Bᵀq, ỹ = Bᵀq̃, u* — so that a template reads like the article's formula.
"""

from __future__ import annotations

import sympy as sp

from nlverify.model.el_control import ELControl
from nlverify.model.euler_lagrange import ELData
from nlverify.model.system import Model
from nlverify.proof import Certificate, Decrease

__all__ = ["Loop", "symmetric_part", "quadratic_form", "shifted", "numeric_gains", "global_certificate"]


def global_certificate(model: Model, V: sp.Expr, method: str) -> tuple[Certificate, ...]:
    """A proven V with V' <= 0 along every solution, as the typed certificate the simulation
    cross-check receives (V over the loop's states, parameters at their values); () when V
    still has a symbol that is not a state (nothing sound to hand on)."""
    states = tuple(model.closed_loop.states)
    V = model.numeric(V)
    if not V.free_symbols <= set(states):
        return ()
    return (Certificate(V, states, Decrease.GLOBAL, method=method),)


class Loop:
    """The closed loop's pieces as matrices over (q, q', controller states)."""

    def __init__(self, model: Model) -> None:
        el: ELData = model.plant.structure
        self.el = el
        self.control: ELControl = model.controller.structure
        self.n = el.n
        self.q = sp.Matrix(el.q)
        self.dq = sp.Matrix(el.dq)
        self.xc = sp.Matrix(list(model.controller.states))
        self.q_d = sp.Matrix(self.control.q_d)
        self.q_tilde = self.q - self.q_d
        self.B = sp.Matrix(el.B)
        self.gains = {k: sp.Matrix(v) for k, v in self.control.gains.items()}
        self.y = self.B.T * self.q
        self.e = self.B.T * self.q_tilde
        self.dy = self.B.T * self.dq
        self.u_star = sp.Matrix(self.control.u_star)
        self.loop = model.closed_loop

    @property
    def norm_sq(self) -> sp.Expr:
        """‖q̃‖², the argument of the normalizations q̃/(1 + ‖q̃‖) (Kelly) and 2q̃/(1 + 2‖q̃‖²) (Tomei)."""
        return sum((c**2 for c in self.q_tilde), sp.Integer(0))


def symmetric_part(M: sp.Matrix) -> sp.Matrix:
    """(M + Mᵀ)/2: the matrix of the quadratic form xᵀMx."""
    return (M + M.T) / 2


def quadratic_form(x: sp.Matrix, M: sp.Matrix) -> sp.Expr:
    """xᵀ M x for a column x."""
    return (x.T * M * x)[0, 0]


def shifted(V: sp.Expr, q, q_d) -> sp.Expr:
    """V(q) − V(q_d): a potential normalized to vanish at the set-point."""
    return V - V.xreplace(dict(zip(q, q_d)))


def numeric_gains(model: Model) -> dict[str, sp.Matrix]:
    """The controller's gains with the parameters' values, and ``kp_effective`` = B Kp Bᵀ (the
    stiffness the plant feels: the law acts on y = Bᵀq, the torque is B u) when B is square."""
    control: ELControl = model.controller.structure
    gains = {k: sp.Matrix(model.numeric(v)) for k, v in control.gains.items()}
    B = sp.Matrix(model.numeric(model.plant.structure.B))
    if "kp" in gains and B.rows == B.cols:
        gains["kp_effective"] = B * gains["kp"] * B.T
    return gains
