"""How SOS conditions become an SDP: decision variables, Gram blocks, coefficient matching.

An ``SOSProgram`` holds scalar decision variables c (free or >= 0, with linear inequalities),
Gram blocks (a monomial basis each), and SOS constraints

    p(x; c) + sum_t g_t(x) * (z_t^T S_t z_t) = z^T Q z,

where p is affine in c (an ``AffinePoly``: {exponent: {variable index or CONST: Fraction}}),
g_t are fixed exact polynomials and S_t, Q are Gram blocks. ``assemble`` turns it into sparse
matrices for A_g vec(Grams) - A_c c = b, one row per (constraint, monomial) — monomials are
integer exponent arrays hashed to integer keys, never sympy expressions. No solver here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sps

__all__ = ["CONST", "AffinePoly", "GramBlock", "SOSConstraint", "SOSProgram", "SDPData", "assemble"]

CONST = -1
AffinePoly = dict  # {exponent tuple: {var index | CONST: Fraction}}


@dataclass
class GramBlock:
    name: str
    basis: np.ndarray  # m x n exponents

    @property
    def size(self) -> int:
        return len(self.basis)


@dataclass
class SOSConstraint:
    name: str
    poly: AffinePoly
    gram: int
    multipliers: list[tuple[int, dict]] = field(default_factory=list)  # (gram index, {exp: Fraction})


@dataclass
class SOSProgram:
    """Decision variables, Gram blocks and SOS constraints of one certificate search."""

    n: int
    var_names: list[str] = field(default_factory=list)
    nonneg: list[int] = field(default_factory=list)
    inequalities: list[tuple[dict[int, Fraction], Fraction]] = field(default_factory=list)  # sum >= rhs
    grams: list[GramBlock] = field(default_factory=list)
    constraints: list[SOSConstraint] = field(default_factory=list)

    def variable(self, name: str, nonneg: bool = False) -> int:
        self.var_names.append(name)
        k = len(self.var_names) - 1
        if nonneg:
            self.nonneg.append(k)
        return k

    def gram(self, name: str, basis: np.ndarray) -> int:
        self.grams.append(GramBlock(name, np.asarray(basis, dtype=np.int64).reshape(-1, self.n)))
        return len(self.grams) - 1

    def sos(self, name: str, poly: AffinePoly, basis, multipliers: list[tuple[int, dict]] | None = None) -> int:
        """p + sum g_t s_t = SOS. ``basis`` is one Gram basis, or a list of them (a sparse,
        block-diagonal decomposition: the extra blocks enter as multipliers with g = -1, named
        ``name.gram#k``)."""
        bases = basis if isinstance(basis, list) else [basis]
        if not bases:
            bases = [np.zeros((0, self.n), dtype=np.int64)]
        g = self.gram(f"{name}.gram", bases[0])
        extra = []
        for k, b in enumerate(bases[1:], start=1):
            extra.append((self.gram(f"{name}.gram#{k}", b), {tuple([0] * self.n): Fraction(-1)}))
        self.constraints.append(SOSConstraint(name, poly, g, list(multipliers or []) + extra))
        return g


@dataclass(frozen=True)
class SDPData:
    """A_g @ vec(Grams) - A_c @ c = b; Gram k occupies gram_offsets[k]: +m_k^2 (column-major)."""

    A_c: sps.csr_matrix
    A_g: sps.csr_matrix
    b: np.ndarray
    gram_sizes: tuple[int, ...]
    gram_offsets: tuple[int, ...]
    rows_per_constraint: tuple[int, ...]
    uncovered: tuple[str, ...]  # constraints whose p has a monomial no Gram product reaches


def _keys(exps: np.ndarray, base: int) -> np.ndarray:
    weights = base ** np.arange(exps.shape[-1], dtype=np.int64)
    return exps @ weights


def assemble(program: SOSProgram) -> SDPData:
    """Coefficient matching for every SOS constraint, as sparse matrices."""
    # scipy.sparse only here: re-checking a stored certificate uses this module, never assembles
    import scipy.sparse as sps

    n = program.n
    sizes = tuple(g.size for g in program.grams)
    offsets = tuple(int(x) for x in np.concatenate([[0], np.cumsum([s * s for s in sizes])[:-1]])) if sizes else ()
    total_g = int(sum(s * s for s in sizes))
    nc = len(program.var_names)
    maxdeg = 1  # the largest single-variable exponent anywhere: the base of the integer keys
    for c in program.constraints:
        for e in c.poly:
            maxdeg = max(maxdeg, max(e, default=0))
        gram = program.grams[c.gram]
        if gram.size:
            maxdeg = max(maxdeg, 2 * int(gram.basis.max()))
        for t, mult in c.multipliers:
            sb = program.grams[t]
            top = 2 * int(sb.basis.max()) if sb.size else 0
            for e in mult:
                maxdeg = max(maxdeg, max(e, default=0) + top)
    base = int(maxdeg) + 1
    rows_c, cols_c, vals_c = [], [], []
    rows_g, cols_g, vals_g = [], [], []
    b_parts = []
    row0 = 0
    rows_per = []
    uncovered = []
    for con in program.constraints:
        entries_g = []  # (keys, cols, vals)
        gb = program.grams[con.gram]
        m = gb.size
        if m:
            sums = gb.basis[:, None, :] + gb.basis[None, :, :]
            keys = _keys(sums.reshape(-1, n), base)
            idx = np.arange(m * m)
            i, j = idx // m, idx % m
            entries_g.append((keys, offsets[con.gram] + i + j * m, np.ones(m * m)))
        for t, mult in con.multipliers:
            sb = program.grams[t]
            ms = sb.size
            sums = (sb.basis[:, None, :] + sb.basis[None, :, :]).reshape(-1, n)
            idx = np.arange(ms * ms)
            i, j = idx // ms, idx % ms
            for e, coeff in mult.items():
                keys = _keys(sums + np.array(e, dtype=np.int64), base)
                # p + g s = zQz  ->  zQz - g s - A_c c = const
                entries_g.append((keys, offsets[t] + i + j * ms, -float(coeff) * np.ones(ms * ms)))
        # one vectorized pass: keys of every monomial of p, their rows, and whether a Gram reaches them
        exps = np.array(list(con.poly), dtype=np.int64).reshape(-1, n)
        poly_keys = _keys(exps, base) if len(exps) else np.zeros(0, np.int64)
        all_keys = np.concatenate([poly_keys] + [k for k, _, _ in entries_g]) if entries_g or len(poly_keys) else np.zeros(0, np.int64)
        uniq = np.unique(all_keys)
        gram_keys = np.unique(np.concatenate([k for k, _, _ in entries_g])) if entries_g else np.zeros(0, np.int64)
        b = np.zeros(len(uniq))
        prow = np.searchsorted(uniq, poly_keys)
        reached = np.isin(poly_keys, gram_keys)
        for r, hit, coeffs in zip(prow.tolist(), reached.tolist(), con.poly.values()):
            if not hit and any(v != 0 for v in coeffs.values()):
                uncovered.append(con.name)
            for var, v in coeffs.items():
                if var == CONST:
                    b[r] += float(v)
                else:
                    rows_c.append(row0 + r)
                    cols_c.append(var)
                    vals_c.append(float(v))
        for keys, cols, vals in entries_g:
            rows_g.append(row0 + np.searchsorted(uniq, keys))
            cols_g.append(cols)
            vals_g.append(vals)
        b_parts.append(b)
        rows_per.append(len(uniq))
        row0 += len(uniq)
    A_c = sps.csr_matrix((vals_c, (rows_c, cols_c)), shape=(row0, nc))
    if rows_g:
        A_g = sps.csr_matrix((np.concatenate(vals_g), (np.concatenate(rows_g), np.concatenate(cols_g))),
                             shape=(row0, total_g))
    else:
        A_g = sps.csr_matrix((row0, total_g))
    A_g.sum_duplicates()
    return SDPData(A_c, A_g, np.concatenate(b_parts) if b_parts else np.zeros(0), sizes, offsets,
                   tuple(rows_per), tuple(sorted(set(uncovered))))
