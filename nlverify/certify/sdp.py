"""Solve an assembled SOS program with cvxpy + Clarabel — the only module that imports cvxpy.

The answer is a hint, never a proof: ``nlverify.certify.exact`` decides. ``margin`` asks for an
interior point (every Gram block >= margin * I, or diagonally dominant by margin) so that the
rounding to rationals that follows does not fall off the PSD cone. ``relaxation`` chooses the
cone: "sos" (full PSD blocks), "sdsos" (scaled diagonally dominant: 2x2 SOC blocks) or "dsos"
(diagonally dominant: an LP) — smaller, faster, more conservative.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sps

from nlverify.certify.program import SDPData, SOSProgram

__all__ = ["SolverResult", "solve", "RELAXATIONS"]

RELAXATIONS = ("sos", "sdsos", "dsos")


@dataclass(frozen=True)
class SolverResult:
    status: str
    values: np.ndarray | None
    grams: tuple[np.ndarray, ...] | None
    compile_seconds: float
    solve_seconds: float

    @property
    def usable(self) -> bool:
        return self.values is not None and self.status in ("optimal", "optimal_inaccurate")


def _cone(Q, m: int, margin: float, relaxation: str) -> list:
    import cvxpy as cp

    if relaxation == "sos":
        return [Q >> margin * np.eye(m)] if m > 1 else [Q >= margin]
    if m == 1:
        return [Q >= margin]
    if relaxation == "dsos":
        T = cp.Variable((m, m), symmetric=True)
        off = np.ones((m, m)) - np.eye(m)
        return [T >= Q, T >= -Q,
                cp.diag(Q) >= cp.sum(cp.multiply(off, T), axis=1) + margin]
    # sdsos: Q = sum over pairs i<j of 2x2 PSD blocks [[a, b], [b, c]] placed at (i, j)
    iu, ju = np.triu_indices(m, 1)
    p = len(iu)
    a, bb, c = cp.Variable(p), cp.Variable(p), cp.Variable(p)
    Pi = sps.csr_matrix((np.ones(p), (iu, np.arange(p))), shape=(m, p))
    Pj = sps.csr_matrix((np.ones(p), (ju, np.arange(p))), shape=(m, p))
    cons = [cp.SOC(a + c, cp.vstack([2 * bb, a - c])),
            cp.diag(Q) == Pi @ a + Pj @ c + margin]
    cons.append(cp.vec(Q, order="F")[iu + ju * m] == bb)
    return cons


def solve(program: SOSProgram, data: SDPData, *, margin: float, relaxation: str = "sos",
          objective: tuple[dict[int, float], float] | None = None, max_iter: int = 100) -> SolverResult:
    """Find c and Gram blocks satisfying ``data``; minimise the Grams' traces (keeps them bounded)."""
    import cvxpy as cp  # imported before the clock starts: a one-off per process, not solve time

    t0 = time.perf_counter()
    nc = len(program.var_names)
    c = cp.Variable(max(nc, 1))
    # an empty basis (nothing can be a square) is an all-zero block: no variable at all
    grams = [cp.Variable((g.size, g.size), symmetric=True) if g.size else None for g in program.grams]
    cons = []
    if data.A_g.shape[0]:
        blocks = [cp.vec(Q, order="F") for Q in grams if Q is not None]
        lhs = data.A_g @ cp.hstack(blocks) if blocks else 0
        if nc:
            lhs = lhs - data.A_c @ c[:nc]
        cons.append(lhs == data.b)
    for Q, g in zip(grams, program.grams):
        if Q is not None:
            cons += _cone(Q, g.size, margin, relaxation)
    if program.nonneg:
        cons.append(c[program.nonneg] >= 0)
    for coeffs, rhs in program.inequalities:
        cons.append(sum(float(v) * c[k] for k, v in coeffs.items()) >= float(rhs))
    live = [Q for Q in grams if Q is not None]
    obj = sum(cp.trace(Q) for Q in live) if live else cp.Constant(0)
    if objective is not None:
        weights, scale = objective
        obj = scale * sum(w * c[k] for k, w in weights.items()) + 1e-3 * obj
    problem = cp.Problem(cp.Minimize(obj), cons)
    import warnings

    try:
        with warnings.catch_warnings():  # an inaccurate solution is judged by the exact check
            warnings.simplefilter("ignore")
            # ill-posed (no interior) problems otherwise spend hundreds of slow iterations failing
            problem.solve(solver=cp.CLARABEL, max_iter=max_iter)
        status = str(problem.status)
    except cp.error.SolverError as exc:
        return SolverResult(f"solver error: {exc}", None, None, time.perf_counter() - t0, 0.0)
    total = time.perf_counter() - t0
    compile_s = float(problem.compilation_time or 0.0)
    solve_s = total - compile_s
    if c.value is None or any(Q is not None and Q.value is None for Q in grams):
        return SolverResult(status, None, None, compile_s, solve_s)
    return SolverResult(status, np.array(c.value[:nc]) if nc else np.zeros(0),
                        tuple(np.zeros((0, 0)) if Q is None else np.array(Q.value) for Q in grams),
                        compile_s, solve_s)
