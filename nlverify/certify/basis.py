"""Gram bases: which monomials z(x) a polynomial p = z^T Q z can use.

Newton-polytope pruning (Reznick): the exponents of z lie in half the Newton polytope of p. We
use two cheap, complete-preserving consequences of it: the half-degree box (per variable and in
total degree), then repeated diagonal-consistency elimination — a monomial z_i whose square
2 z_i is neither a possible monomial of p nor z_j + z_k for two other basis elements has Q_ii = 0,
so its whole row is 0 and it can go. Pruning only ever removes monomials that cannot carry
weight; the exact check verifies p = z^T Q z regardless, so pruning can never make a wrong pass.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import lru_cache

import numpy as np

from nlverify.certify.poly import monomials_of_degree

__all__ = ["gram_basis", "half_box_candidates", "clique_cover", "sparse_bases"]


def half_box_candidates(support: np.ndarray, n: int) -> np.ndarray:
    """Monomials inside the half-degree box of a support (an s x n integer array)."""
    if support.size == 0:
        return np.zeros((0, n), dtype=np.int64)
    degrees = support.sum(axis=1)
    low, high = int(np.ceil(degrees.min() / 2)), int(degrees.max() // 2)
    lo_var = np.ceil(support.min(axis=0) / 2).astype(np.int64)
    hi_var = (support.max(axis=0) // 2).astype(np.int64)
    cands = np.array(monomials_of_degree(n, low, high), dtype=np.int64).reshape(-1, n)
    keep = np.all((cands >= lo_var) & (cands <= hi_var), axis=1)
    return cands[keep]


def gram_basis(support: Iterable[tuple[int, ...]], n: int, *, exclude_constant: bool = False) -> np.ndarray:
    """A pruned Gram basis for a polynomial whose possible monomials are ``support``.

    A pure function of the support set: memoized, because the exact re-check rebuilds the same
    conditions for every rounding it tries (the result is read-only)."""
    key = tuple(sorted({tuple(int(v) for v in e) for e in support}))
    return _gram_basis(key, n, exclude_constant)


@lru_cache(maxsize=256)
def _gram_basis(support: tuple, n: int, exclude_constant: bool) -> np.ndarray:
    out = _prune(support, n, exclude_constant)
    out.flags.writeable = False
    return out


def _prune(support: tuple, n: int, exclude_constant: bool) -> np.ndarray:
    supp = np.array(support, dtype=np.int64).reshape(-1, n)
    cands = half_box_candidates(supp, n)
    if exclude_constant and len(cands):
        cands = cands[cands.sum(axis=1) > 0]
    if not len(cands):
        return cands.reshape(-1, n)
    # integer keys per exponent; a key collision (int64 wrap-around for very many variables) can
    # only make a monomial look reachable, i.e. keep it: pruning stays conservative
    base = 2 * int(max(cands.max(), supp.max() if supp.size else 0)) + 1
    weights = base ** np.arange(n, dtype=np.int64)
    possible = np.unique(supp @ weights) if len(supp) else np.zeros(0, np.int64)
    basis = cands
    while True:
        i, j = np.triu_indices(len(basis), 1)
        pair = np.unique((basis[i] + basis[j]) @ weights) if len(i) else np.zeros(0, np.int64)
        square = (2 * basis) @ weights
        keep = np.isin(square, possible) | np.isin(square, pair)
        if keep.all():
            break
        basis = basis[keep]
        if not len(basis):
            break
    return np.array(basis, dtype=np.int64).reshape(-1, n)


def clique_cover(var_sets, n: int) -> list[tuple[int, ...]]:
    """Maximal cliques of a chordal extension of the graph in which every set of ``var_sets`` is
    a clique (correlative sparsity; greedy minimum-degree elimination)."""
    adj = {i: set() for i in range(n)}
    for vs in var_sets:
        vs = list(vs)
        for a in vs:
            adj[a].update(v for v in vs if v != a)
    remaining = set(range(n))
    cliques: list[set[int]] = []
    while remaining:
        v = min(remaining, key=lambda u: (len(adj[u] & remaining), u))
        clique = {v} | (adj[v] & remaining)
        for a in clique:  # fill-in: the neighbours of v become a clique
            adj[a].update(clique - {a})
        if not any(clique <= c for c in cliques):
            cliques.append(clique)
        remaining.discard(v)
    return [tuple(sorted(c)) for c in cliques]


def sparse_bases(support, n: int, var_sets=None, *, exclude_constant: bool = True) -> list[np.ndarray]:
    """One pruned Gram basis per clique: p = sum_k z_k^T Q_k z_k with z_k in the clique's variables.

    A restriction of the dense SOS cone (sound; complete when p splits along the cliques)."""
    support = [tuple(e) for e in support]
    sets = [tuple(i for i, k in enumerate(e) if k) for e in support]
    cliques = clique_cover([s for s in sets if s] + list(var_sets or []), n)
    out = []
    for clique in cliques:
        cs = set(clique)
        local = [e for e, vs in zip(support, sets) if set(vs) <= cs]
        if not local:
            continue
        b = gram_basis(local, n, exclude_constant=exclude_constant)
        if len(b):
            out.append(b)
    return out
