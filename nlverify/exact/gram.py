"""The only source of a proof: exact rational Gram identities and exact PSD decisions.

``round_rational`` turns solver floats into rationals; ``project_gram`` moves a rounded Gram matrix
onto the exact affine space {Q : z^T Q z = p} (Peyrl & Parrilo: every Gram entry feeds exactly one
monomial, so the orthogonal projection is a per-monomial correction and needs no linear solve);
``is_psd`` decides Q >= 0 by exact symmetric elimination (LDL^T with exact pivots, a zero pivot
allowed only with its whole row zero). ``gram_identity`` checks p = z^T Q z coefficient by
coefficient. All arithmetic is python-flint ``fmpq``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from flint import fmpq

__all__ = ["round_rational", "q", "project_gram", "project_grams", "is_psd", "gram_polynomial", "gram_identity",
           "ldl_factors", "project_affine"]


def q(value) -> fmpq:
    """An exact rational from an int, Fraction, fmpq or a decimal/fraction string."""
    if isinstance(value, fmpq):
        return value
    if isinstance(value, int):
        return fmpq(value)
    if isinstance(value, Fraction):
        return fmpq(value.numerator, value.denominator)
    if isinstance(value, str):
        f = Fraction(value)
        return fmpq(f.numerator, f.denominator)
    raise TypeError(f"not an exact rational: {value!r}")


def round_rational(x: float, denominator: int) -> fmpq:
    """x to a nearby rational with denominator at most ``denominator`` (continued fractions)."""
    f = Fraction(float(x)).limit_denominator(denominator)
    return fmpq(f.numerator, f.denominator)


def _pairs(basis) -> tuple[list[tuple[int, ...]], np.ndarray]:
    """The distinct exponents z_i + z_j and, for every (i, j) in row-major order, which one it is
    (integer keys in numpy; the exponents themselves stay exact integers)."""
    b = np.asarray(basis, dtype=np.int64)
    m = len(b)
    if m == 0:
        return [], np.zeros(0, dtype=np.int64)
    b = b.reshape(m, -1)
    sums = (b[:, None, :] + b[None, :, :]).reshape(m * m, -1)
    base = int(sums.max()) + 1 if sums.size else 1
    if base ** sums.shape[1] < 2**62:  # an exact, collision-free integer key per exponent
        keys = sums @ (base ** np.arange(sums.shape[1], dtype=np.int64))
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    else:  # too many variables for one int64 key: compare whole rows
        _, first, inverse = np.unique(sums, axis=0, return_index=True, return_inverse=True)
    exps = list(map(tuple, sums[first].tolist()))
    return exps, inverse.reshape(-1)


def _objects(Q: list[list[fmpq]]) -> np.ndarray:
    """Q as a numpy object array of fmpq: elementwise exact arithmetic, looped in C."""
    m = len(Q)
    out = np.empty((m, m), dtype=object)
    for i, row in enumerate(Q):
        out[i, :] = row
    return out


def _zeros(k: int) -> np.ndarray:
    out = np.empty(k, dtype=object)
    out[:] = [fmpq(0)] * k
    return out


def gram_polynomial(basis: np.ndarray, Q: list[list[fmpq]]) -> dict[tuple[int, ...], fmpq]:
    """z^T Q z as {exponent: coefficient}."""
    exps, inv = _pairs(basis)
    if not exps:
        return {}
    acc = _zeros(len(exps))
    np.add.at(acc, inv, _objects(Q).reshape(-1))
    return {e: v for e, v in zip(exps, acc.tolist()) if v != 0}


def project_gram(basis: np.ndarray, Q: list[list[fmpq]], target: dict[tuple[int, ...], fmpq]):
    """The Frobenius-nearest symmetric Q' with z^T Q' z = target; None if target has a monomial
    that no product z_i z_j reaches."""
    out = project_grams([(basis, Q)], target)
    return None if out is None else out[0]


def project_grams(blocks, target):
    """Joint exact projection of several Gram blocks (a block-diagonal Gram matrix) onto
    {sum_b z_b^T Q_b z_b = target}: each residual is spread over every entry, in every block, that
    feeds its monomial (the Frobenius-nearest correction: one equal share per entry). None if some
    target monomial is reached by no block. Exact fmpq throughout (numpy object arrays)."""
    index: dict[tuple[int, ...], int] = {}
    mats, invs = [], []
    for basis, Q in blocks:
        M = _objects(Q)
        if len(Q):
            M = (M + M.T) / 2  # symmetrize exactly first (a symmetric entry stays as it is)
        mats.append(M)
        exps, inv = _pairs(basis)
        ids = np.array([index.setdefault(e, len(index)) for e in exps], dtype=np.int64)
        invs.append(ids[inv] if len(exps) else np.zeros(0, dtype=np.int64))
    if any(e not in index for e, v in target.items() if v != 0):
        return None
    k = len(index)
    if not k:
        return [M.tolist() for M in mats]
    have = _zeros(k)
    count = np.zeros(k, dtype=np.int64)
    for M, inv in zip(mats, invs):
        if len(inv):
            np.add.at(have, inv, M.reshape(-1))
            count += np.bincount(inv, minlength=k)
    want = _zeros(k)
    for e, v in target.items():
        if e in index:
            want[index[e]] = v
    share = (want - have) / count.astype(object)  # exact: fmpq / python int; count >= 1 everywhere
    out = []
    for M, inv in zip(mats, invs):
        if len(inv):
            M = (M.reshape(-1) + share[inv]).reshape(M.shape)
        out.append(M.tolist())
    return out


def gram_identity(basis: np.ndarray, Q: list[list[fmpq]], target: dict[tuple[int, ...], fmpq]) -> str | None:
    """None when z^T Q z == target exactly and Q is symmetric; else what differs."""
    m = len(Q)
    for i in range(m):
        for j in range(i + 1, m):
            if Q[i][j] != Q[j][i]:
                return f"the Gram matrix is not symmetric at ({i}, {j})"
    have = gram_polynomial(basis, Q)
    for e in set(have) | set(target):
        a, b = have.get(e, fmpq(0)), target.get(e, fmpq(0))
        if a != b:
            return f"coefficient of exponent {list(e)}: Gram matrix gives {a}, the condition needs {b}"
    return None


def ldl_factors(Q: list[list[fmpq]]):
    """Exact LDL^T of a symmetric matrix: (L rows, D) with L unit lower triangular, or None with
    the index where it is not PSD. Zero pivots are skipped only if their column is zero below."""
    m = len(Q)
    A = [[Q[i][j] for j in range(m)] for i in range(m)]
    L = [[fmpq(1) if i == j else fmpq(0) for j in range(m)] for i in range(m)]
    D = [fmpq(0)] * m
    for k in range(m):
        pivot = A[k][k]
        if pivot < 0:
            return None, k
        if pivot == 0:
            if any(A[i][k] != 0 for i in range(k + 1, m)):
                return None, k
            continue
        D[k] = pivot
        col = [A[i][k] / pivot for i in range(k + 1, m)]
        for a, i in enumerate(range(k + 1, m)):
            L[i][k] = col[a]
            if col[a] == 0:
                continue
            lik = col[a]
            Ai, Ak = A[i], A[k]
            for j in range(k + 1, i + 1):
                if Ak[j] != 0:
                    Ai[j] -= lik * Ak[j]
            for j in range(k + 1, i + 1):  # keep the lower triangle symmetric in the upper one
                A[j][i] = Ai[j]
    return (L, D), None


def is_psd(Q: list[list[fmpq]], *, float_reject: bool = False) -> tuple[bool, str]:
    """Exactly decide Q >= 0 (Q symmetric rational). Returns (answer, why).

    ``float_reject`` (search time only) first rejects matrices whose floating-point smallest
    eigenvalue is clearly negative: a float may only ever say no, never yes."""
    m = len(Q)
    if m == 0:
        return True, "empty"
    # necessary, exact and O(m): no negative diagonal entry, and a zero one only with a zero row
    for i in range(m):
        if Q[i][i] < 0:
            return False, f"diagonal entry {i} is negative ({Q[i][i]})"
        if Q[i][i] == 0 and any(Q[i][j] != 0 for j in range(m)):
            return False, f"diagonal entry {i} is zero but its row is not"
    # a strictly diagonally dominant matrix with positive diagonal is PD (Gershgorin): O(m^2), and
    # what DSOS Grams with a margin are, so it comes before any float or LDL^T work
    if all(Q[i][i] > sum((abs(Q[i][j]) for j in range(m) if j != i), fmpq(0)) for i in range(m)):
        return True, "strictly diagonally dominant with a positive diagonal (exact)"
    if float_reject and m > 8:
        F = np.array([[float(x) for x in row] for row in Q])
        scale = max(1.0, float(np.max(np.abs(F))))
        try:  # Cholesky of F + 1e-7 scale I fails only if F is clearly indefinite (cheaper than eigvalsh)
            np.linalg.cholesky(F + 1e-7 * scale * np.eye(m))
        except np.linalg.LinAlgError:
            return False, ("clearly indefinite (a float Cholesky factorization of Q + 1e-7 max|Q| I fails; "
                           "not decided exactly)")
    if _scaled_dominance(Q):
        return True, "generalized diagonally dominant (exact check of Q_ii d_i > sum |Q_ij| d_j)"
    factors, bad = ldl_factors(Q)
    if factors is None:
        return False, f"exact LDL^T meets a negative (or unbalanced zero) pivot at row {bad}"
    _, D = factors
    zeros = sum(1 for d in D if d == 0)
    return True, "exact LDL^T: all pivots >= 0" + (f" ({zeros} zero)" if zeros else " (positive definite)")


def _scaled_dominance(Q: list[list[fmpq]]) -> bool:
    """A cheap exact proof of Q >= 0: after dropping all-zero rows, rational weights d > 0 with
    Q_ii d_i > sum_j |Q_ij| d_j for every i. Then D^-1 Q D is strictly diagonally dominant with a
    positive diagonal, so by Gershgorin every eigenvalue of the symmetric Q is positive (an
    H-matrix). d comes from the float solve of the comparison system M(Q) d = 1; only the exact
    inequalities decide. O(m^2) — what SDSOS/DSOS Grams always satisfy, and most interior ones."""
    m = len(Q)
    live = [i for i in range(m) if any(Q[i][j] != 0 for j in range(m))]
    if not live:
        return True
    if any(Q[i][i] <= 0 for i in live):
        return False
    k = len(live)
    C = np.empty((k, k))
    for a, i in enumerate(live):
        for b, j in enumerate(live):
            v = float(Q[i][j])
            C[a, b] = abs(v) if a == b else -abs(v)
    try:
        d = np.linalg.solve(C, np.ones(k))
    except np.linalg.LinAlgError:
        return False
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        return False
    dq = [round_rational(x / float(np.max(d)), 10**12) for x in d]
    if any(x <= 0 for x in dq):
        return False
    for a, i in enumerate(live):
        off = fmpq(0)
        row = Q[i]
        for b, j in enumerate(live):
            if b != a and row[j] != 0:
                off += abs(row[j]) * dq[b]
        if not row[i] * dq[a] > off:
            return False
    return True


def project_affine(rows: list[dict], rhs: list, values: list) -> list:
    """The minimum-norm exact correction of ``values`` onto {c : sum_v rows[i][v] c_v = rhs[i]}.

    ``rows`` map variable indices to rationals (Fraction or fmpq). The system splits into
    connected components (rows sharing variables); a component whose rows already hold exactly
    needs no correction (its minimum-norm correction is 0), and every other one is solved on its
    own: c_S - A^T (A A^T)^-1 (A c_S - b) over independent rows of A (pivots of rref(A^T)).
    Exact ``fmpq`` throughout; an inconsistent component is left as is (the exact check then
    reports the identity that fails)."""
    from flint import fmpq_mat

    if not rows:
        return list(values)
    parent: dict[int, int] = {}

    def find(v: int) -> int:
        while parent.setdefault(v, v) != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for r in rows:
        vs = list(r)
        for v in vs[1:]:
            a, b = find(vs[0]), find(v)
            if a != b:
                parent[a] = b
    comps: dict[int, list[int]] = {}
    for i, r in enumerate(rows):
        if r:
            comps.setdefault(find(next(iter(r))), []).append(i)
    out = list(values)
    for members in comps.values():
        res = []
        for i in members:
            acc = -q(rhs[i])
            for v, c in rows[i].items():
                if out[v] != 0:
                    acc += q(c) * out[v]
            res.append(acc)
        if all(x == 0 for x in res):
            continue
        used = sorted({v for i in members for v in rows[i]})
        col = {v: k for k, v in enumerate(used)}
        A = fmpq_mat(len(members), len(used))
        for a, i in enumerate(members):
            for v, c in rows[i].items():
                A[a, col[v]] = q(c)
        R, rank = A.transpose().rref()
        pivots, j = [], 0
        for i in range(rank):
            while j < R.ncols() and R[i, j] == 0:
                j += 1
            pivots.append(j)
        if not pivots:
            continue
        AI = fmpq_mat(len(pivots), len(used))
        r = fmpq_mat(len(pivots), 1)
        for a, i in enumerate(pivots):
            for v, c in rows[members[i]].items():
                AI[a, col[v]] = q(c)
            r[a, 0] = res[i]
        try:
            y = (AI * AI.transpose()).solve(r)
        except ZeroDivisionError:
            continue
        corr = AI.transpose() * y
        for k, v in enumerate(used):
            out[v] = out[v] - corr[k, 0]
    return out
