"""Energy-based Lyapunov certificates for EL plants under the article's controllers (issue 4, §5).

Two kinds of template, chosen by the controller kind (``spec.el_controllers``):

- ``energy`` (pd_gravity; dirty_derivative, Prop. 4): V = ½ q'ᵀD(q)q' + U(q) [+ controller
  energy], U the shaped potential with U(q_d) = 0. Its derivative is a symbolic identity,
  V' = −q'ᵀ(B Kd Bᵀ + R)q' (PD + gravity) or V' = −q'ᵀRq' − ϑᵀ Kd B_f⁻¹ A ϑ (the EL controller
  of Eqs. (54)-(57), V_c and F_c of Prop. 4). With U strongly convex for all q (a sound interval
  bound of its Hessian), the kinetic energy ≥ ½ d_m ‖q'‖² (sound d_m) and LaSalle on {V' = 0}
  — where the dynamics force D⁻¹(−∂U/∂q) = 0, i.e. q = q_d — the set-point is GAS.
- ``strict`` (pid, Prop. 5): Kelly's strict Lyapunov function with the integrator shifted to
  z = v − u* (u* = B⁻¹g(q_d), Eq. (59)):
      V = ½ q'ᵀDq' + U(q) + ε q̃ᵀD q' + (ε/2) zᵀKi⁻¹z − zᵀỹ,
      U = V(q) − V(q_d) − q̃ᵀg(q_d) + ½ ỹᵀKpỹ.
  The z terms are chosen so that V' has no z in it (the two cross terms cancel exactly), so
      −V' = q'ᵀ(BKdBᵀ + R − εD)q' + ε q̃ᵀ(g(q) − g(q_d)) + ỹᵀ(εKp − Ki)ỹ + ε q̃ᵀ(BKdBᵀ + R)q' − ε q̃ᵀCᵀ(q, q')q'
  (P1 turns q̃ᵀḊq' − q̃ᵀCq' into q̃ᵀCᵀq'). The Coriolis term is cubic and the gravity term
  bounded, so the decrease holds on a region only: Prop. 5 is semiglobal. The proof is by
  interval arithmetic over the region in e = (q̃, q'), and V's sublevel set {V ≤ c} is shown to
  stay inside it by bounding W = min_z V (the z-free part) on the region's boundary.

Every "holds" is exact (sympy identities, rational LDLᵀ) or rigorous (arb balls); float
eigenvalues only rank candidates for ε.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from flint import arb, arb_mat

from nlverify.budget import Budget
from nlverify.interval.boxes import Region
from nlverify.interval.cover import Settle, cover
from nlverify.model.euler_lagrange import ELData
from nlverify.model.system import Model
from nlverify.symbols.names import as_sympy
from nlverify.proof import Step
from nlverify.model.el_control import ELControl
from nlverify.symbols.printer import format_expr
from nlverify.interval.balls import ArbEvaluator, Unsupported
from nlverify.interval.boxes import box_ball_map
from nlverify.interval.outward import round_down, ball_lower
from nlverify.theory.euler_lagrange.bounds import eigenvalue_bound
from nlverify.interval.minimize import minimize
from nlverify.interval.matrix import interval_positive_definite, matrix_min_eig_lower
from nlverify.exact.ldl import positive_definite, positive_semidefinite
from nlverify.exact import rounding

__all__ = ["ENERGY_KINDS", "STRICT_KINDS", "Template", "Step", "Region", "energy_template", "strict_template",
           "time_derivative", "prove_energy", "prove_strict", "epsilon_candidates"]

ENERGY_KINDS = ("pd_gravity", "dirty_derivative")
STRICT_KINDS = ("pid", "pid_saturated")
EPS = sp.Symbol("epsilon", positive=True)


@dataclass(frozen=True)
class Template:
    """A Lyapunov candidate V(X) for the closed loop X = (q, q', controller states).

    ``p`` gives ∂V/∂q' = D(q) p (so the q' part of V' is pᵀ D q'' = pᵀ(Bu − Cq' − g − Rq' − F),
    without D⁻¹). ``shaped`` is U(q) with U(q_d) = 0. ``target`` is the claimed V' (energy
    templates); ``dissipated`` lists (w, M) with target = −Σ wᵀMw. ``W`` (strict templates) is
    min over z of V, with V − W = ``z_square`` ≥ 0.
    """

    kind: str
    V: sp.Expr
    p: sp.Matrix
    shaped: sp.Expr
    parts: Mapping[str, sp.Expr]
    target: sp.Expr | None = None
    dissipated: tuple = ()
    extra_quadratic: tuple = ()
    W: sp.Expr | None = None
    z_square: sp.Expr | None = None
    z: sp.Matrix | None = None


class _Loop:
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


def _sym(M: sp.Matrix) -> sp.Matrix:
    return (M + M.T) / 2


def _quad(x: sp.Matrix, M: sp.Matrix) -> sp.Expr:
    return (x.T * M * x)[0, 0]


def _shift(V: sp.Expr, q, q_d) -> sp.Expr:
    return V - V.xreplace(dict(zip(q, q_d)))


# -- templates ----------------------------------------------------------------------------------
def energy_template(model: Model) -> Template:
    """Total energy + shaped potential (+ the dirty-derivative filter energy V_c of Prop. 4)."""
    L = _Loop(model)
    el, k = L.el, L.gains
    kinetic = sp.Rational(1, 2) * _quad(L.dq, sp.Matrix(el.D))
    R = sp.Matrix(el.R)
    if L.control.kind == "pd_gravity":
        U = sp.Rational(1, 2) * _quad(L.e, _sym(k["kp"]))
        Kd = L.B * _sym(k["kd"]) * L.B.T
        target = -_quad(L.dq, Kd + R) - _friction_power(el)
        parts = {"kinetic energy": kinetic, "shaped potential": U}
        return Template("energy", kinetic + U, L.dq, U, parts, target, ((L.dq, Kd + R),))
    # dirty_derivative: ϑ = qc + B_f y; V_c = ½ϑᵀKd B_f⁻¹ϑ + ½ỹᵀKpỹ − yᵀc (c = u* or 0)
    theta = L.xc + k["b"] * L.y
    comp = L.u_star if L.control.gravity_compensation else sp.zeros(el.m, 1)
    U = _shift(el.V + sp.Rational(1, 2) * _quad(L.e, _sym(k["kp"])) - (L.y.T * comp)[0, 0], el.q, L.q_d)
    P = k["kd"] * k["b"].inv()
    filt = sp.Rational(1, 2) * _quad(theta, P)
    target = -_quad(L.dq, R) - _quad(theta, P * k["a"]) - _friction_power(el)
    parts = {"kinetic energy": kinetic, "shaped potential": U, "filter energy": filt}
    return Template("energy", kinetic + U + filt, L.dq, U, parts, target, ((L.dq, R), (theta, P * k["a"])),
                    ((theta, P),))


def strict_template(model: Model) -> Template:
    """Kelly's strict Lyapunov function for PID (Prop. 5), with the symbol ``EPS`` for ε."""
    L = _Loop(model)
    el, k = L.el, L.gains
    D = sp.Matrix(el.D)
    z = L.xc - L.u_star
    g_d = sp.Matrix(el.g).xreplace(dict(zip(el.q, L.control.q_d)))
    U = _shift(el.V - (L.q_tilde.T * g_d)[0, 0], el.q, L.q_d) + sp.Rational(1, 2) * _quad(L.e, _sym(k["kp"]))
    kinetic = sp.Rational(1, 2) * _quad(L.dq, D)
    cross = EPS * (L.q_tilde.T * D * L.dq)[0, 0]
    Ki_inv = _sym(k["ki"]).inv()
    integral = EPS / 2 * _quad(z, Ki_inv) - (z.T * L.e)[0, 0]
    # min over z of (ε/2) zᵀKi⁻¹z − zᵀỹ is at z = Ki ỹ/ε: −ỹᵀKiỹ/(2ε)
    W = kinetic + U + cross - _quad(L.e, _sym(k["ki"])) / (2 * EPS)
    shift = z - _sym(k["ki"]) * L.e / EPS
    z_square = EPS / 2 * _quad(shift, Ki_inv)
    parts = {"kinetic energy": kinetic, "shaped potential": U, "cross term": cross, "integral terms": integral}
    return Template("strict", kinetic + U + cross + integral, L.dq + EPS * L.q_tilde, U, parts, W=W,
                    z_square=z_square, z=z)


