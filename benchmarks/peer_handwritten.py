"""The strongest baseline for the chain: nlverify's strict GAS program, written by hand in cvxpy and
solved once by Clarabel. It is the physical limit of "same formulation, same solver".

The chain x_i' = -x_i + 0.3 (x_{i+1}^3 - x_{i-1}^3) (x_0 = x_{n+1} = 0) is equivariant under
x -> -x, and under no other sign change. The program states exactly what
``nlverify.certify.conditions.build_program`` states for ``Setup("GAS", "sos", 4)`` (decrease
"strict", sign symmetry on) on that loop:

    V        = sum_e c_e x^e over the monomials of degree 2..4 of even degree (the invariant ones)
    phi_V    = sum_j sum_{k=1,2}   a_jk x_j^(2k),   a >= 0, sum_k a_jk >= 1 for every j
    phi_dot  = sum_j sum_{k=1,2,3} b_jk x_j^(2k),   b >= 0, sum_k b_jk >= 1 for every j
               (only the x_j^(2k) that V, resp. V', can contain: all of them here)
    V - phi_V        = u_o^T P_o u_o + u_e^T P_e u_e      u_o: degree 1 (odd),  u_e: degree 2 (even)
    -V' - phi_dot    = w_o^T D_o w_o + w_e^T D_e w_e      w_o: degrees 1, 3,    w_e: degree 2
    P_o, P_e, D_o, D_e PSD;  minimise trace(P_o) + trace(P_e) + trace(D_o) + trace(D_e)

— the same monomial bases (no monomial is pruned on the chain), the same two Gram blocks per
condition (by the character of x -> -x: odd and even monomials), the same anchors (which only keep
the solver away from V = 0) and the same objective as nlverify's boundary solve (margin 0). The
answer is a float solution only: no rounding, no exact proof. Coefficient matching is built as
sparse matrices from integer exponent arrays (what a careful cvxpy user writes; one cvxpy
expression per monomial would make cvxpy's compile the bottleneck), so "build" is the Python
construction plus cvxpy's compile, and "solve" is Clarabel (with cvxpy's default settings).

    PYTHONPATH=. python benchmarks/peer_handwritten.py 5 6 7
"""

from __future__ import annotations

import sys
import time
import warnings
from itertools import combinations_with_replacement

import numpy as np
import scipy.sparse as sps

__all__ = ["chain_program", "solve_handwritten"]

COUPLING = 0.3


def _monomials(n: int, lo: int, hi: int) -> np.ndarray:
    rows = []
    for d in range(lo, hi + 1):
        for combo in combinations_with_replacement(range(n), d):
            e = [0] * n
            for i in combo:
                e[i] += 1
            rows.append(e)
    return np.array(rows, dtype=np.int64).reshape(-1, n)


def _chain_terms(n: int) -> list[list[tuple[float, np.ndarray]]]:
    """f_i as (coefficient, exponent) terms."""
    unit = np.eye(n, dtype=np.int64)
    f = []
    for i in range(n):
        terms = [(-1.0, unit[i])]
        if i + 1 < n:
            terms.append((COUPLING, 3 * unit[i + 1]))
        if i > 0:
            terms.append((-COUPLING, 3 * unit[i - 1]))
        f.append(terms)
    return f


class _Index:
    """Exponent rows -> consecutive row numbers of one coefficient-matching system."""

    def __init__(self, n: int) -> None:
        self.weights = 8 ** np.arange(n, dtype=np.int64)  # exponents stay below 8 at degree 6
        self.rows: dict[int, int] = {}

    def __call__(self, exps: np.ndarray) -> np.ndarray:
        keys = np.asarray(exps, dtype=np.int64).reshape(-1, len(self.weights)) @ self.weights
        return np.array([self.rows.setdefault(int(k), len(self.rows)) for k in keys.tolist()], dtype=np.int64)


def _gram_columns(index: _Index, basis: np.ndarray):
    """(rows, cols) of the matching matrix of vec(Q) (column-major): entry (i, j) feeds z_i + z_j."""
    m = len(basis)
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    i, j = i.ravel(), j.ravel()
    return index(basis[i] + basis[j]), i + j * m


