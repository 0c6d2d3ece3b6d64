"""Linear-systems facts of the seed's section "Linear Time-Invariant Systems", Eqs. (6)-(13), exactly.

Pure sympy on constant matrices (parameters already substituted). Nothing here computes an
eigenvalue in floating point:

- The eigenvalues of A are represented by the irreducible factors over QQ of its characteristic
  polynomial. Whether a factor has a root in the closed right half-plane Re s >= 0 is decided
  by the Routh-Hurwitz criterion on that factor (exact for rational coefficients).
- The PBH rank of [sI - A, B] at an algebraic eigenvalue (a root of the irreducible factor p) is
  computed by Gaussian elimination in the field QQ[s]/(p). All roots of an irreducible p are
  Galois conjugates and the matrix is rational, so the rank is the same at every root of p:
  one elimination decides it for all of them.
- Kalman ranks are exact ranks over QQ (``exact.decide.exact_rank``).
- The separation principle is the polynomial identity
  det(sI - M13) = det(sI - A + BK) det(sI - A + LC), checked coefficient by coefficient, with
  M13 = [[A - BK, BK], [0, A - LC]] the composite matrix of Eq. (13).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.exact.decide import decide_positive, decide_zero, exact_rank, hurwitz_coefficients

__all__ = [
    "S",
    "Mode",
    "float_roots",
    "root_signs",
    "MAX_SIGN_DEGREE",
    "PBHResult",
    "rational_matrix",
    "charpoly",
    "pbh_stabilizable",
    "pbh_detectable",
    "rank_at_roots",
    "controllability_matrix",
    "observability_matrix",
    "kalman_controllable",
    "kalman_observable",
    "uncontrollable_charpoly",
    "composite_matrix",
    "observer_error_transform",
    "SeparationResult",
    "separation",
]

#: The Laplace variable of characteristic polynomials (never a spec name: evidence prints coefficients).
S = sp.Dummy("s")


def rational_matrix(matrix: sp.MatrixBase) -> sp.Matrix | None:
    """``matrix`` with every entry a sympy Rational, or None when some entry is not rational."""
    m = sp.Matrix(matrix)
    if all(as_sympy(e).is_Rational for e in m):
        return m
    return None


def charpoly(matrix: sp.MatrixBase) -> sp.Poly:
    """det(sI - M) as a polynomial in ``S`` (over QQ when M is rational)."""
    m = sp.Matrix(matrix)
    if m.rows == 0:
        return sp.Poly(1, S, domain=sp.QQ)
    rational = rational_matrix(m)
    if rational is not None:
        from sympy.polys.matrices import DomainMatrix

        coeffs = DomainMatrix.from_Matrix(rational).convert_to(sp.QQ).charpoly()
        return sp.Poly([sp.QQ.to_sympy(c) for c in coeffs], S, domain=sp.QQ)
    return sp.Poly(m.charpoly(S).as_expr(), S)


@dataclass(frozen=True)
class Mode:
    """The eigenvalues of A that are the roots of one irreducible factor of its char. polynomial.

    ``unstable`` says the factor has a root with Re s >= 0 (it is not Hurwitz); ``rank`` is the
    PBH rank at its roots and ``deficient`` whether that rank is below n.
    """

    factor: sp.Poly
    multiplicity: int
    unstable: bool
    rank: int
    deficient: bool
    signs: tuple[int, int, int] | None = None  # roots with Re < 0, Re = 0, Re > 0 (if computed)

    def coefficients(self) -> list[str]:
        """The factor's coefficients, leading first, as exact strings."""
        return [str(c) for c in self.factor.all_coeffs()]

    def roots_float(self) -> list[str]:
        """Its roots in floating point, for reading only (the decisions above are exact)."""
        return float_roots(self.factor)


#: Above this degree the per-root sign count is skipped (complex root isolation grows fast); the
#: decision never needs it — it is evidence, and a cross-check of the Routh-Hurwitz verdict.
MAX_SIGN_DEGREE = 12