def _friction_power(el: ELData) -> sp.Expr:
    """q'ᵀF(q'): the power the friction of Eq. (74) takes out."""
    return (sp.Matrix(el.dq).T * sp.Matrix(el.F))[0, 0]


def _dissipative_term(term: sp.Expr, x: sp.Symbol) -> bool:
    """x * term >= 0 for every real x, for the continuous friction laws we recognize: c x^k (k odd),
    c x|x|, c tanh(a x), c atan(a x) with c >= 0, a > 0 (rationals)."""
    c, rest = term.as_coeff_Mul()
    if not (c.is_Rational and c >= 0):
        return False
    if rest == x:
        return True
    if rest.is_Pow and rest.base == x and rest.exp.is_Integer and rest.exp > 0 and rest.exp % 2 == 1:
        return True
    if sp.expand(rest - x * sp.Abs(x)) == 0:
        return True
    if rest.func in (sp.tanh, sp.atan):
        a = sp.simplify(rest.args[0] / x)
        return bool(a.is_Rational and a > 0)
    return False


def friction_step(model: Model) -> Step:
    """q'ᵀF(q') >= 0 for all q' (each F_i a function of q'_i alone, of a recognized form)."""
    el = model.plant.structure
    F = sp.Matrix(model.numeric(el.F))
    if all(e == 0 for e in F):
        return Step("friction dissipative", True, "no friction")
    for i, (f, x) in enumerate(zip(F, el.dq)):
        f = sp.expand(f)
        if f == 0:
            continue
        if f.free_symbols - {x}:
            return Step("friction dissipative", None, f"F_{i + 1} depends on more than {x.name}: not handled")
        if f.has(sp.sign):
            return Step("friction dissipative", None, "Coulomb friction sign(q') makes the loop discontinuous; "
                        "LaSalle for Filippov solutions is not implemented")
        if not all(_dissipative_term(t, x) for t in sp.Add.make_args(f)):
            return Step("friction dissipative", None, f"could not show {x.name}*F_{i + 1} >= 0 for all {x.name} "
                        "(recognized: c x^odd, c x|x|, c tanh(a x), c atan(a x), c >= 0, a > 0)")
    return Step("friction dissipative", True, "each q'_i F_i(q'_i) >= 0 (term by term), so -q'F(q') <= 0; F(0) = 0")