def chain_program(n: int):
    """The cvxpy problem of the module docstring, and its Gram block sizes."""
    import cvxpy as cp

    unit = np.eye(n, dtype=np.int64)
    V = _monomials(n, 2, 4)
    V = V[V.sum(axis=1) % 2 == 0]                       # invariant under x -> -x
    f = _chain_terms(n)
    # Lie derivative of every monomial of V: d(x^e)/dx_i * f_i, as (row exponent, V column, value)
    lie_e, lie_col, lie_val = [], [], []
    for i in range(n):
        has = V[:, i] > 0
        cols = np.flatnonzero(has)
        base = V[has] - unit[i]
        for coeff, g in f[i]:
            lie_e.append(base + g)
            lie_col.append(cols)
            lie_val.append(coeff * V[has, i].astype(float))
    lie_e, lie_col, lie_val = np.concatenate(lie_e), np.concatenate(lie_col), np.concatenate(lie_val)
    blocks = {"positivity": [_monomials(n, 1, 1), _monomials(n, 2, 2)],
              "decrease": [np.concatenate([_monomials(n, 1, 1), _monomials(n, 3, 3)]), _monomials(n, 2, 2)]}
    c = cp.Variable(len(V))
    grams = {name: [cp.Variable((len(b), len(b)), PSD=True) for b in bases] for name, bases in blocks.items()}
    cons = []
    for name in ("positivity", "decrease"):
        index = _Index(n)
        if name == "positivity":                           # V - phi_V = SOS
            v_rows, v_cols, v_vals = index(V), np.arange(len(V)), np.ones(len(V))
            support, powers = V, (1, 2)
        else:                                              # -V' - phi_dot = SOS
            v_rows, v_cols, v_vals = index(lie_e), lie_col, -lie_val
            support, powers = lie_e, (1, 2, 3)
        have = set(index(support).tolist())
        phi_rows, phi_state = [], []
        for j in range(n):
            for k in powers:
                r = int(index(2 * k * unit[j])[0])
                if r in have:                              # a power V (resp. V') cannot contain gets no eps
                    phi_rows.append(r)
                    phi_state.append(j)
        gram_parts = [_gram_columns(index, b) for b in blocks[name]]
        rows = len(index.rows)
        A_v = sps.csr_matrix((v_vals, (v_rows, v_cols)), shape=(rows, len(V)))
        eps = cp.Variable(len(phi_rows), nonneg=True)
        A_eps = sps.csr_matrix((-np.ones(len(phi_rows)), (phi_rows, np.arange(len(phi_rows)))),
                               shape=(rows, len(phi_rows)))
        lhs = A_v @ c + A_eps @ eps
        for (r, col), Q in zip(gram_parts, grams[name]):
            m = Q.shape[0]
            G = sps.csr_matrix((np.ones(len(r)), (r, col)), shape=(rows, m * m))
            lhs = lhs - G @ cp.vec(Q, order="F")
        cons.append(lhs == 0)
        phi_state = np.array(phi_state)
        for j in range(n):                                 # the anchors: sum_k eps_jk >= 1
            cons.append(cp.sum(eps[np.flatnonzero(phi_state == j)]) >= 1)
    objective = cp.Minimize(sum(cp.trace(Q) for qs in grams.values() for Q in qs))
    sizes = {name: [len(b) for b in bases] for name, bases in blocks.items()}
    return cp.Problem(objective, cons), sizes, c


def solve_handwritten(n: int) -> dict:
    """Build, compile and solve once: seconds (build = construction + cvxpy compile, solve =
    Clarabel), the status and the block sizes."""
    import cvxpy as cp

    t0 = time.perf_counter()
    problem, sizes, _ = chain_program(n)
    constructed = time.perf_counter() - t0
    t1 = time.perf_counter()
    with warnings.catch_warnings():  # "optimal_inaccurate" is reported in the status
        warnings.simplefilter("ignore")
        problem.solve(solver=cp.CLARABEL)
    total = time.perf_counter() - t1
    compile_s = float(problem.compilation_time or 0.0)
    stats = problem.solver_stats
    return {"build": constructed + compile_s, "solve": total - compile_s, "status": str(problem.status),
            "iterations": stats.num_iters if stats is not None else None, "sizes": sizes}


if __name__ == "__main__":
    for arg in sys.argv[1:] or ["5"]:
        r = solve_handwritten(int(arg))
        print(f"n = {arg}: build {r['build']:.3f} s, solve {r['solve']:.3f} s, {r['status']} "
              f"({r['iterations']} iterations), Gram blocks {r['sizes']}")
