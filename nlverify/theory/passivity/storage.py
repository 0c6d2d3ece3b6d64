"""Passivity, Eqs. (35)-(38): Ḣ ≤ uᵀy − δ_o‖y‖² (OSP) or − δ_i‖u‖² (ISP), proven, never sampled.

- EL plants (Proposition 1): H = ½ q'ᵀ D q' + V, y = Bᵀ q'. Along the motion equation
  D q'' = B u − C q' − g − R q' − F, Ḣ − uᵀy = ½ q'ᵀ (Ḋ − 2C) q' − q'ᵀ (R q' + F); the first term
  vanishes by P1, and that whole identity is checked symbolically. What is left is the sign of
  the dissipation d(q') = q'ᵀ R q' + q'ᵀ F(q'): exact LDLᵀ of the symmetric part of R (minus
  δ B Bᵀ for OSP) and a term-by-term sign argument for the friction.
- Control-affine plants with a given storage H and output y = h(x): Ḣ − uᵀy = L_f H +
  (L_G H − hᵀ) u, so passivity needs L_G H = hᵀ (symbolic identity) and −L_f H ≥ δ‖h‖²
  (term-by-term sign).
- LTI plants (KYP / positive-real lemma): H = ½ xᵀ P x with BᵀP = C exactly and
  ½(AᵀP + PA) + δ CᵀC ⪯ 0, P ≻ 0. The affine family {P: PB = Cᵀ} is parametrized exactly over
  the rationals; cvxpy + Clarabel searches the free parameters, the result is rounded to
  rationals and then checked exactly (LDLᵀ): a solver's answer alone never passes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp


from nlverify.model.euler_lagrange import ELData
from nlverify.model.system import Model
from nlverify.symbols.names import as_sympy
from nlverify.symbols.printer import format_expr, format_matrix

__all__ = ["PassivityResult", "exact_psd", "nonnegative", "el_passivity", "affine_passivity", "lti_passivity"]


@dataclass(frozen=True)
class PassivityResult:
    holds: bool | None
    detail: str
    evidence: dict = field(default_factory=dict)


def exact_psd(M: sp.MatrixBase) -> bool | None:
    """Symmetric rational M ⪰ 0, decided by exact LDLᵀ with the zero-pivot rule (None if not rational)."""
    A = sp.Matrix(M)
    if not all(e.is_Rational for e in A):
        return None
    if A != A.T:
        return False
    n = A.rows
    for k in range(n):
        p = A[k, k]
        if p < 0:
            return False
        if p == 0:
            if any(A[k, j] != 0 for j in range(k + 1, n)):
                return False
            continue
        for i in range(k + 1, n):
            f = A[i, k] / p
            for j in range(k + 1, n):
                A[i, j] -= f * A[k, j]
    return True


def exact_pd(M: sp.MatrixBase) -> bool | None:
    A = sp.Matrix(M)
    if not all(e.is_Rational for e in A):
        return None
    if A != A.T:
        return False
    return all(A[:k, :k].det() > 0 for k in range(1, A.rows + 1))


def nonnegative(expr: sp.Expr) -> bool | None:
    """expr ≥ 0 for all real values: True when every term of the expansion is provably ≥ 0
    (x*sign(x) = |x| first); None when this term test cannot tell (never False)."""
    expr = sp.expand(expr)
    for s in expr.free_symbols:
        expr = expr.replace(lambda e: e.is_Mul and sp.sign(s) in e.args and s in e.args,
                            lambda e: e / (s * sp.sign(s)) * sp.Abs(s))
    expr = sp.expand(expr)
    if expr == 0:
        return True
    terms = expr.args if expr.is_Add else (expr,)
    return True if all(t.is_nonnegative for t in terms) else None


def _sym(M: sp.MatrixBase) -> sp.Matrix:
    M = sp.Matrix(M)
    return (M + M.T) / 2


def _largest_delta(M: sp.Matrix, W: sp.Matrix, steps: int = 40) -> sp.Rational | None:
    """The largest δ > 0 (to bisection accuracy) with M − δ W ⪰ 0, each step decided exactly."""
    if not exact_psd(M):
        return None
    good, bad = sp.Integer(0), sp.Integer(1)
    for _ in range(60):
        if not exact_psd(M - bad * W):
            break
        good, bad = bad, bad * 2
    else:
        return good
    for _ in range(steps):
        mid = (good + bad) / 2
        if exact_psd(M - mid * W):
            good = mid
        else:
            bad = mid
    if not good > 0:
        return None
    for den in (1, 10, 100, 1000, 10**4, 10**6):  # prefer a short rational that still passes
        short = sp.Rational(Fraction(int(good.p), int(good.q)).limit_denominator(den))
        if short >= good * (1 - sp.Rational(1, 10**6)) and exact_psd(M - short * W):
            return short
    return good


def _viscous_part(F: sp.Matrix, q, dq) -> tuple[sp.Matrix, sp.Matrix]:
    """F = Phi q' + rest, Phi constant: the terms c * dq_j of each F_i (c free of q and q')."""
    n = len(dq)
    Phi, rest = sp.zeros(n, n), sp.zeros(n, 1)
    states = set(q) | set(dq)
    for i in range(n):
        for term in sp.Add.make_args(sp.expand(F[i])):
            coeff, factors = term.as_coeff_mul()
            hits = [j for j, w in enumerate(dq) if term.has(w)]
            if len(hits) == 1 and sp.Mul(*[f for f in factors if f != dq[hits[0]]]).free_symbols.isdisjoint(states) \
                    and sum(1 for f in factors if f == dq[hits[0]]) == 1:
                Phi[i, hits[0]] += sp.simplify(term / dq[hits[0]])
            else:
                rest[i] += term
    return Phi, rest


def el_passivity(el: ELData, numeric, prop: str = "passive", delta: sp.Rational | None = None) -> PassivityResult:
    """Proposition 1 with H the total energy and y = Bᵀ q'."""
    q, dq = el.q, el.dq
    v = sp.Matrix(dq)
    u = sp.Matrix([sp.Symbol(f"_u{i}", real=True) for i in range(el.m)])
    y = sp.Matrix(el.B).T * v
    H = el.energy
    D_qdd = sp.Matrix(el.B) * u - sp.Matrix(el.C) * v - sp.Matrix(el.g) - sp.Matrix(el.R) * v - sp.Matrix(el.F)
    # Ḣ = ∂H/∂q · q' + q'ᵀ D q'' with D q'' from the motion equation (no D⁻¹ needed)
    Hdot = sum((sp.diff(H, s) * w for s, w in zip(q, dq)), sp.Integer(0)) + (v.T * D_qdd)[0, 0]
    dissipation = (v.T * sp.Matrix(el.R) * v)[0, 0] + (v.T * sp.Matrix(el.F))[0, 0]
    identity = sp.simplify(sp.expand(Hdot - (u.T * y)[0, 0] + dissipation))
    evidence = {"storage": format_expr(H), "output": format_matrix(y),
                "energy_balance": "dH/dt = u'y - (dq' R dq + dq' F(dq))", "identity_residual": format_expr(identity)}
    if identity != 0:
        return PassivityResult(None, f"the energy balance did not simplify to zero: {identity}", evidence)
    R = _sym(numeric(sp.Matrix(el.R)))
    friction = numeric((v.T * sp.Matrix(el.F))[0, 0])
    F = sp.Matrix(numeric(sp.Matrix(el.F)))
    Phi, rest = _viscous_part(F, q, dq)
    if Phi != sp.zeros(el.n, el.n):
        # viscous friction Phi q' (Eq. (74)'s linear part) dissipates q'ᵀ Phi q' exactly like
        # Rayleigh's R: fold it into R, so that OSP sees it (fv*dq friction gave no delta before);
        # the rest (Coulomb fc*sign(dq), ...) must have a non-negative power on its own
        R, friction = _sym(R + Phi), sp.expand((v.T * rest)[0, 0])
        evidence["viscous_friction"] = format_matrix(Phi)
    f_ok = nonnegative(friction)
    evidence["friction_power"] = format_expr(friction)
    if prop == "isp":
        return PassivityResult(False, "not input strictly passive with this storage: at dq = 0, "
                               "dH/dt - u'y + delta |u|^2 = delta |u|^2 > 0 for any delta > 0", evidence)
    W = sp.Matrix(el.B) * sp.Matrix(el.B).T
    if prop == "passive":
        psd = exact_psd(R)
        if psd and f_ok:
            return PassivityResult(True, "passive u -> B'dq with H = total energy: dH/dt = u'y - d, d >= 0 "
                                   "(R's symmetric part PSD, exact LDL'; friction power >= 0)", evidence)
        if psd is False and friction == 0:
            return PassivityResult(False, "R's symmetric part is not PSD: the plant generates energy", evidence)
        return PassivityResult(None, "could not prove the dissipation d(dq) >= 0", evidence)
    # OSP
    if delta is None:
        found = _largest_delta(R, W)
        if found is None:
            # no δ > 0 at all iff R ⪰ 0 has a null vector v with B'v ≠ 0 (exact nullspace)
            null_hits = exact_psd(R) and any(any(e != 0 for e in sp.Matrix(el.B).T * v) for v in R.nullspace())
            if friction == 0 and (null_hits or exact_psd(R) is False):
                return PassivityResult(False, "no delta > 0 with R - delta B B' PSD: no output strict passivity "
                                       "with this storage", evidence)
            return PassivityResult(None, "could not find delta > 0 with R - delta B B' PSD", evidence)
        delta = found
    evidence["delta"] = format_expr(delta)
    psd = exact_psd(R - delta * W)
    if psd and f_ok:
        return PassivityResult(True, f"output strictly passive with delta_o = {delta}: R - delta B B' PSD "
                               "(exact LDL'), friction power >= 0", evidence)
    if psd is False and friction == 0:
        return PassivityResult(False, f"R - {delta} B B' is not PSD: the OSP inequality fails for some dq", evidence)
    return PassivityResult(None, "could not prove the OSP inequality", evidence)