# -- the derivative -----------------------------------------------------------------------------
def _zero(expr: sp.Expr) -> bool | None:
    """Is expr identically zero? True only when proven (expand, then simplify)."""
    e = sp.expand(expr)
    if e == 0:
        return True
    e = sp.expand(sp.simplify(e))
    return True if e == 0 else None


def forces(model: Model) -> tuple[sp.Matrix, Step]:
    """D(q) q'' of the closed loop as B u − C q' − g − R q' − F, proven equal to D times the
    loop's acceleration (by cancel: D⁻¹ is the adjugate over det, a rational function)."""
    L = _Loop(model)
    el, n = L.el, L.n
    num = model.numeric
    tau = num(L.B * sp.Matrix(L.loop.u) - sp.Matrix(el.C) * L.dq - sp.Matrix(el.g) - sp.Matrix(el.R) * L.dq
              - sp.Matrix(el.F))
    accel = sp.Matrix(num(L.loop.f))[n:2 * n, 0]
    D = sp.Matrix(num(el.D))
    diff = D * accel - tau
    ok = all(sp.cancel(sp.expand(e)) == 0 for e in diff) or all(_zero(e) for e in diff)
    return tau, Step("D q'' = B u - C q' - g - R q' - F", True if ok else None,
                     "proven for the closed loop's acceleration (rational-function identity)" if ok
                     else "could not prove D times the loop's acceleration equals the generalized forces")


def time_derivative(model: Model, template: Template, tau: sp.Matrix) -> tuple[sp.Expr, Step]:
    """V' along the loop: ∂V/∂q·q' + ∂V/∂xc·xc' + pᵀ(D q''), with ∂V/∂q' = D p proven."""
    L = _Loop(model)
    num = model.numeric
    V = num(template.V)
    D = sp.Matrix(num(L.el.D))
    grad_dq = sp.Matrix([sp.diff(V, s) for s in L.el.dq])
    ok = all(sp.expand(e) == 0 for e in grad_dq - D * num(template.p))
    n = L.n
    fc = sp.Matrix(num(L.loop.f))[2 * n:, 0]
    vdot = sum((sp.diff(V, s) * v for s, v in zip(L.el.q, L.el.dq)), sp.Integer(0))
    vdot += sum((sp.diff(V, s) * f for s, f in zip(L.xc, fc)), sp.Integer(0))
    vdot += (num(template.p).T * tau)[0, 0]
    return sp.expand(vdot), Step("dV/dq' = D(q) p", True if ok else None,
                                 "expanded identity" if ok else "the template's dV/dq' is not D(q) p")