def root_signs(p: sp.Poly) -> tuple[int, int, int] | None:
    """(number of roots with Re < 0, Re = 0, Re > 0) of an irreducible rational polynomial, exactly.

    Roots on the imaginary axis are the common real roots w of Re p(iw) and Im p(iw) (counted by
    Sturm sequences on their gcd); every other root is refined by sympy's exact root isolation
    (``CRootOf.eval_rational`` is within the requested distance of the true value) until the sign
    of its real part is certain. None when the degree is above ``MAX_SIGN_DEGREE`` or the
    refinement runs out of budget.
    """
    p = sp.Poly(p, S, domain=sp.QQ)
    d = p.degree()
    if d < 1:
        return 0, 0, 0
    coeffs = p.all_coeffs()
    if d == 1:
        root = -coeffs[1] / coeffs[0]
        return (int(bool(root < 0)), int(bool(root == 0)), int(bool(root > 0)))
    regular = _routh_sign_changes(coeffs)
    if regular is not None:
        return d - regular, 0, regular
    if d > MAX_SIGN_DEGREE:
        return None
    w = sp.Dummy("w", real=True)
    image = sp.expand(p.as_expr().xreplace({S: sp.I * w}))
    real_part, imag_part = (sp.Poly(part, w, domain=sp.QQ) for part in image.as_real_imag())
    common = sp.gcd(real_part, imag_part)
    axis = 0 if common.degree() < 1 else common.sqf_part().count_roots()
    roots = p.all_roots(radicals=False)
    tol = sp.Rational(1, 10**6)
    for _ in range(6):
        negative = positive = undecided = 0
        for root in roots:
            if not isinstance(root, sp.CRootOf):  # sympy gave it in closed form (2*I, sqrt(3)): exact
                real = sp.re(root)
                zero = decide_zero(real)
                if zero is None:
                    return None
                if zero:
                    undecided += 1
                elif decide_positive(real):
                    positive += 1
                else:
                    negative += 1
                continue
            re_approx = sp.re(root.eval_rational(tol, tol))
            if re_approx > tol:
                positive += 1
            elif re_approx < -tol:
                negative += 1
            else:
                undecided += 1
        if undecided == axis:
            return negative, axis, positive
        tol = tol**2
    return None


def _routh_sign_changes(coeffs: list) -> int | None:
    """Sign changes in the first column of the Routh array of a rational polynomial (leading
    coefficient first), or None in a singular case (a zero in the first column).

    In the regular case no root lies on the imaginary axis and the number of sign changes is the
    number of roots in Re s > 0 (Routh's theorem).
    """
    a = [sp.Rational(c) for c in coeffs]
    upper, lower = a[0::2], a[1::2]
    first = [upper[0]]
    while lower:
        if lower[0] == 0:
            return None
        first.append(lower[0])
        lower_padded = lower + [sp.Integer(0)] * (len(upper) - len(lower))
        nxt = [(lower_padded[0] * upper[j + 1] - upper[0] * lower_padded[j + 1]) / lower_padded[0]
               for j in range(len(upper) - 1)]
        upper, lower = lower, nxt
        while lower and all(c == 0 for c in lower) and len(first) < len(a):  # a zero row: singular
            return None
    if len(first) != len(a):
        return None
    return sum(1 for x, y in zip(first, first[1:]) if (x > 0) != (y > 0))


def float_roots(poly: sp.Poly) -> list[str]:
    """The roots of ``poly`` in floating point, as text, for reading only; [] if they do not converge."""
    try:
        roots = poly.nroots(n=12, maxsteps=200)
    except Exception:  # a reading aid must never turn a decided claim into an error
        return []
    out = []
    for r in roots:
        z = complex(r)
        out.append(f"{z.real:.6g}{z.imag:+.6g}j" if z.imag else f"{z.real:.6g}")
    return out


@dataclass(frozen=True)
class PBHResult:
    """The PBH test's answer: does rank [sI - A, B] = n hold at every eigenvalue with Re s >= 0?"""

    holds: bool | None
    modes: tuple[Mode, ...]
    reason: str

    @property
    def unstable_modes(self) -> tuple[Mode, ...]:
        return tuple(m for m in self.modes if m.unstable)

    @property
    def bad_modes(self) -> tuple[Mode, ...]:
        """The modes that break the property: unstable and rank-deficient."""
        return tuple(m for m in self.modes if m.unstable and m.deficient)


def _reduce(poly: sp.Poly, p: sp.Poly) -> sp.Poly:
    return poly.rem(p)