def affine_passivity(model: Model, storage: sp.Expr, prop: str, delta: sp.Rational | None) -> PassivityResult:
    """Passivity of dx/dt = f + G u, y = h with a given storage (checked symbolically)."""
    plant = model.plant
    x = sp.Matrix(plant.states)
    H = model.numeric(storage)
    grad = sp.Matrix([H]).jacobian(x)
    Lf = sp.simplify((grad * model.numeric(plant.f))[0, 0])
    LG = (grad * model.numeric(plant.G)).applyfunc(sp.simplify)
    h = model.numeric(plant.outputs)
    evidence = {"storage": format_expr(storage), "LfH": format_expr(Lf), "LgH": format_matrix(LG)}
    mismatch = (LG - h.T).applyfunc(sp.simplify)
    if mismatch != sp.zeros(1, plant.m) and not _nonzero_somewhere(mismatch, plant.states):
        return PassivityResult(None, "could not decide whether L_G H = h'", evidence)
    if mismatch != sp.zeros(1, plant.m):
        # dH/dt - u'y = L_f H + (L_G H - h') u: where the bracket is nonzero a large u makes it
        # positive, so the dissipation inequality fails for this storage
        return PassivityResult(False, "L_G H is not h': (L_G H - h') u can be made positive, so the dissipation "
                               "inequality fails for this storage", evidence)
    if prop == "isp":
        return PassivityResult(False, "no feedthrough: at a state with L_f H = 0 the ISP term delta |u|^2 "
                               "cannot be dissipated", evidence)
    d = -Lf
    if prop == "osp":
        if delta is None:
            return PassivityResult(None, "give the claim's delta for OSP with a control-affine plant", evidence)
        d = d - delta * (h.T * h)[0, 0]
    ok = nonnegative(d)
    if ok:
        return PassivityResult(True, f"dH/dt - u'y = L_f H{' + delta |y|^2' if prop == 'osp' else ''} <= 0 "
                               "term by term", evidence)
    return PassivityResult(None, f"could not prove {format_expr(d)} >= 0", evidence)