# -- energy templates: GAS by identity + convexity + LaSalle ------------------------------------
def _strongly_convex(model: Model, U: sp.Expr) -> Step:
    el = model.plant.structure
    from nlverify.theory.euler_lagrange.bounds import gradient_jump_reason

    jump = gradient_jump_reason(model.numeric(U))
    if jump is not None:  # V = 5 sat(q): Hessian Kp > 0, yet a concave kink gave a second equilibrium
        return Step("shaped potential strongly convex", None, jump)
    H = sp.Matrix(model.numeric(sp.hessian(U, el.q)))
    if all(e.is_Rational for e in H):
        pd = positive_definite(H).holds
        return Step("shaped potential strongly convex", pd,
                    "its Hessian is the constant " + str(H.tolist()) + (" (positive definite, exact LDL')" if pd
                                                                         else " (not positive definite)"))
    ranged = sorted(s.name for s in set().union(*(e.free_symbols for e in H)) if s in el.ranges)
    if ranged:
        # plant.ranges would make the interval bound hold on the declared stroke only, not for all q
        return Step("shaped potential strongly convex", None,
                    f"the Hessian of U depends on {', '.join(ranged)}, which has a declared range: a bound over "
                    "the range is not a bound for all q")
    b = eigenvalue_bound("Hessian of U", H, el, "lower", 1e-3, 3000, "")
    if b.value is None:
        return Step("shaped potential strongly convex", None, f"no sound bound: {b.reason}")
    if b.value > 0:
        return Step("shaped potential strongly convex", True,
                    f"lambda_min(d2U/dq2) >= {b.value:.6g} for all q (arb interval bound over one period, "
                    f"{b.boxes} boxes)")
    return Step("shaped potential strongly convex", False if (b.best_sample or 0) < -1e-9 else None,
                f"lambda_min(d2U/dq2) is about {b.best_sample:.6g} at some q: U is not strongly convex"
                if (b.best_sample or 0) < -1e-9 else f"the sound bound {b.value:.6g} is not positive")


def prove_energy(model: Model, template: Template, d_m: float | None) -> tuple[bool | None, list[Step], sp.Expr]:
    """GAS of an energy template; returns (holds or None, the steps, V')."""
    L = _Loop(model)
    num = model.numeric
    el = L.el
    steps: list[Step] = []
    tau, s = forces(model)
    steps.append(s)
    vdot, s = time_derivative(model, template, tau)
    steps.append(s)
    same = _zero(vdot - num(template.target))
    steps.append(Step("V' identity", same, "V' - target simplifies to 0" if same
                      else "V' is not the dissipation identity (the template is not this loop's energy balance)"))
    diss_ok = []
    for w, M in template.dissipated:
        M = sp.Matrix(num(M))
        diss_ok.append(positive_semidefinite(_sym(M)).holds)
    psd = all(v is True for v in diss_ok)
    steps.append(friction_step(model))
    steps.append(Step("dissipation positive semidefinite", psd if psd else (False if False in diss_ok else None),
                      "every dissipated quadratic form is PSD (exact LDL')" if psd
                      else "a dissipation matrix is not positive semidefinite: V' > 0 for some states"))
    ext = [positive_definite(_sym(sp.Matrix(num(M)))).holds for _, M in template.extra_quadratic]
    if ext:
        steps.append(Step("controller energy positive definite", all(ext) if None not in ext else None,
                          "the filter energy's matrix Kd B_f^-1 is positive definite (exact)"
                          if all(e is True for e in ext) else "the filter energy's matrix is not positive definite"))
    dm_ok = d_m is not None and d_m > 0
    dm_detail = f"sound d_m = {d_m:.6g} > 0" if dm_ok else "no sound positive d_m"
    if dm_ok and any(e.has(x) for x in el.ranges for e in sp.Matrix(el.D)):
        # a d_m over plant.ranges says nothing where the motion leaves the stroke: D(q) > 0 for
        # all q is needed (pointwise suffices: with U radially unbounded, V is too)
        from nlverify.theory.euler_lagrange.structure import check_positive_definite

        pd = check_positive_definite(el, model.numeric)
        dm_ok, dm_detail = pd.holds is True, f"D(q) > 0 for all q: {pd.detail}"
    steps.append(Step("kinetic energy >= 1/2 d_m |q'|^2", True if dm_ok else None, dm_detail))
    U = num(template.shaped)
    grad_d = [num(sp.diff(U, s).xreplace(dict(zip(el.q, L.control.q_d)))) for s in el.q]
    from nlverify.exact.decide import decide_zero

    crit = all(decide_zero(sp.nsimplify(g) if g.has(sp.Float) else g) is True for g in grad_d)
    steps.append(Step("dU/dq(q_d) = 0", True if crit else None,
                      "the shaped potential is critical at the set-point (exact)" if crit
                      else "could not prove the set-point is a critical point of U"))
    steps.append(_strongly_convex(model, template.shaped))
    steps.append(_lasalle_energy(model, template, tau))
    verdict = all(s.holds is True for s in steps)
    return (True if verdict else None), steps, vdot