def rank_at_roots(matrix_in_s: sp.Matrix, p: sp.Poly) -> int:
    """Rank of the polynomial matrix M(s) at the roots of the irreducible ``p``, exactly.

    Gaussian elimination over the field QQ[s]/(p): an entry is zero at a root of p exactly when
    p divides it (p irreducible), and a non-zero entry is inverted modulo p.
    """
    rows, cols = matrix_in_s.shape
    work = [[_reduce(sp.Poly(matrix_in_s[i, j], S, domain=sp.QQ), p) for j in range(cols)]
            for i in range(rows)]
    rank = 0
    row = 0
    for col in range(cols):
        pivot = next((i for i in range(row, rows) if not work[i][col].is_zero), None)
        if pivot is None:
            continue
        work[row], work[pivot] = work[pivot], work[row]
        inverse = work[row][col].invert(p)
        for i in range(row + 1, rows):
            if work[i][col].is_zero:
                continue
            factor = _reduce(work[i][col] * inverse, p)
            work[i] = [_reduce(work[i][j] - factor * work[row][j], p) for j in range(cols)]
        row += 1
        rank += 1
        if row == rows:
            break
    return rank


def pbh_stabilizable(A: sp.MatrixBase, B: sp.MatrixBase) -> PBHResult:
    """(A, B) stabilizable: rank [sI - A, B] = n at every eigenvalue s of A with Re s >= 0.

    Exact for rational A and B; other entries (sqrt(2), pi) give an undecided answer.
    """
    A_q, B_q = rational_matrix(A), rational_matrix(B)
    if A_q is None or B_q is None:
        return PBHResult(None, (), "the matrices have non-rational entries; the exact PBH test needs "
                                   "rational numbers (use the 'hurwitz' and Kalman-rank claims instead)")
    n = A_q.rows
    pencil = sp.Matrix.hstack(S * sp.eye(n) - A_q, B_q)
    _, factors = charpoly(A_q).factor_list()
    modes = []
    for factor, multiplicity in factors:
        factor = sp.Poly(factor.monic(), S, domain=sp.QQ)
        hurwitz, _ = hurwitz_coefficients(factor.all_coeffs())
        # rational coefficients: the Hurwitz determinants are rationals, so this is decided
        assert hurwitz is not None
        rank = rank_at_roots(pencil, factor)
        signs = root_signs(factor) if not hurwitz else (factor.degree(), 0, 0)
        if signs is not None and (signs[1] + signs[2] > 0) != (not hurwitz):
            # two exact methods disagree: report it, decide nothing
            return PBHResult(None, tuple(modes), f"internal inconsistency on the factor {factor.as_expr()}: "
                                                 "Routh-Hurwitz and root isolation disagree; please report this")
        modes.append(Mode(factor, multiplicity, unstable=not hurwitz, rank=rank, deficient=rank < n,
                          signs=signs))
    result = PBHResult(True, tuple(modes), "")
    bad = result.bad_modes
    if bad:
        return PBHResult(False, tuple(modes), f"{len(bad)} factor(s) of the characteristic polynomial have "
                                              "a root with Re s >= 0 at which the PBH rank drops")
    return PBHResult(True, tuple(modes), "the PBH rank is full at every eigenvalue with Re s >= 0")


def pbh_detectable(A: sp.MatrixBase, C: sp.MatrixBase) -> PBHResult:
    """(A, C) detectable: rank [sI - A; C] = n at every eigenvalue with Re s >= 0 (dual of PBH)."""
    return pbh_stabilizable(sp.Matrix(A).T, sp.Matrix(C).T)


def controllability_matrix(A: sp.MatrixBase, B: sp.MatrixBase) -> sp.Matrix:
    """[B, AB, ..., A^(n-1) B]."""
    A, B = sp.Matrix(A), sp.Matrix(B)
    blocks, block = [], B
    for _ in range(A.rows):
        blocks.append(block)
        block = A * block
    return sp.Matrix.hstack(*blocks)


def observability_matrix(A: sp.MatrixBase, C: sp.MatrixBase) -> sp.Matrix:
    """[C; CA; ...; C A^(n-1)]."""
    return controllability_matrix(sp.Matrix(A).T, sp.Matrix(C).T).T


def kalman_controllable(A: sp.MatrixBase, B: sp.MatrixBase) -> tuple[bool | None, int | None]:
    """Kalman rank test, exactly: (is rank [B, AB, ...] = n, that rank)."""
    rank = exact_rank(controllability_matrix(A, B))
    return (None if rank is None else rank == sp.Matrix(A).rows), rank


