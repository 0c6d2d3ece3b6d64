"""Exact Gram identities: a polynomial written as zᵀQz, checked and projected exactly.

``project_gram`` moves a rounded Gram matrix onto the exact affine space {Q : zᵀQz = p} (Peyrl &
Parrilo: every Gram entry feeds exactly one monomial, so the orthogonal projection is a
per-monomial correction and needs no linear solve); ``gram_identity`` checks p = zᵀQz coefficient
by coefficient; ``exact.ldl.is_psd`` then decides Q ⪰ 0. All arithmetic is python-flint ``fmpq``.
"""

from __future__ import annotations

import numpy as np
from flint import fmpq

from nlverify.exact.rational import q

__all__ = ["pair_exponents", "project_gram", "project_grams", "gram_polynomial", "gram_identity", "project_affine"]


def pair_exponents(basis) -> tuple[list[tuple[int, ...]], np.ndarray]:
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
    exps, inv = pair_exponents(basis)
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
        exps, inv = pair_exponents(basis)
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