def _lasalle_energy(model: Model, template: Template, tau: sp.Matrix) -> Step:
    """The largest invariant set in {V' = 0} is the set-point."""
    L = _Loop(model)
    num = model.numeric
    el = L.el
    name = "LaSalle: {V' = 0} contains no trajectory but the set-point"
    rest = {s: 0 for s in el.dq}
    if L.control.kind == "pd_gravity":
        kd = sp.Matrix(num(template.dissipated[0][1]))
        if not positive_definite(_sym(kd)).holds:
            return Step(name, None, "B Kd B' + R is not positive definite: V' = 0 does not force q' = 0")
        lead = "V' = 0 forces q' = 0 (B Kd B' + R > 0)"
    else:
        P_A = sp.Matrix(num(template.dissipated[1][1]))
        if not positive_definite(_sym(P_A)).holds:
            return Step(name, None, "Kd B_f^-1 A is not positive definite: V' = 0 does not force theta = 0")
        theta = L.xc + L.gains["b"] * L.y
        rest.update(dict(zip(L.xc, list(num(-L.gains["b"] * L.y)))))
        if not el.fully_actuated:
            from nlverify.theory.gains.conditions import _propagation_condition

            prop = _propagation_condition(model, L.control, el)
            if prop.holds is not True:
                return Step(name, None, f"theta = 0 gives y' = 0, but {prop.detail}")
        lead = ("V' = 0 forces theta = 0 (Kd B_f^-1 A > 0); theta = 0 for all t gives theta' = B_f y' = 0, "
                "so y, hence q (dissipation propagation), is constant: q' = 0, qc = -B_f y")
        del theta
    # with q' = 0 (and theta = 0) held, q'' = 0 needs D q'' = -dU/dq = 0
    U = num(template.shaped)
    resid = [sp.expand(num(t).xreplace(rest) + sp.diff(U, s)) for t, s in zip(tau, el.q)]
    if not all(_zero(r) for r in resid):
        return Step(name, None, "could not prove D q'' = -dU/dq on {V' = 0}")
    return Step(name, True, lead + "; there D q'' = -dU/dq(q), so invariance needs dU/dq = 0, whose only "
                "solution is q = q_d (U strongly convex)")


# -- strict templates: a region, interval arithmetic --------------------------------------------
@dataclass(frozen=True)
class StrictProof:
    holds: bool | None
    steps: tuple[Step, ...]
    level: float | None = None
    boxes: int = 0
    evidence: Mapping = field(default_factory=dict)


def error_coordinates(model: Model) -> tuple[tuple[sp.Symbol, ...], dict]:
    """Fresh symbols e = (e_q1.., dq1..) with q = q_d + e_q; the substitution map."""
    el = model.plant.structure
    q_d = model.controller.structure.q_d
    eq = tuple(sp.Symbol(f"{s.name}_err", real=True) for s in el.q)
    sub = {s: model.numeric(d) + e for s, d, e in zip(el.q, q_d, eq)}
    return eq + tuple(el.dq), sub


def _hess_at_zero(expr, variables) -> sp.Matrix:
    H = sp.hessian(expr, variables)
    return H.xreplace({v: 0 for v in variables})


def _float_min_eig(M: sp.Matrix) -> float:
    A = np.array(sp.Matrix(M).evalf(30), dtype=float)
    return float(np.linalg.eigvalsh((A + A.T) / 2).min())