def _nonzero_somewhere(M: sp.MatrixBase, states) -> bool:
    """Proof that M is not identically zero: an exact nonzero value at some rational point."""
    from nlverify.exact.decide import decide_zero

    for k in range(1, 6):
        point = {x: sp.Rational(k * (i + 2), 7 + i) for i, x in enumerate(states)}
        for e in M:
            value = as_sympy(e).xreplace(point)
            if value.is_number and decide_zero(value) is False:
                return True
    return False


def lti_passivity(model: Model, prop: str, delta: sp.Rational | None) -> PassivityResult:
    """KYP for dx/dt = A x + B u, y = C x (no feedthrough)."""
    data = model.plant.structure
    A, B = sp.Matrix(model.numeric(data.A)), sp.Matrix(model.numeric(data.B))
    if data.C is None:
        return PassivityResult(None, "the plant has no output matrix C")
    C = sp.Matrix(model.numeric(data.C))
    n, m = A.rows, B.cols
    if C.rows != m:
        return PassivityResult(None, f"passivity needs as many outputs as inputs ({C.rows} vs {m})")
    if prop == "isp":
        return PassivityResult(False, "no feedthrough (D = 0): at x = 0 the ISP inequality 0 <= -delta |u|^2 fails")
    if not all(e.is_Rational for e in list(A) + list(B) + list(C)):
        return PassivityResult(None, "KYP check needs rational A, B, C")
    # P symmetric, P B = C' exactly: solve the linear equations over Q
    syms = {}
    P = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            s = sp.Symbol(f"p{i}{j}")
            syms[(i, j)] = s
            P[i, j] = P[j, i] = s
    unknowns = list(syms.values())
    eqs = list(P * B - C.T)
    sol = sp.linsolve(eqs, unknowns)
    if sol == sp.EmptySet:
        return PassivityResult(False, "no symmetric P with P B = C': by the positive-real lemma no quadratic storage "
                               "exists (for a minimal realization: not passive)")
    (values,) = sol
    Pgen = P.xreplace(dict(zip(unknowns, values)))
    free = sorted(Pgen.free_symbols, key=lambda s: s.name)
    dlt = sp.Integer(0) if prop == "passive" else delta
    if prop == "osp" and dlt is None:
        dlt = None
    evidence: dict = {"method": "KYP: P = P', P B = C' (exact), P > 0, (A'P + PA)/2 + delta C'C <= 0"}

    def kyp(Pm, d):
        return (A.T * Pm + Pm * A) / 2 + d * C.T * C

    if dlt is not None:
        # a diagonal entry of the KYP matrix that no free parameter touches and that is positive
        # refutes the inequality for every admissible P: no quadratic storage exists
        K = kyp(Pgen, dlt)
        for i in range(n):
            entry = sp.simplify(K[i, i])
            if entry.is_number and entry > 0:
                evidence["refuting_entry"] = f"KYP matrix [{i}, {i}] = {entry} > 0 for every P with P B = C'"
                return PassivityResult(False, f"no quadratic storage: the KYP matrix has the diagonal entry {entry} "
                                       "> 0 whatever P (for a minimal realization: the property fails)", evidence)
    if free:
        Pnum = _kyp_sdp(A, B, C, Pgen, free, 0 if dlt is None else float(dlt), prop == "osp" and dlt is None)
        if Pnum is None:
            return PassivityResult(None, "the SDP solver found no KYP certificate (inconclusive)", evidence)
        vals, d_found = Pnum
        if dlt is None:
            dlt = sp.Rational(Fraction(d_found * (1 - 1e-6)).limit_denominator(10**6))
        Pr = None
        # the optimum often sits on the boundary (a singular KYP matrix), where only the right
        # rational passes: try roundings from coarse (small denominators) to fine
        for den in (1, 2, 10, 100, 1000, 10**4, 10**6, 10**9):
            trial = Pgen.xreplace({s: sp.Rational(Fraction(float(v)).limit_denominator(den)) for s, v in zip(free, vals)})
            if exact_pd(trial) and exact_psd(-kyp(trial, dlt)):
                Pr = trial
                break
        if Pr is None:
            Pr = Pgen.xreplace({s: sp.Rational(Fraction(float(v)).limit_denominator(10**9)) for s, v in zip(free, vals)})
    else:
        Pr = Pgen
        if dlt is None:
            K0 = kyp(Pr, 0)
            dlt = _largest_delta(-K0, C.T * C)
            if dlt is None:
                return PassivityResult(None, "no delta > 0 found for OSP", evidence)
    evidence.update({"P": format_matrix(Pr), "delta": format_expr(dlt), "storage": "x' P x / 2"})
    pd, nsd = exact_pd(Pr), exact_psd(-kyp(Pr, dlt))
    if pd and nsd:
        what = "passive" if prop == "passive" else f"output strictly passive with delta_o = {dlt}"
        return PassivityResult(True, f"{what}: rational KYP certificate checked exactly (P > 0 and KYP matrix <= 0 "
                               "by exact LDL')", evidence)
    if not free and (pd is False or nsd is False) and prop == "passive":
        return PassivityResult(False, "the unique P with P B = C' fails P > 0 or the KYP inequality: no quadratic "
                               "storage (for a minimal realization: not passive)", evidence)
    return PassivityResult(None, "the rounded certificate did not pass the exact check (inconclusive)", evidence)


