"""A Lyapunov certificate for a feedback-linearized closed loop: exact in z, stated back in x.

Pure sympy, no I/O. The plant dx/dt = f(x) + G(x) u (Eq. (14)) is feedback linearizable
(Theorem 1; several inputs: one chain per input): z = S(x) (Eq. (21)), u = alpha + beta v
(Eq. (26), sign of ERRATA item 2; beta = A(x)^-1 for the decoupling matrix A) gives the Brunovsky
form dz/dt = A_c z + B_c v (Eq. (17)). When the spec's controller is

    u = alpha(x) - beta(x) K S(x)                        (v = -K z, K a constant m x n matrix)

(proven as an identity, so the certificate is about the controller actually written), the loop in z
is dz/dt = (A_c - B_c K) z exactly. Then:

1. A_cl = A_c - B_c K is decided Hurwitz exactly (Routh-Hurwitz);
2. A_cl^T P + P A_cl = -Q (Q = I) is solved exactly over QQ (the seed's Lyapunov equation for a
   linear loop), and P > 0 is proven by exact LDL^T: V(z) = z^T P z is positive definite,
   radially unbounded, dV/dt = -z^T z: the origin of the z-loop is GAS;
3. in x, V(x) = S(x)^T P S(x). GAS in x needs S to be a global diffeomorphism. Proven here when
   S is *triangular*: an ordering of the states with z_i depending on x_s(1..i) only and
   dz_i/dx_s(i) a non-zero constant, every z_i real-analytic on R^n (``analytic_on_rn``).
   Then z_i = c_i x_s(i) + r_i(x_s(1..i-1)), so S is a bijection of R^n with the smooth inverse
   x_s(i) = (z_i - r_i) / c_i (Example 1: z1 = x1, z2 = x2, z3 is affine in x3 with coefficient
   k/I, z4 in x4 with coefficient k/I). With f, G, u and S real-analytic on R^n (entire functions,
   and quotients by a denominator proven never zero, such as the inertia determinant of a
   two-link arm), identities proven near x0 hold on all of R^n (identity theorem on a connected
   set). Otherwise dS(x0) of rank n only gives a local diffeomorphism: LAS in x, and GAS stays
   undecided.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.exact.ldl import positive_definite
from nlverify.theory.feedback_linearization.affine_system import AffineSystem, exact_constant, jacobian_at_x0
from nlverify.interval.hurwitz import routh_hurwitz
from nlverify.theory.feedback_linearization.conditions import feedback_linearization
from nlverify.theory.feedback_linearization.lie import tidy
from nlverify.theory.feedback_linearization.zero_test import ZeroTester, decide_constant

__all__ = ["LinearizedCertificate", "linearized_certificate", "triangular_diffeomorphism", "lyapunov_matrix",
           "is_entire", "analytic_on_rn", "nonvanishing", "brunovsky_closed_loop"]

_ENTIRE_FUNCTIONS = (sp.sin, sp.cos, sp.exp, sp.sinh, sp.cosh)


@dataclass(frozen=True)
class LinearizedCertificate:
    """What was established. ``in_z`` / ``in_x``: "GAS", "LAS", "not AS" or None (undecided)."""

    in_z: str | None
    in_x: str | None
    summary: str
    reason: str | None = None
    z: sp.ImmutableMatrix | None = None
    alpha: sp.ImmutableMatrix | None = None  # m x 1
    beta: sp.ImmutableMatrix | None = None   # m x m
    K: sp.ImmutableMatrix | None = None
    controller_identity: str = ""
    z_dynamics: str = ""
    A_cl: sp.ImmutableMatrix | None = None
    hurwitz: str = ""
    P: sp.ImmutableMatrix | None = None
    P_positive: str = ""
    V_x: sp.Expr | None = None
    diffeomorphism: str = ""
    linearization_note: str = ""


def is_entire(expr: sp.Expr) -> bool:
    """Built from symbols, numbers, +, *, non-negative integer powers and sin, cos, exp, sinh, cosh."""
    return analytic_on_rn(expr, divisions=False)


def analytic_on_rn(expr: sp.Expr, *, divisions: bool = True) -> bool:
    """A sufficient test for "real-analytic on all of R^n": entire functions, and (``divisions``)
    quotients by a denominator proven never to vanish (``nonvanishing``), e.g. det D(q) of an arm."""
    expr = as_sympy(expr)
    if expr.is_Symbol:
        return True
    if expr.is_number:
        return bool(expr.is_finite)
    if expr.is_Add or expr.is_Mul:
        return all(analytic_on_rn(a, divisions=divisions) for a in expr.args)
    if expr.is_Pow:
        base, p = expr.args
        if not p.is_Integer:
            return False
        if p >= 0:
            return analytic_on_rn(base, divisions=divisions)
        return divisions and analytic_on_rn(base, divisions=False) and nonvanishing(base)
    if isinstance(expr, _ENTIRE_FUNCTIONS):
        return analytic_on_rn(expr.args[0], divisions=divisions)
    return False


def nonvanishing(d: sp.Expr) -> bool:
    """d(x) != 0 for every x in R^n, proven exactly; False when not proven.

    Handled: a non-zero constant, and a polynomial in cos(theta) of one state theta only (the
    inertia determinant of a two-link arm): as a polynomial P(c) it has no real root in [-1, 1]
    (exact root count, Sturm), so d never vanishes.
    """
    d = as_sympy(d)
    if d.is_number:
        return decide_constant(d) is False
    trig = [a for a in d.atoms(sp.cos, sp.sin)]
    if len(trig) != 1 or not isinstance(trig[0], sp.cos) or not trig[0].args[0].is_Symbol:
        return False
    c = sp.Dummy("c")
    poly_expr = d.xreplace({trig[0]: c})
    if poly_expr.free_symbols != {c}:
        return False
    try:
        P = sp.Poly(sp.expand(poly_expr), c)
    except sp.PolynomialError:
        return False
    if not all(k.is_Rational for k in P.all_coeffs()) or P.is_zero:
        return False
    return P.count_roots(-1, 1) == 0


def triangular_diffeomorphism(z: Sequence[sp.Expr], states: Sequence[sp.Symbol]) -> tuple[bool, str]:
    """Prove z = S(x) a global diffeomorphism of R^n by a triangular structure (see the module text).

    Greedy: at step i, a not yet used state must appear in z_i with a non-zero constant partial,
    and z_i may depend on no other unused state. The order found is reported.
    """
    if not all(analytic_on_rn(e) for e in z):
        return False, ("S(x) is not proven analytic on all of R^n (a division by a function that may "
                       "vanish, a root, log, ...)")
    used: list[sp.Symbol] = []
    steps = []
    for i, zi in enumerate(z):
        new = [x for x in states if x not in used and zi.has(x)]
        if len(new) != 1:
            return False, (f"z{i + 1} = {zi} depends on {len(new)} states not used by z1..z{i} "
                           "(a triangular structure needs exactly one)")
        (x,) = new
        c = tidy(sp.diff(zi, x))
        if not c.is_number or c == 0:
            return False, f"dz{i + 1}/d{x} = {c} is not a non-zero constant: z{i + 1} is not affine in {x}"
        used.append(x)
        rest = f" + r{i + 1}({', '.join(s.name for s in used[:-1])})" if i else " + r1"
        steps.append(f"z{i + 1} = {'' if c == 1 else f'{c}*'}{x}{rest}")
    return True, ("global diffeomorphism of R^n: S is triangular with non-zero constant diagonal "
                  f"({'; '.join(steps)}), so x is recovered one coordinate at a time, x_i = (z_i - r_i) / c_i, "
                  "a smooth inverse defined on all of R^n")


def lyapunov_matrix(A: sp.MatrixBase, Q: sp.MatrixBase | None = None) -> sp.ImmutableMatrix | None:
    """The exact symmetric P with A^T P + P A = -Q (unique when A is Hurwitz); None if unsolvable."""
    n = A.rows
    Q = sp.eye(n) if Q is None else sp.Matrix(Q)
    unknowns = {}
    P = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            s = sp.Dummy(f"p{i}{j}")
            unknowns[(i, j)] = s
            P[i, j] = P[j, i] = s
    equations = A.T * P + P * A + Q
    eqs = [equations[i, j] for i in range(n) for j in range(i, n)]
    solution = sp.linsolve(eqs, list(unknowns.values()))
    if not solution:
        return None
    (values,) = solution
    if any(v.free_symbols for v in values):
        return None  # not unique: A is not Hurwitz (A and -A^T share an eigenvalue)
    sub = dict(zip(unknowns.values(), values))
    return sp.ImmutableMatrix(P.xreplace(sub))


def brunovsky_closed_loop(degrees: Sequence[int], K: sp.MatrixBase) -> sp.Matrix:
    """A_c - B_c K for the Brunovsky form (17) with chains of lengths ``degrees`` (one per input).

    A_c shifts within each chain (z_i,j' = z_i,(j+1)); B_c puts v_i at the end of chain i.
    """
    n = sum(degrees)
    A = sp.zeros(n, n)
    B = sp.zeros(n, len(degrees))
    start = 0
    for i, r in enumerate(degrees):
        for j in range(r - 1):
            A[start + j, start + j + 1] = 1
        B[start + r - 1, i] = 1
        start += r
    return A - B * sp.Matrix(K)


def linearized_certificate(system: AffineSystem, u: sp.MatrixBase | sp.Expr, closed_f: sp.MatrixBase,
                           outputs: Sequence[sp.Expr] | None = None) -> LinearizedCertificate:
    """Build and prove the certificate for the loop u(x) on ``system`` (``closed_f`` = f + g u)."""
    n, x = system.n, system.states
    lin = feedback_linearization(system, outputs)
    if lin.holds is not True or lin.z is None or lin.alpha is None:
        return LinearizedCertificate(None, None,
                                     "the plant's linearizing feedback was not established: " + lin.summary,
                                     lin.reason or lin.output_note or lin.brunovsky_note or "no z, alpha, beta",
                                     linearization_note=lin.summary)
    if lin.brunovsky is not True or lin.jacobian_rank_at_x0 != n:
        return LinearizedCertificate(None, None, "the Brunovsky form of the linearized plant was not proven",
                                     lin.brunovsky_note, z=lin.z, linearization_note=lin.summary)
    degrees = list(lin.degrees)
    if len(degrees) != system.m or sum(degrees) != n or lin.decoupling is None or \
            lin.decoupling.shape != (system.m, system.m):
        return LinearizedCertificate(None, None, "the linearizing outputs do not give one chain per input",
                                     f"chain lengths {degrees} for {system.m} inputs (an input that adds "
                                     "nothing has no chain); only square decoupling is handled",
                                     z=lin.z, linearization_note=lin.summary)
    z = [tidy(e) for e in lin.z]
    if any(exact_constant(system.at_x0(e)) != 0 for e in z):
        return LinearizedCertificate(None, None, "S(x0) != 0", f"z(x0) = {[system.at_x0(e) for e in z]}",
                                     linearization_note=lin.summary)
    alpha, beta = sp.Matrix(lin.alpha), sp.Matrix(lin.beta)
    base = dict(z=sp.ImmutableMatrix(z), alpha=sp.ImmutableMatrix(alpha), beta=sp.ImmutableMatrix(beta),
                linearization_note=lin.summary)
    tester = ZeroTester(system)
    # K from the controller: v = A(x) (u - alpha) (A = beta^-1, the decoupling matrix L_G L_f^(r_i-1) h_i)
    # must be -K z; read K off the gradients at x0 (dv/dx(x0) = -K dS/dx(x0)), then prove
    # u = alpha - beta K S(x) identically.
    u = sp.Matrix(u) if isinstance(u, sp.MatrixBase) else sp.Matrix([u])
    v = sp.Matrix(lin.decoupling) * (u - alpha)
    grad_v = jacobian_at_x0(system, list(v))
    dS = jacobian_at_x0(system, z)
    K = sp.ImmutableMatrix((-grad_v * dS.inv()).applyfunc(exact_constant))
    if not all(k.is_Rational for k in K):
        return LinearizedCertificate(None, None, "the outer-loop gain K is not rational", f"K = {K.tolist()}",
                                     K=K, **base)
    residuals = list(u - (alpha - beta * sp.Matrix(K) * sp.Matrix(z)))
    for residual in residuals:
        zero, why = tester.identically_zero(residual)
        if zero is not True:
            what = "proven not identically zero" if zero is False else "not proven zero"
            return LinearizedCertificate(
                None, None, "the controller is not the linearizing law u = alpha - beta K z",
                f"u - (alpha - beta K S(x)) is {what} ({why}) for the K read off at x0, K = {K.tolist()}; the "
                "z-loop is not the linear one, so no certificate in z",
                K=K, controller_identity=f"u - (alpha - beta K S(x)) {what}: {why}", **base)
    identity = (f"u - (alpha - beta*K*S(x)) == 0 proven symbolically ({len(residuals)} "
                f"identit{'y' if len(residuals) == 1 else 'ies'}, at the parameter values)")
    A_cl = brunovsky_closed_loop(degrees, K)
    # the closed loop itself, directly: dS/dx * F(x) = A_cl S(x)
    Jz = sp.Matrix([[sp.diff(e, xj) for xj in x] for e in z])
    direct = list(Jz * sp.Matrix(closed_f) - A_cl * sp.Matrix(z))
    proven = all(tester.identically_zero(e)[0] is True for e in direct)
    z_note = ("dS/dx(x) F(x) - (A_c - B_c K) S(x) == 0 proven for the spec's closed loop F" if proven else
              "from the Brunovsky proof (17) and the controller identity (the direct check did not simplify)")
    hurwitz, hwhy = routh_hurwitz(A_cl)
    base.update(K=K, controller_identity=identity, z_dynamics=z_note, A_cl=sp.ImmutableMatrix(A_cl),
                hurwitz=hwhy)
    if hurwitz is None:
        return LinearizedCertificate(None, None, "could not decide whether A_c - B_c K is Hurwitz", hwhy, **base)
    if not hurwitz:
        # the z-loop is linear and not Hurwitz: not asymptotically stable; S is a local
        # diffeomorphism at x0 (rank n), so neither is the x-loop
        return LinearizedCertificate("not AS", "not AS", "A_c - B_c K is not Hurwitz: the loop is not "
                                     "asymptotically stable, in z nor in x", hwhy, **base)
    P = lyapunov_matrix(A_cl)
    if P is None:
        return LinearizedCertificate(None, None, "the Lyapunov equation has no unique solution", "", **base)
    decision = positive_definite(P)
    pd, pwhy = decision.holds is True, decision.reason
    base.update(P=P, P_positive=pwhy)
    if not pd:  # cannot happen for a Hurwitz A_cl; kept as a guard, never a pass
        return LinearizedCertificate(None, None, "P is not positive definite", pwhy, **base)
    V = tidy((sp.Matrix(z).T * sp.Matrix(P) * sp.Matrix(z))[0, 0])
    base.update(V_x=V)
    analytic = all(analytic_on_rn(system.numeric(e))
                   for e in list(closed_f) + list(system.f) + list(system.G) + list(u))
    global_s, dwhy = triangular_diffeomorphism([system.numeric(e) for e in z], x)
    if global_s and analytic and not proven:
        # the global argument uses dS/dx F = A_cl S on R^n; the fallback (Brunovsky proof and
        # controller identity) goes through alpha and beta, which may be singular away from x0
        analytic = False
    if global_s and analytic:
        base.update(diffeomorphism=dwhy + "; f, G, u are real-analytic on R^n, so the identities proven near "
                    "x0 hold on all of R^n")
        return LinearizedCertificate("GAS", "GAS", "GAS in z (V = z^T P z, dV/dt = -|z|^2) and, S being a "
                                     "global diffeomorphism, GAS in x with V(x) = S(x)^T P S(x)", None, **base)
    if global_s:
        why = ("f, G or u is not proven real-analytic on all of R^n (a division by a function that may "
               "vanish, a root, ...), so the z-dynamics are proven near x0 only" if proven else
               "the z-dynamics were not proven directly on the closed loop, only near x0 through alpha and beta")
        base.update(diffeomorphism=dwhy + "; but " + why)
        return LinearizedCertificate("GAS", "LAS", "GAS in z; in x only LAS (" + why + ")",
                                     "GAS in x not proven: " + why, **base)
    base.update(diffeomorphism=f"dS(x0) has rank {n}: a local diffeomorphism at x0 only ({dwhy})")
    return LinearizedCertificate("GAS", "LAS", "GAS in z; in x only LAS (S is a local diffeomorphism at x0; "
                                 "global injectivity not proven)",
                                 "S(x) was not proven a global diffeomorphism: " + dwhy, **base)
