"""Relative degree (SISO) and vector relative degree, decoupling matrix and the law u = alpha + beta v.

Pure sympy, no I/O. r is the relative degree of y = h(x) about x0 when L_g L_f^k h == 0 near x0
for k < r - 1 and L_g L_f^(r-1) h (x0) != 0 (the seed's chain of Lie derivatives after Eq. (18);
Isidori, Sec. 4.1). With several outputs, the rows L_G L_f^(r_i - 1) h_i form the decoupling
matrix A(x); the law alpha = -A^-1 b, beta = A^-1 (b_i = L_f^(r_i) h_i; Eq. (26) for m = 1, with
the sign of ERRATA item 2) gives y_i^(r_i) = v_i. The computed-torque law, Eqs. (33)-(34), is the
case y = q.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from nlverify.theory.feedback_linearization.affine_system import AffineSystem, exact_constant
from nlverify.exact.decide import exact_rank
from nlverify.theory.feedback_linearization.lie import is_constant_field, lie_derivative, lie_derivative_row, tidy
from nlverify.theory.feedback_linearization.zero_test import ZeroTester, prove_identities

__all__ = ["RelativeDegree", "IOLinearization", "relative_degree", "io_linearization", "decoupling_law"]


@dataclass(frozen=True)
class RelativeDegree:
    """r with L_g L_f^k h == 0 near x0 for k < r-1 and L_g L_f^(r-1) h (x0) != 0."""

    value: int | None
    status: str  # "defined", "undefined at x0", "infinite", "undecided"
    derivatives: tuple[sp.Expr, ...]  # h, L_f h, ..., L_f^(r-1) h (as far as computed)
    gain: sp.ImmutableMatrix | None  # L_G L_f^(r-1) h, 1 x m
    note: str = ""


def relative_degree(system: AffineSystem, h: sp.Expr, tester: ZeroTester | None = None) -> RelativeDegree:
    """Relative degree of output h about x0 (Isidori, Sec. 4.1); n means no zero dynamics."""
    tester = tester or ZeroTester(system)
    x, f, G = system.states, system.f, system.G
    derivs = [tidy(h)]
    for k in range(system.n):
        row = lie_derivative_row(derivs[-1], G, x)
        if any(e != 0 and tester.zero_at_x0(e) is False for e in row):
            return RelativeDegree(k + 1, "defined", tuple(derivs), row,
                                  f"L_G L_f^{k} h is non-zero at x0")
        for e in row:
            if e == 0:
                continue
            zero, why = tester.identically_zero(e)
            if zero is False:
                return RelativeDegree(None, "undefined at x0", tuple(derivs), row, (
                    f"L_G L_f^{k} h = {list(row)} vanishes at x0 but not identically "
                    f"({why}): the relative degree is not defined at x0"))
            if zero is None:
                return RelativeDegree(None, "undecided", tuple(derivs), row,
                                      f"cannot decide whether L_G L_f^{k} h = {list(row)} vanishes near x0")
        derivs.append(lie_derivative(derivs[-1], f, x))
    return RelativeDegree(None, "infinite", tuple(derivs[:-1]), None,
                          f"L_G L_f^k h vanishes identically for k = 0..{system.n - 1}: the input never "
                          "reaches this output")


@dataclass(frozen=True)
class IOLinearization:
    """Vector relative degree, the decoupling matrix A(x) and the law u = alpha + beta v."""

    degrees: tuple[RelativeDegree, ...]
    decoupling: sp.ImmutableMatrix | None  # rows L_G L_f^(r_i - 1) h_i
    decoupling_rank_at_x0: int | None
    holds: bool | None
    note: str
    b: sp.ImmutableMatrix | None = None  # L_f^(r_i) h_i
    alpha: sp.ImmutableMatrix | None = None
    beta: sp.ImmutableMatrix | None = None
    proof: bool | None = None
    proof_note: str = ""

    @property
    def vector(self) -> tuple[int | None, ...]:
        return tuple(d.value for d in self.degrees)


def io_linearization(system: AffineSystem, outputs: Sequence[sp.Expr], tester: ZeroTester | None = None,
                     *, want_law: bool = True) -> IOLinearization:
    """Vector relative degree and decoupling matrix of y = h(x) (Isidori, Sec. 5.1).

    Input-output linearizable about x0 when every r_i is defined and A(x0) has full row rank; with
    as many outputs as inputs the law u = A^-1 (v - b) gives y_i^(r_i) = v_i (the computed-torque
    law of Eqs. (33)-(34) is this with y = q).
    """
    tester = tester or ZeroTester(system)
    degrees = tuple(relative_degree(system, h, tester) for h in outputs)
    bad = [i for i, d in enumerate(degrees) if d.value is None]
    if bad:
        undecided = any(degrees[i].status == "undecided" for i in bad)
        note = "; ".join(f"output {i + 1}: {degrees[i].note}" for i in bad)
        return IOLinearization(degrees, None, None, None if undecided else False, note)
    A = sp.ImmutableMatrix.vstack(*[d.gain for d in degrees])
    rank = exact_rank(sp.Matrix(system.at_x0(A)).applyfunc(exact_constant))
    p = len(outputs)
    b = sp.ImmutableMatrix([lie_derivative(d.derivatives[-1], system.f, system.states) for d in degrees])
    if rank is None:
        return IOLinearization(degrees, A, None, None, "cannot decide the rank of the decoupling matrix at x0", b)
    if rank < p:
        return IOLinearization(degrees, A, rank, False,
                               f"the decoupling matrix has rank {rank} < {p} at x0", b)
    note = f"vector relative degree {tuple(d.value for d in degrees)}; decoupling matrix has full rank {p} at x0"
    if not want_law:
        return IOLinearization(degrees, A, rank, True, note, b)
    alpha, beta, why = decoupling_law(system, A, b)
    if alpha is None:
        return IOLinearization(degrees, A, rank, True, note, b, proof_note=why)
    proof, proof_note = _prove_io(system, degrees, A, b, alpha, beta, tester)
    return IOLinearization(degrees, A, rank, True, note, b, alpha, beta, proof, proof_note)


def decoupling_law(system: AffineSystem, A: sp.ImmutableMatrix, b: sp.ImmutableMatrix):
    """alpha = -A^-1 b, beta = A^-1, when the inverse is cheap: constant A, or m <= 3.

    A state-dependent A is inverted with the parameter values substituted: the multivariate gcds
    of ``cancel`` over the symbolic parameters cost seconds on the two-link arm, for a law that
    is only claimed at these values anyway.
    """
    m = A.rows
    constant = is_constant_field(sp.Matrix(A.reshape(A.rows * A.cols, 1)), system.states)
    if not constant and m > 3:
        return None, None, (f"the {m}x{m} decoupling matrix depends on the state; its symbolic inverse "
                            "is not formed (the law is u = A(x)^-1 (v - b(x)))")
    if not constant:
        A = sp.ImmutableMatrix(system.numeric(A)).applyfunc(tidy)
        b = sp.ImmutableMatrix(system.numeric(b)).applyfunc(tidy)
    if A.rows < A.cols:  # more inputs than outputs: beta = A^T (A A^T)^-1, a right inverse
        At = sp.Matrix(A).T
        inv = sp.ImmutableMatrix((At * sp.Matrix(_inverse(sp.ImmutableMatrix((sp.Matrix(A) * At)
                                                                       .applyfunc(tidy)), constant)))
                                 .applyfunc(tidy))
    else:
        inv = _inverse(A, constant)
    alpha = (-inv * sp.Matrix(b)).applyfunc(tidy)
    return sp.ImmutableMatrix(alpha), sp.ImmutableMatrix(inv), ""


@lru_cache(maxsize=64)
def _inverse(A: sp.ImmutableMatrix, constant: bool) -> sp.ImmutableMatrix:
    """A^-1 without sympy's invertibility re-check (the rank at x0 was decided exactly before).

    Constant: exact LU. Small symbolic: adjugate / determinant (Berkowitz, division free), each
    entry put through ``cancel``; the caller proves A A^-1 = I identically afterwards.
    """
    A = sp.Matrix(A)
    if A.is_diagonal():
        return sp.ImmutableMatrix(sp.diag(*[tidy(1 / A[i, i]) for i in range(A.rows)]))
    if constant:
        return sp.ImmutableMatrix(A.inv(method="LU").applyfunc(tidy))
    det = tidy(A.det(method="berkowitz"))
    return sp.ImmutableMatrix((A.adjugate(method="berkowitz") / det).applyfunc(tidy))


def _prove_io(system, degrees, A, b, alpha, beta, tester) -> tuple[bool | None, str]:
    """y_i^(r_i) = b_i + A_i (alpha + beta v) = v_i: b + A alpha = 0 and A beta = I, identically."""
    m = A.rows
    residuals = list(sp.Matrix(b) + sp.Matrix(A) * sp.Matrix(alpha))
    residuals += list(sp.Matrix(A) * sp.Matrix(beta) - sp.eye(m))
    return prove_identities(residuals, tester, "y_i^(r_i) = v_i")