def epsilon_candidates(minus_vdot: sp.Expr, W: sp.Expr, e_vars, region: "Region", count: int = 3,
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


def prove_strict(model: Model, template: Template, eps: sp.Rational, region: Region, vdot: sp.Expr,
                 budget: Budget, names: Sequence[str] | None = None) -> StrictProof:
    """LAS with the region of attraction estimate {V ≤ c} ∩ (region × ℝ^z), for one ε.

    ``budget`` bounds the work of the whole proof (its stages take fixed shares of its boxes)."""
    L = _Loop(model)
    num = model.numeric
    el = L.el
    steps: list[Step] = []
    e_vars, sub = error_coordinates(model)
    k = len(e_vars)
    names = list(names) if names is not None else [str(v) for v in e_vars]
    minus = sp.expand(-vdot.xreplace({EPS: eps}))
    if minus.free_symbols & set(L.xc):
        steps.append(Step("V' free of the integrator state", None, "V' depends on z: the cross terms do not cancel"))
        return StrictProof(None, tuple(steps))
    f = minus.xreplace(sub)
    grad0 = [sp.diff(f, v).xreplace({x: 0 for x in e_vars}) for v in e_vars]
    from nlverify.exact.decide import decide_zero

    if not all(decide_zero(g) is True for g in grad0) or decide_zero(f.xreplace({x: 0 for x in e_vars})) is not True:
        steps.append(Step("V'(0) = 0, grad V'(0) = 0", None, "could not prove"))
        return StrictProof(None, tuple(steps))
    H = sp.hessian(f, e_vars)
    try:
        f_ev = ArbEvaluator(f, e_vars)
        H_ev = [[ArbEvaluator(H[i, j], e_vars) for j in range(k)] for i in range(k)]
        W = num(template.W).xreplace({EPS: eps}).xreplace(sub)
        W_ev = ArbEvaluator(W, e_vars)
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return StrictProof(None, tuple(steps))

    # Precondition by a congruence S' H S with S = L^-T (L L' = H(0) in floats): any invertible S
    # keeps positive definiteness, and S is applied in ball arithmetic, so it costs no rigour, but
    # it makes H(0) about I and the Weyl radius bound relative to the true eigenvalues.
    S = _preconditioner(H, e_vars)

    def hess_pd(box) -> bool:
        balls = box_ball_map(box, e_vars)
        M = arb_mat([[h(balls) for h in row] for row in H_ev])
        if S is not None:
            M = S.transpose() * M * S
        return matrix_min_eig_lower([[M[i, j] for j in range(k)] for i in range(k)]) > 0

    total = 0
    # 1. the largest scaled region on which −V' is strictly convex (Hessian > 0 on every box)
    inner = None
    for s in (1.0, 0.5, 0.25, 0.125, 1 / 16, 1 / 32, 1 / 64):
        reg = region.scaled(s)
        res = cover(reg.root(k), lambda b, reg=reg: Settle.DONE if reg.outside(b) or hess_pd(b)
                    else (Settle.STUCK if max(hi - lo for lo, hi in b) < 1e-3 * max(reg.size) else Settle.SPLIT),
                    budget, max_boxes=budget.max_boxes // 8)
        total += res.boxes
        if res.proven:
            inner = (s, reg)
            break
        if budget.exhausted():
            break
    if inner is None:
        spent = budget.exhausted()
        steps.append(Step("-V' convex near the set-point", None,
                          "the Hessian of -V' could not be proven positive definite on any neighbourhood tried"
                          + (f" ({spent})" if spent else "")))
        return StrictProof(None, tuple(steps), boxes=total)
    s, reg = inner
    steps.append(Step("-V' strictly convex near the set-point", True,
                      f"Hessian of -V' > 0 (arb, Weyl + interval LDL') on {reg.describe(names)}; "
                      "with -V'(0) = 0 and grad = 0 (exact) this gives -V' > 0 there except at 0"))
    # 2. −V' > 0 on the rest of the region
    if s < 1.0:
        def positive(box):
            if region.outside(box) or reg.inside(box):
                return Settle.DONE
            if f_ev(box_ball_map(box, e_vars)) > 0:
                return Settle.DONE
            return Settle.STUCK if max(hi - lo for lo, hi in box) < 1e-4 * max(region.size) else Settle.SPLIT

        res = cover(region.root(k), positive, budget)
        total += res.boxes
        if not res.proven:
            why = res.detail or "interval bounds could not show -V' > 0 on all of the region"
            steps.append(Step("-V' > 0 on the region", None, f"{why} ({res.boxes} boxes)"))
            return StrictProof(None, tuple(steps), boxes=total)
        steps.append(Step("-V' > 0 on the region", True, f"interval lower bound > 0 on {res.boxes} boxes covering "
                          "the region outside the convex neighbourhood"))
    # 3. V positive definite at the set-point; V − W ≥ 0
    X0 = dict(zip(L.loop.states, [num(v) for v in L.loop.equilibrium]))
    HV = sp.hessian(num(template.V).xreplace({EPS: eps}), L.loop.states).xreplace(X0)
    pd = interval_positive_definite([[ArbEvaluator(as_sympy(HV[i, j]), ())({}) for j in range(HV.cols)]
                                     for i in range(HV.rows)])
    # V(X0) = 0 and grad V(X0) = 0 hold by construction; prove them, so the strict minimum is certain
    V_eps = num(template.V).xreplace({EPS: eps})
    pd = pd and decide_zero(V_eps.xreplace(X0)) is True and all(
        decide_zero(sp.diff(V_eps, x).xreplace(X0)) is True for x in L.loop.states)
    zq = _zero(num(template.V - template.W - template.z_square).xreplace({EPS: eps}))
    ki_pd = positive_definite(_sym(sp.Matrix(num(L.gains["ki"])))).holds
    steps.append(Step("V positive definite", True if (pd and zq and ki_pd) else None,
                      "V(X0) = 0, grad V(X0) = 0 (exact), Hess V(X0) > 0 (interval LDL'); V = W + (eps/2)|z - Ki y~/eps|^2_{Ki^-1} "
                      "(identity), Ki > 0 (exact)" if (pd and zq and ki_pd) else "not proven"))
    if not (pd and zq and ki_pd):
        return StrictProof(None, tuple(steps), boxes=total)
    # 4. the level c: W > c on the region's boundary. First by convexity: S'Hess(W)S >= mu I on
    # the region gives W(x) >= (mu/2) x'(S^-T S^-1)x >= (mu/2) lambda_min(S^-T S^-1) |x|^2 (W(0) = 0,
    # grad W(0) = 0 exact); else by branch and bound of W on the boundary itself.
    level, count = _convex_level(W, e_vars, region, budget)
    bb, count2 = _boundary_min(W_ev, e_vars, region)
    total += count + count2
    how = "convexity of W" if level >= bb else "arb branch and bound of W on the boundary"
    level = max(level, bb)
    if not (level > 0):
        steps.append(Step("sublevel set inside the region", None,
                          f"the sound lower bound of W on the region's boundary is {level:.4g}, not positive"))
        return StrictProof(None, tuple(steps), boxes=total)
    c = round_down(level * (1 - 1e-6))
    steps.append(Step("sublevel set inside the region", True,
                      f"W = min_z V >= {level:.6g} on the boundary of the region ({how}), so the "
                      f"component of {{V <= {c:.6g}}} containing the equilibrium stays inside it and is compact"))
    # 5. LaSalle: e = 0 held forces z = 0
    tau, _ = forces(model)
    at = {**{s: num(d) for s, d in zip(el.q, L.control.q_d)}, **{s: 0 for s in el.dq}}
    Bz = num(L.B * template.z)
    resid = [sp.expand(num(t).xreplace(at) - b) for t, b in zip(tau, Bz)]
    B_num = sp.Matrix(num(L.B))
    rank = B_num.rank() == B_num.cols
    ok = all(_zero(r) for r in resid) and rank
    steps.append(Step("LaSalle: {V' = 0} = {q~ = 0, q' = 0}; invariance forces z = 0", True if ok else None,
                      "at q = q_d, q' = 0: D q'' = B z, so q'' = 0 needs z = 0 (B has full column rank)" if ok
                      else "could not prove D q'' = B z at the set-point"))
    holds = True if ok else None
    return StrictProof(holds, tuple(steps), c, total,
                       {"level": c, "region": region.describe(names),
                        "convex_neighbourhood_scale": s})


def _preconditioner(H: sp.Matrix, e_vars) -> arb_mat | None:
    H0 = np.array(H.xreplace({v: 0 for v in e_vars}).evalf(30), dtype=float)
    try:
        Lc = np.linalg.cholesky((H0 + H0.T) / 2)
    except np.linalg.LinAlgError:
        return None
    Sf = np.linalg.inv(Lc).T
    return arb_mat([[arb(float(x)) for x in row] for row in Sf])


def _convex_level(W: sp.Expr, e_vars, region: Region, budget: Budget) -> tuple[float, int]:
    """(mu/2) lambda_min(S^-T S^-1) rho^2, a sound lower bound of W on the region's boundary when
    S'Hess(W)S >= mu I > 0 over the region (rho: the radius, or the smallest half-width); -inf
    when W(0) = 0, grad W(0) = 0 cannot be proven or the Hessian bound fails."""
    from nlverify.exact.decide import decide_zero

    zero = {v: 0 for v in e_vars}
    if decide_zero(W.xreplace(zero)) is not True or not all(
            decide_zero(sp.diff(W, v).xreplace(zero)) is True for v in e_vars):
        return -math.inf, 0
    H = sp.hessian(W, e_vars)
    S = _preconditioner(H, e_vars)
    if S is None:
        return -math.inf, 0
    k = len(e_vars)
    try:
        H_ev = [[ArbEvaluator(H[i, j], e_vars) for j in range(k)] for i in range(k)]
    except Unsupported:
        return -math.inf, 0
    worst = [math.inf]

    def classify(box):
        if region.outside(box):
            return Settle.DONE
        M = S.transpose() * arb_mat([[h(box_ball_map(box, e_vars)) for h in row] for row in H_ev]) * S
        lb = matrix_min_eig_lower([[M[i, j] for j in range(k)] for i in range(k)])
        if lb > 0:
            worst[0] = min(worst[0], lb)
            return Settle.DONE
        return Settle.STUCK if max(hi - lo for lo, hi in box) < 1e-3 * max(region.size) else Settle.SPLIT

    res = cover(region.root(k), classify, budget, max_boxes=budget.max_boxes // 4)
    count = res.boxes
    if not res.proven:
        return -math.inf, count
    Sinv = S.inv()
    G = Sinv.transpose() * Sinv
    lam = matrix_min_eig_lower([[G[i, j] for j in range(k)] for i in range(k)])
    if not lam > 0:
        return -math.inf, count
    rho = region.size[0] if region.kind == "ball" else min(region.size)
    return round_down(float((arb(worst[0]) * arb(lam) * arb(rho) ** 2 / 2).lower())), count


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


def _boundary_min(W_ev: ArbEvaluator, e_vars, region: Region) -> tuple[float, int]:
    """A sound lower bound of W over the region's boundary (faces of the box, or the sphere)."""
    k = len(e_vars)
    if region.kind == "box":
        best, total = math.inf, 0
        for i in range(k):
            for sign in (-1, 1):
                h = sign * region.size[i]
                dom = {v: ((-x, x) if j != i else (h, h)) for j, (v, x) in enumerate(zip(e_vars, region.size))}
                lb, _, count = minimize(dom, lambda vals: ball_lower(W_ev(vals)),
                                         lambda vals: float(W_ev(vals).mid()), 1e-2, 1500)
                best, total = min(best, lb), total + count
        return best, total
    r = region.size[0]
    dom = {v: (-r, r) for v in e_vars}

    def lower(vals):
        box = [(float(b.lower()), float(b.upper())) for b in (vals[v] for v in e_vars)]
        if region.outside(box) or region.inside(box):
            return math.inf
        return ball_lower(W_ev(vals))

    def point(vals):
        c = np.array([float(vals[v].mid()) for v in e_vars])
        nrm = float(np.linalg.norm(c))
        if nrm == 0:
            return math.inf
        c = c * (r / nrm)
        return float(W_ev({v: arb(x) for v, x in zip(e_vars, c)}).mid())

    lb, _, count = minimize(dom, lower, point, 1e-2, 3000)
    return lb, count


def template_text(model: Model, template: Template, eps: sp.Rational | None = None) -> dict[str, str]:
    """The template's parts as spec-syntax strings (parameters kept by name)."""
    sub = {EPS: eps} if eps is not None else {}
    return {name: format_expr(sp.expand(e.xreplace(sub)) if len(str(e)) < 400 else e.xreplace(sub))
            for name, e in template.parts.items()}