def kalman_observable(A: sp.MatrixBase, C: sp.MatrixBase) -> tuple[bool | None, int | None]:
    return kalman_controllable(sp.Matrix(A).T, sp.Matrix(C).T)


def uncontrollable_charpoly(A: sp.MatrixBase, B: sp.MatrixBase) -> sp.Poly:
    """The characteristic polynomial of the uncontrollable part (Kalman decomposition), over QQ.

    An independent route to the same facts as PBH: with T = [basis of the controllable subspace,
    completion], T^-1 A T = [[A11, A12], [0, A22]] and the uncontrollable modes are spec(A22).
    Used to cross-check the PBH test.
    """
    A_q, B_q = rational_matrix(A), rational_matrix(B)
    if A_q is None or B_q is None:
        raise ValueError("uncontrollable_charpoly needs rational matrices")
    n = A_q.rows
    basis = controllability_matrix(A_q, B_q).columnspace()
    r = len(basis)
    if r == n:
        return sp.Poly(1, S, domain=sp.QQ)
    columns = list(basis)
    for e in sp.eye(n).columnspace():
        if sp.Matrix.hstack(*columns, e).rank() > len(columns):
            columns.append(e)
    T = sp.Matrix.hstack(*columns)
    transformed = T.inv() * A_q * T
    return charpoly(transformed[r:, r:])


def composite_matrix(A, B, C, K, L) -> sp.Matrix:
    """M13 = [[A - BK, BK], [0, A - LC]], the matrix of Eq. (13) in (x, x_tilde)."""
    A, B, C, K, L = (sp.Matrix(M) for M in (A, B, C, K, L))
    n = A.rows
    return sp.Matrix(sp.BlockMatrix([[A - B * K, B * K], [sp.zeros(n, n), A - L * C]]).as_explicit())


def observer_error_transform(n: int) -> sp.Matrix:
    """T with (x, x_tilde) = T (x, x_hat), x_tilde = x - x_hat; T is its own inverse."""
    I, Z = sp.eye(n), sp.zeros(n, n)
    return sp.Matrix(sp.BlockMatrix([[I, Z], [I, -I]]).as_explicit())


@dataclass(frozen=True)
class SeparationResult:
    """The facts behind the separation principle for given A, B, C, K, L (and a loop's matrix)."""

    composite: sp.Matrix
    p_controller: sp.Poly        # det(sI - A + BK), Eq. (8)
    p_observer: sp.Poly          # det(sI - A + LC), Eq. (11)
    p_composite: sp.Poly         # det(sI - M13)
    identity_holds: bool         # p_composite == p_controller * p_observer
    p_loop: sp.Poly | None = None          # det(sI - J) for the loop the spec builds
    loop_matches: bool | None = None       # p_loop == p_controller * p_observer
    similar: bool | None = None            # T J T^-1 == M13 exactly


def separation(A, B, C, K, L, loop_matrix: sp.MatrixBase | None = None) -> SeparationResult:
    """Check Eq. (13)'s spectrum identity exactly; with ``loop_matrix`` (the Jacobian of the loop in
    (x, x_hat)), also that the loop is M13 under (x, x_hat) -> (x, x - x_hat) and has its spectrum."""
    A, B, C, K, L = (sp.Matrix(M) for M in (A, B, C, K, L))
    M13 = composite_matrix(A, B, C, K, L)
    p_k, p_l, p_m = charpoly(A - B * K), charpoly(A - L * C), charpoly(M13)
    product = p_k * p_l
    identity = _poly_equal(p_m, product)
    if loop_matrix is None:
        return SeparationResult(M13, p_k, p_l, p_m, identity)
    J = sp.Matrix(loop_matrix)
    p_j = charpoly(J)
    matches = p_j.degree() == product.degree() and _poly_equal(p_j, product)
    similar = None
    if J.shape == M13.shape:
        T = observer_error_transform(A.rows)
        difference = (T * J * T - M13).applyfunc(sp.simplify)  # T^-1 = T
        similar = all(e == 0 for e in difference)
    else:
        similar = False
    return SeparationResult(M13, p_k, p_l, p_m, identity, p_j, matches, similar)


def _poly_equal(p: sp.Poly, q: sp.Poly) -> bool:
    difference = (p.as_expr() - q.as_expr())
    return sp.expand(difference) == 0 or sp.simplify(difference) == 0