def _kyp_sdp(A, B, C, Pgen, free, delta: float, maximize_delta: bool):
    """Search the free parameters of P (a hint only; the caller checks exactly)."""
    import cvxpy as cp

    n = A.rows
    z = cp.Variable(len(free))
    d = cp.Variable() if maximize_delta else delta
    base = np.array(Pgen.xreplace({s: 0 for s in free}).evalf(), dtype=float)
    parts = [np.array(Pgen.diff(s).evalf(), dtype=float) for s in free]
    P = base + sum(z[i] * parts[i] for i in range(len(free)))
    Af, Cf = np.array(A.evalf(), dtype=float), np.array(C.evalf(), dtype=float)
    K = (Af.T @ P + P @ Af) / 2 + d * (Cf.T @ Cf)
    t1, t2 = cp.Variable(), cp.Variable()
    cons = [P - t1 * np.eye(n) >> 0, -K - t2 * np.eye(n) >> 0, t1 <= 1, t2 <= 1]
    if maximize_delta:
        cons.append(d <= 1e6)
    objective = cp.Maximize(t1 + t2 + (d if maximize_delta else 0))
    try:
        cp.Problem(objective, cons).solve(solver=cp.CLARABEL)
    except Exception:
        return None
    if z.value is None:
        return None
    return list(z.value), (float(d.value) if maximize_delta else delta)
