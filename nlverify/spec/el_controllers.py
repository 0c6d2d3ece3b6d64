"""The article's controllers for EL plants (section 3 of issue 4), each building its own Controller.

Every law works on the collocated outputs y = Bᵀ q, y' = Bᵀ q' (B the actuation matrix; B = I
for a fully actuated arm) with the set-point error ỹ = Bᵀ (q − q_d); ``q_d`` is a configuration
(n entries, constants; for ``computed_torque`` also a trajectory q_d(t), smooth expressions of
t). u* is the constant input that holds q_d: B u* = g(q_d), the gravity vector "evaluated at
the desired position" of Eqs. (62)-(65).

==================  =====================================================  ====================
kind                law                                                    controller states
==================  =====================================================  ====================
pd_gravity          u = −Kp ỹ − Kd y' + B⁻¹ g(q)   (Takegaki–Arimoto)       none
computed_torque     u = B⁻¹[D(q) v + C q' + g + R q' + F]                    none
                    (Eq. (34)), v = q_d'' − Kp q̃ − Kd (q' − q_d')
pid                 u = −Kp ỹ − Kd y' + v,  v' = −Ki ỹ     (Eqs. (58)-(59))  v
pid_normalized      v' = −ε Ki ỹ / (1 + ‖ỹ‖)               (Eqs. (64)-(65))  v
pid_saturated       v' = −Ki sat(ỹ)                         (Eqs. (66)-(67))  v
pd_adaptive         u = B⁻¹[−Kp q̃ − Kd q' + Φ(q) θ̂],                        θ̂
                    θ̂' = −Φ(q)ᵀ [γ q' + 2 q̃ / (1 + 2‖q̃‖²)]  (Eqs. (60)-(61))
dirty_derivative    u = −Kp ỹ − Kd ϑ + u*, qc' = −A ϑ, ϑ = qc + B_f y        qc
                    (the EL controller of Eqs. (54)-(57))
pi2d                u = −Kp ỹ − Kd ϑ + v, v' = −Ki (ỹ − ϑ),                  v, qc
                    qc' = −A ϑ, ϑ = qc + B_f y              (Eqs. (68)-(71))
pd_observer         u = −Kd ê' − Kp ê [+ u*], ê' = w + Ld (ỹ − ê),            ê, w
                    w' = Lp (ỹ − ê)                          (Eqs. (75)-(77))
==================  =====================================================  ====================

Notes on the derivations. The dirty-derivative controller's EL parameters of Eq. (57),
V_c = ½ ϑᵀ Kd B_f⁻¹ ϑ + ½ ỹᵀ Kp ỹ − yᵀ u*, F_c = ½ qc'ᵀ Kd B_f⁻¹ A⁻¹ qc', give
qc' = −A ϑ from Eq. (54) and u = −∂V_c/∂q_p = −Kp ỹ − Kd ϑ + u* from Eq. (55) (diagonal
gains commute). Computed torque: with the cancellation q'' = v, the error e = q − q_d(t) obeys
e'' = v − q_d''; v = q_d'' − Kp e − Kd e' gives e'' + Kd e' + Kp e = 0. The seed's text after
Eq. (34) prints "− q̈_d", which would leave e'' + Kd e' + Kp e = −2 q̈_d (no tracking).
Eq. (61) prints the normalized term with q̃', but the normalization of Koditschek that Tomei
uses (and Kelly's Eq. (63)) acts on the position error; we use q̃.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import sympy as sp

from nlverify.model.euler_lagrange import ELData
from nlverify.symbols.names import TIME
from nlverify.model.system import Controller, Plant
from nlverify.symbols.parse import sat
from nlverify.spec.plants import _declare
from nlverify.spec.reader import Names, TableReader
from nlverify.theory.tracking.error_dynamics import first_singular

__all__ = ["ELControl", "EL_CONTROLLER_KINDS", "TRACKING_KINDS", "build_controller"]


@dataclass(frozen=True)
class ELControl:
    """What an EL controller kind is made of, for the gain-condition engine.

    ``gains`` maps a spec key (kp, kd, ki, a, b, lp, ld, gamma, eps) to its matrix (scalars as
    1x1); ``states`` are the controller's own states in the order of the table in the module
    docstring. ``build_controller`` turns it (with these or scaled gains) into the Controller.
    """

    kind: str
    gains: Mapping[str, sp.ImmutableMatrix]
    q_d: tuple[sp.Expr, ...]
    u_star: sp.ImmutableMatrix
    regressor: sp.ImmutableMatrix | None = None
    theta: tuple[sp.Expr, ...] | None = None
    gravity_compensation: bool = True
    states: tuple[sp.Symbol, ...] = ()


def _el(reader: TableReader, plant: Plant) -> ELData:
    if plant.kind != "euler_lagrange" or not isinstance(plant.structure, ELData):
        raise reader.error(f"controller kind '{reader.data.get('kind')}' needs an euler_lagrange plant; "
                           f"this plant is '{plant.kind}'", "kind",
                           suggestion="Write the plant as kind = \"euler_lagrange\", or use a 'static'/'dynamic' controller.")
    return plant.structure


def _full(reader: TableReader, el: ELData) -> None:
    if not el.fully_actuated:
        raise reader.error(f"controller kind '{reader.data.get('kind')}' cancels or compensates g(q) and needs a fully "
                           f"actuated plant; this one has {el.m} inputs for {el.n} coordinates", "kind",
                           suggestion="Use 'dirty_derivative', 'pid', 'pi2d' or 'pd_observer', which act on y = B' q.")


def _gain(reader: TableReader, name: str, size: int, params: Names, default=None) -> sp.ImmutableMatrix | None:
    """A gain: a scalar (times I), a vector (a diagonal matrix) or a full size x size matrix."""
    if not reader.has(name):
        reader.raw(name, None)
        return default
    value = reader.raw(name)
    if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
        return reader.expr_matrix(name, params, rows=size, cols=size, what=f"{size}x{size}, or a vector for a diagonal gain")
    if isinstance(value, list):
        entries = reader.expr_list(name, params, length=size, what=f"one per input ({size}), or a {size}x{size} matrix")
        return sp.ImmutableMatrix(sp.diag(*entries))
    return sp.ImmutableMatrix(sp.eye(size) * reader.expr(name, params))


def _need(reader: TableReader, name: str, size: int, params: Names, why: str) -> sp.ImmutableMatrix:
    gain = _gain(reader, name, size, params)
    if gain is None:
        raise reader.error(f"missing required gain '{name}' ({why})",
                           suggestion=f"Add e.g. {name} = [{', '.join(['1'] * size)}].")
    return gain


def _scalar(reader: TableReader, name: str, params: Names, why: str) -> sp.Expr:
    if not reader.has(name):
        raise reader.error(f"missing required key '{name}' ({why})")
    return reader.expr(name, params)


#: The kinds whose law tracks a reference q_d(t) (the tracking problem of Eqs. (1)-(5)); every other
#: kind regulates to a constant set-point, and its propositions say nothing about moving ones.
TRACKING_KINDS = ("computed_torque",)


def _set_point(reader: TableReader, el: ELData, params: Names) -> tuple[sp.Expr, ...]:
    if not reader.has("q_d"):
        reader.raw("q_d", None)
        return tuple(sp.Integer(0) for _ in el.q)
    kind = reader.data.get("kind")
    value = reader.raw("q_d")
    if kind not in TRACKING_KINDS and isinstance(value, list):
        for i, item in enumerate(value):
            if isinstance(item, str) and "t" in _words(item):
                raise reader.error(f"q_d depends on the time t (a tracking reference), and controller kind "
                                   f"'{kind}' regulates to a constant set-point", "q_d", i,
                                   suggestion=f"Use kind = {' or '.join(repr(k) for k in TRACKING_KINDS)} to track "
                                              "q_d(t), or give a constant configuration (numbers or parameter "
                                              "expressions).")
    if kind in TRACKING_KINDS:
        names = Names({**params.symbols, "t": TIME}, "parameters and the time t")
        what = "one per coordinate: the desired configuration, constant or a trajectory q_d(t)"
    else:
        names, what = Names(params.symbols, "parameters"), "one per coordinate: the desired configuration"
    q_d = tuple(reader.expr_list("q_d", names, length=el.n, what=what))
    for i, entry in enumerate(q_d):
        culprit = first_singular(entry, (TIME,))
        if culprit is not None:
            raise reader.error(f"q_d(t) must be smooth (twice differentiable) for every t >= 0, and "
                               f"'{culprit}' may not be", "q_d", i,
                               suggestion="Build q_d(t) from polynomials in t, sin, cos, exp, sinh, cosh, "
                                          "tanh and atan of such terms (no abs, sign, sat, sqrt, log, tan, "
                                          "asin, acos, atan2, and no t in a denominator).")
    return q_d


def _words(text: str) -> set[str]:
    import re

    return set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text))


def _states(reader: TableReader, taken: dict[str, str], defaults: list[str]) -> tuple[sp.Symbol, ...]:
    states = _declare(reader, "states", taken, "a controller state", defaults)
    if len(states) != len(defaults):
        raise reader.error(f"has {len(states)} names; expected {len(defaults)} ({', '.join(defaults)} by default)",
                           "states")
    return states


def _u_star(el: ELData, q_d: tuple[sp.Expr, ...]) -> sp.ImmutableMatrix:
    """u* with B u* = g(q_d): exact for square B, least squares otherwise (the loader then checks
    that q_d is an equilibrium, i.e. that the unactuated part of g(q_d) vanishes)."""
    g_d = sp.Matrix(el.g).xreplace(dict(zip(el.q, q_d)))
    B = sp.Matrix(el.B)
    if el.fully_actuated:
        return sp.ImmutableMatrix(B.LUsolve(g_d).applyfunc(sp.simplify))
    return sp.ImmutableMatrix(((B.T * B).inv() * B.T * g_d).applyfunc(sp.simplify))


class _Signals:
    """y, y', ỹ and the plant's equilibrium for one set-point."""

    def __init__(self, el: ELData, q_d: tuple[sp.Expr, ...]) -> None:
        Bt = sp.Matrix(el.B).T
        self.q = sp.Matrix(el.q)
        self.dq = sp.Matrix(el.dq)
        self.q_tilde = self.q - sp.Matrix(q_d)
        self.y = Bt * self.q
        self.dy = Bt * self.dq
        self.e = Bt * self.q_tilde
        self.y_d = Bt * sp.Matrix(q_d)
        # exact derivatives of the reference (zero for a constant set-point)
        self.dq_d = sp.Matrix(q_d).diff(TIME)
        self.ddq_d = self.dq_d.diff(TIME)
        self.dq_tilde = self.dq - self.dq_d
        self.plant_eq = tuple(q_d) + tuple(self.dq_d)


def _vec(names) -> sp.Matrix:
    return sp.Matrix(list(names))


# -- the laws: (plant data, signals, gains, controller states, options) -> (f, u, equilibrium) ----
def _law_pd_gravity(el, s, k, x, o):
    return None, -k["kp"] * s.e - k["kd"] * s.dy + sp.Matrix(el.B).inv() * sp.Matrix(el.g), ()


def _law_computed_torque(el, s, k, x, o):
    # q'' = v after the cancellation, so e = q - q_d obeys e'' = v - q_d'': the reference
    # acceleration enters with a PLUS sign (the seed's text after Eq. (34) prints - q_d'')
    v = s.ddq_d - k["kp"] * s.q_tilde - k["kd"] * s.dq_tilde
    tau = sp.Matrix(el.D) * v + sp.Matrix(el.C) * s.dq + sp.Matrix(el.g) + sp.Matrix(el.R) * s.dq + sp.Matrix(el.F)
    return None, sp.Matrix(el.B).inv() * tau, ()


def _law_pid(el, s, k, x, o):
    v = _vec(x)
    if o["kind"] == "pid":
        fv = -k["ki"] * s.e
    elif o["kind"] == "pid_saturated":
        fv = -k["ki"] * s.e.applyfunc(sat)
    elif o.get("linear"):
        fv = -k["eps"][0, 0] * k["ki"] * s.e
    else:
        norm = sp.sqrt(sum((c**2 for c in s.e), sp.Integer(0)))
        fv = -k["eps"][0, 0] * k["ki"] * s.e / (1 + norm)
    return fv, -k["kp"] * s.e - k["kd"] * s.dy + v, tuple(o["u_star"])


def _law_pd_adaptive(el, s, k, x, o):
    th, Phi = _vec(x), sp.Matrix(o["regressor"])
    normed = 2 * s.q_tilde / (1 + 2 * sum((c**2 for c in s.q_tilde), sp.Integer(0)))
    f = -Phi.T * (k["gamma"][0, 0] * s.dq + normed)
    u = sp.Matrix(el.B).inv() * (-k["kp"] * s.q_tilde - k["kd"] * s.dq + Phi * th)
    return f, u, tuple(o["theta"])


def _law_dirty_derivative(el, s, k, x, o):
    qc = _vec(x)
    theta = qc + k["b"] * s.y
    comp = o["u_star"] if o["gravity_compensation"] else sp.zeros(el.m, 1)
    return -k["a"] * theta, -k["kp"] * s.e - k["kd"] * theta + comp, tuple(-k["b"] * s.y_d)


def _law_pi2d(el, s, k, x, o):
    m = el.m
    v, qc = _vec(x[:m]), _vec(x[m:])
    theta = qc + k["b"] * s.y
    f = sp.Matrix.vstack(-k["ki"] * (s.e - theta), -k["a"] * theta)
    return f, -k["kp"] * s.e - k["kd"] * theta + v, tuple(o["u_star"]) + tuple(-k["b"] * s.y_d)


def _law_pd_observer(el, s, k, x, o):
    m = el.m
    eh, w = _vec(x[:m]), _vec(x[m:])
    deh = w + k["ld"] * (s.e - eh)
    comp = o["u_star"] if o["gravity_compensation"] else sp.zeros(m, 1)
    f = sp.Matrix.vstack(deh, k["lp"] * (s.e - eh))
    return f, -k["kd"] * deh - k["kp"] * eh + comp, tuple(sp.Integer(0) for _ in x)


_LAWS = {
    "pd_gravity": _law_pd_gravity, "computed_torque": _law_computed_torque, "pid": _law_pid,
    "pid_normalized": _law_pid, "pid_saturated": _law_pid, "pd_adaptive": _law_pd_adaptive,
    "dirty_derivative": _law_dirty_derivative, "pi2d": _law_pi2d, "pd_observer": _law_pd_observer,
}


def build_controller(plant: Plant, control: "ELControl", gains: Mapping[str, sp.MatrixBase] | None = None,
                     linear: bool = False) -> Controller:
    """The Controller of an EL control kind, with ``gains`` (default: the spec's) — the gain
    engine rebuilds the loop with scaled gains; ``linear`` replaces the normalization of
    ``pid_normalized`` by its derivative at the set-point (d/dz [z / (1 + |z|)] = I at 0)."""
    el = plant.structure
    s = _Signals(el, control.q_d)
    options = {"kind": control.kind, "u_star": control.u_star, "gravity_compensation": control.gravity_compensation,
               "regressor": control.regressor, "theta": control.theta, "linear": linear}
    f, u, eq = _LAWS[control.kind](el, s, dict(gains or control.gains), control.states, options)
    f = sp.ImmutableMatrix(f) if control.states else sp.zeros(0, 1).as_immutable()
    return Controller(control.kind, tuple(control.states), f, sp.ImmutableMatrix(u), tuple(eq), structure=control,
                      plant_equilibrium=s.plant_eq)


# -- the readers --------------------------------------------------------------------------------
def _reader(kind: str, gain_keys: dict[str, str], states: Callable | None = None, full: bool = False,
            extra: Callable | None = None):
    def read(reader: TableReader, plant: Plant, params: Names, taken: dict[str, str]) -> Controller:
        el = _el(reader, plant)
        if full:
            _full(reader, el)
        q_d = _set_point(reader, el, params)
        size = el.n if kind == "computed_torque" else el.m
        gains = {key: _need(reader, key, size, params, why) for key, why in gain_keys.items()}
        options: dict = {}
        if extra is not None:
            options = extra(reader, el, params, gains)
        names = _states(reader, taken, states(el, options)) if states is not None else ()
        control = ELControl(kind, gains, q_d, _u_star(el, q_d), states=tuple(names), **options)
        return build_controller(plant, control)
    return read


def _eps(reader, el, params, gains):
    gains["eps"] = sp.ImmutableMatrix([[_scalar(reader, "eps", params, "the small constant of Eq. (65)")]])
    return {}


def _compensation(default: bool):
    def extra(reader, el, params, gains):
        comp = reader.boolean("gravity_compensation", default)
        if not comp:
            q_d = _set_point(reader, el, params)
            if any(sp.simplify(e) != 0 for e in _u_star(el, q_d)):
                raise reader.error("without gravity compensation the loop has no equilibrium at q_d: "
                                   "g(q_d) is not zero", "gravity_compensation",
                                   suggestion="Set gravity_compensation = true (u* = g(q_d) is added), or choose "
                                              "a q_d where g vanishes.")
        return {"gravity_compensation": comp}
    return extra


def _adaptive(reader, el, params, gains):
    gains["gamma"] = sp.ImmutableMatrix([[_scalar(reader, "gamma", params, "the positive constant of Eq. (61)")]])
    q_names = params.with_extra({x.name: x for x in el.q}, "coordinates and parameters")
    Phi = reader.expr_matrix("regressor", q_names, rows=el.n, what=f"Phi(q) with g(q) = Phi(q) theta, {el.n} rows")
    theta = tuple(reader.expr_list("theta", Names(params.symbols, "parameters"), length=Phi.cols,
                                   what=f"the true parameter vector, one per regressor column ({Phi.cols})"))
    return {"regressor": Phi, "theta": theta}


def _n(prefix):
    return lambda el, o: [f"{prefix}{i + 1}" for i in range(el.m)]


_PD = {"kp": "proportional gain", "kd": "derivative gain"}
_PID = {**_PD, "ki": "integral gain"}
_FILTER = {"a": "filter pole A of Eqs. (56)/(70)", "b": "filter gain B of Eqs. (56)/(70)"}

EL_CONTROLLER_KINDS = {
    "pd_gravity": _reader("pd_gravity", _PD, full=True),
    "computed_torque": _reader("computed_torque", {"kp": "proportional gain of v", "kd": "derivative gain of v"},
                               full=True),
    "pid": _reader("pid", _PID, _n("v")),
    "pid_normalized": _reader("pid_normalized", _PID, _n("v"), extra=_eps),
    "pid_saturated": _reader("pid_saturated", _PID, _n("v")),
    "pd_adaptive": _reader("pd_adaptive", _PD, lambda el, o: [f"theta_hat{i + 1}" for i in range(o["regressor"].cols)],
                           full=True, extra=_adaptive),
    "dirty_derivative": _reader("dirty_derivative", {**_PD, **_FILTER}, _n("qc"), extra=_compensation(True)),
    "pi2d": _reader("pi2d", {**_PID, **_FILTER}, lambda el, o: _n("v")(el, o) + _n("qc")(el, o)),
    "pd_observer": _reader("pd_observer", {**_PD, "lp": "observer gain of Eq. (77)", "ld": "observer gain of Eq. (76)"},
                           lambda el, o: _n("e_hat")(el, o) + _n("w")(el, o), extra=_compensation(False)),
}
