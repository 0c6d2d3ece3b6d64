"""LAS near the origin without subdivision: the exact quadratic part of −V' against a matrix bound of
the remainder (Lagrange form), for V = ξᵀPξ and ξ' = F(ξ), F(0) = 0 (see ``QuadraticPart``), and the
float choice of the weights for it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from flint import arb, ctx

from nlverify.exact.rounding import as_fmpq
from nlverify.interval.balls import TaylorArbEvaluator, ball_matrix
from nlverify.interval.boxes import Region, box_balls
from nlverify.interval.matrix import interval_positive_definite
from nlverify.interval.outward import round_up
from nlverify.theory.regions.quadratic_v import float_lyapunov

__all__ = ["QuadraticPartProof", "FieldHessians", "dominating_matrix", "QuadraticPart", "quadratic_part_estimate",
           "QP_MARGINS", "quadratic_part_weights", "is_linear"]


@dataclass(frozen=True)
class QuadraticPartProof:
    """−V' > 0 on {0 < V ≤ c} from −V' ≥ ξᵀ(W − √c Σ_j √P_jj Q_j)ξ (see ``QuadraticPart``)."""

    holds: bool
    detail: str
    level_max: float  # a float hint: the level at which the matrix would stop being definite (this box)


class FieldHessians:
    """Interval Hessians ∇²F_j over a box in ξ, for the components of ξ' = F(ξ) that are not linear
    (compiled once, by the exact forward-mode rules of ``interval.balls``; the linear components'
    Hessians are exactly 0 and are left out)."""

    def __init__(self, xi, F: sp.Matrix) -> None:
        self.xi, self.k = tuple(xi), len(xi)
        self.nonlinear = [j for j, f in enumerate(F) if not is_linear(f, self.xi)]
        self.eval = {j: TaylorArbEvaluator(F[j], self.xi, order=2) for j in self.nonlinear}

    def at(self, box) -> dict | None:
        """{j: Hessian rows (balls)} enclosing ∇²F_j on the box; None when an entry is not finite."""
        balls = box_balls(box)
        H = {j: ev.at(balls)[2] for j, ev in self.eval.items()}
        if not all(x.is_finite() for h in H.values() for row in h for x in row):
            return None
        return H

    def at_zero(self) -> dict[int, np.ndarray]:
        """Float Hessians at 0: for choosing the weights only (a hint, never a proof)."""
        H = self.at(tuple((0.0, 0.0) for _ in range(self.k))) or {}
        return {j: np.array([[float(x.mid()) for x in row] for row in h]) for j, h in H.items()}


def _abs_matrix(M: np.ndarray) -> np.ndarray:
    """|M| = V|Λ|Vᵀ for a symmetric float matrix, plus a small multiple of I (so that |M| ∓ M is
    positive definite with a margin the interval check can see)."""
    M = (M + M.T) / 2
    ev, vec = np.linalg.eigh(M)
    scale = float(np.abs(ev).max()) if ev.size else 0.0
    out = vec @ np.diag(np.abs(ev)) @ vec.T + (1e-9 * scale + 1e-300) * np.eye(M.shape[0])
    return (out + out.T) / 2  # exactly symmetric (float addition commutes): its quadratic form is the matrix


def _quadratic_part_matrix(A: np.ndarray, P: np.ndarray, H0: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Floats: W = −(AᵀP + PA) and S = Σ_j √P_jj |H_j| (the bound's two matrices, for hints)."""
    W = -(A.T @ P + P @ A)
    S = sum((math.sqrt(P[j, j]) * _abs_matrix(h) for j, h in H0.items()), np.zeros_like(P))
    return (W + W.T) / 2, S


def _definite_up_to(W: np.ndarray, S: np.ndarray) -> float:
    """The largest t with W − t S ≻ 0 (floats; W ≻ 0 assumed, inf when S = 0)."""
    L = np.linalg.cholesky(W)
    Li = np.linalg.inv(L)
    top = float(np.linalg.eigvalsh(Li @ S @ Li.T).max())
    return math.inf if top <= 0 else 1.0 / top


def dominating_matrix(H) -> tuple[list, str | None]:
    """Q (balls) with |ξᵀHξ| ≤ ξᵀQξ for every ξ and every symmetric matrix H in the ball matrix
    (H = Hm ± R): Q = |Hm| + diag(Σ_b R_ab), with |Hm| ∓ Hm ≻ 0 proven by interval LDLᵀ (|Hm| from a
    float eigen-decomposition: it only proposes) and |ξᵀΔξ| ≤ Σ_ab R_ab |ξ_a||ξ_b| ≤ Σ_a ξ_a² Σ_b R_ab.
    ([], reason) when the check fails."""
    k = len(H)
    mid = np.array([[float(x.mid()) for x in row] for row in H])
    absf = _abs_matrix(mid)
    mid_b = [[arb(H[a][b].mid()) for b in range(k)] for a in range(k)]
    Qa = [[arb(float(absf[a, b])) for b in range(k)] for a in range(k)]
    for sign in (1, -1):
        if not interval_positive_definite([[Qa[a][b] - sign * mid_b[a][b] for b in range(k)] for a in range(k)]):
            return [], "|Hm| -+ Hm > 0 could not be proven"
    rows = [round_up(float(sum((arb(H[a][b].rad()) for b in range(k)), arb(0)).upper())) for a in range(k)]
    return [[Qa[a][b] + (arb(rows[a]) if a == b else arb(0)) for b in range(k)] for a in range(k)], None


class QuadraticPart:
    """The near-origin bound of −V' for V = ξᵀPξ and ξ' = F(ξ), F(0) = 0, A = ∂F/∂ξ(0) (both exact).

    −V' = ξᵀWξ − 2ξᵀP N(ξ), W = −(AᵀP + PA), N = F − Aξ. For a component N_j that is not linear,
    N_j(0) = 0 and ∇N_j(0) = 0 exactly, so N_j(ξ) = ½ ξᵀ∇²F_j(ζ_j)ξ with ζ_j on the segment [0, ξ]
    (Taylor, Lagrange remainder); {V ≤ c} is convex, so ζ_j lies in its box hull B, where the
    interval Hessian H_j = Hm_j ± R_j is taken. Then, on {V ≤ c}:
    (i)   |ξᵀ∇²F_j(ζ_j)ξ| ≤ ξᵀQ_jξ, Q_j = |Hm_j| + diag(Σ_b (R_j)_ab): |ξᵀHm_jξ| ≤ ξᵀ|Hm_j|ξ (|Hm_j| ∓ Hm_j ≻ 0,
          interval LDLᵀ) and |ξᵀΔξ| ≤ Σ_ab R_ab |ξ_a||ξ_b| ≤ Σ_a ξ_a² Σ_b R_ab (2|ξ_a ξ_b| ≤ ξ_a² + ξ_b²);
    (ii)  |(Pξ)_j| ≤ √(P_jj) √V ≤ √(P_jj c) (Cauchy–Schwarz in the inner product of P);
    so −V' ≥ ξᵀ(W − √c Σ_j √P_jj Q_j)ξ, and −V' > 0 on {V ≤ c} \\ {0} when that matrix is positive
    definite (interval LDLᵀ). The comparison is a matrix one: the remainder is weighed against W
    direction by direction (where W is large, a large remainder is harmless), which a bound
    κV − K‖ξ‖³ throws away. No box is subdivided: one interval Hessian per nonlinear component.
    """

    PREC = 212  # bits for the interval LDLᵀ of ill-conditioned matrices (P's condition number ~ 1e5)

    def __init__(self, hessians: FieldHessians, P: sp.Matrix, A: sp.Matrix) -> None:
        self.hessians, self.k = hessians, hessians.k
        self.P = sp.Matrix(P)
        self.Pinv = self.P.inv()
        old, ctx.prec = ctx.prec, self.PREC
        try:
            self.W = ball_matrix(-(A.T * self.P + self.P * A))
            self.root_pjj = {j: arb(as_fmpq(self.P[j, j])).sqrt() for j in hessians.nonlinear}
        finally:
            ctx.prec = old
        self.Wf = np.array([[float(x.mid()) for x in row] for row in self.W])

    def hull(self, c: sp.Rational) -> tuple[float, ...]:
        return tuple(round_up(float((arb(as_fmpq(c * self.Pinv[i, i]))).sqrt().upper())) for i in range(self.k))

    def prove(self, c: sp.Rational) -> QuadraticPartProof:
        H = self.hessians.at(tuple((-h, h) for h in self.hull(c)))
        if H is None:
            return QuadraticPartProof(False, "the field's Hessian is not bounded on the box hull of the sublevel set", 0.0)
        k = self.k
        old, ctx.prec = ctx.prec, self.PREC
        try:
            S = [[arb(0)] * k for _ in range(k)]
            for j, h in H.items():
                Q, why = dominating_matrix(h)
                if why:
                    return QuadraticPartProof(False, f"component {j + 1}: {why}", 0.0)
                S = [[S[a][b] + self.root_pjj[j] * Q[a][b] for b in range(k)] for a in range(k)]
            root_c = arb(as_fmpq(c)).sqrt()
            M = [[self.W[a][b] - root_c * S[a][b] for b in range(k)] for a in range(k)]
            holds = interval_positive_definite(M)
        finally:
            ctx.prec = old
        Sf = np.array([[float(x.mid()) for x in row] for row in S])
        try:
            t = _definite_up_to(self.Wf, Sf)
            level_max = t * t
        except np.linalg.LinAlgError:
            level_max = 0.0
        if holds:
            return QuadraticPartProof(True, (
                f"-V' >= x'(W - sqrt(c) sum_j sqrt(P_jj) Q_j)x and that matrix is positive definite (interval LDL') "
                f"for c = {c}: W = -(A'P + PA) the exact quadratic part, Q_j >= |Hessian of F_j| on the box hull of "
                f"{{V <= {c}}} (Lagrange remainder of the {len(H)} nonlinear components: {', '.join(str(j + 1) for j in H)}); "
                "no box subdivision"), level_max)
        return QuadraticPartProof(False, (
            f"W - sqrt(c) sum_j sqrt(P_jj) Q_j is not proven positive definite at c = {float(c):.4g} (with this "
            f"box's Hessians it stays definite up to about V = {level_max:.4g})"), level_max)


def quadratic_part_estimate(A: np.ndarray, H0: dict[int, np.ndarray], weights, region: Region) -> tuple[float, float]:
    """Float estimates (hints) for the quadratic-part bound with these weights: c_max / c (c_max
    from the Hessians at 0, which only grow on a box; c the level the region allows) and how much
    of the region {V ≤ c} fills: for a ball the radius √(c / λ_max(P)) of the Euclidean ball inside
    it, for a box the smallest fraction √(c (P⁻¹)_ii) / h_i of a half-width it reaches; (−inf, 0)
    when unusable."""
    try:
        P = float_lyapunov(A, weights)
        ev = np.linalg.eigvalsh(P)
        if ev.min() <= 0:
            return -math.inf, 0.0
        W, S = _quadratic_part_matrix(A, P, H0)
        t = _definite_up_to(W, S)
        if region.kind == "ball":
            c = ev.min() * region.size[0] ** 2
            shape = math.sqrt(c / ev.max())
        else:
            Pinv = np.linalg.inv(P)
            c = min(h * h / Pinv[i, i] for i, h in enumerate(region.size))
            shape = min(math.sqrt(c * Pinv[i, i]) / h for i, h in enumerate(region.size))
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
        return -math.inf, 0.0
    if c <= 0:
        return -math.inf, 0.0
    return t * t / c, shape


# The Hessians on the hull box exceed those at 0 (velocities and angles range over the box): the
# weights are tried with an estimated margin of 4, then 16, then the largest margin found
QP_MARGINS = (4.0, 16.0, math.inf)


def quadratic_part_weights(A: np.ndarray, H0: dict[int, np.ndarray], region: Region, margin: float = 4.0):
    """Weights W = diag(w) for AᵀP + PA = −W (floats: a hint only; the proof decides): among those
    with an estimated c_max / c ≥ margin, the one whose {V ≤ c} fills the region best (see
    ``quadratic_part_estimate``: the sublevel set is the proven region of attraction); without
    any, the largest c_max / c. Block weights from {0.01, ..., 100}⁴, then a coordinate-wise
    refinement. Returns (weights or None, the estimated c_max / c)."""
    def key(w):
        ratio, fill = quadratic_part_estimate(A, H0, w, region)
        return ((1, fill) if ratio >= margin else (0, ratio)), ratio

    k = A.shape[0]
    n = k // 4  # the article's x has four blocks of n coordinates
    best, score, ratio = None, (0, -math.inf), -math.inf
    for w in itertools.product((0.01, 0.1, 1.0, 10.0, 100.0), repeat=4):
        w = np.repeat(np.array(w), n)
        s, r = key(w)
        if s > score:
            best, score, ratio = w, s, r
    if best is None:
        return None, ratio
    for _ in range(3):
        improved = False
        for i in range(k):
            for f in (0.1, 0.3, 3.0, 10.0):
                w = best.copy()
                w[i] *= f
                s, r = key(w)
                if s[0] > score[0] or (s[0] == score[0] and s[1] > score[1] * (1 + 1e-6)):
                    best, score, ratio, improved = w, s, r, True
        if not improved:
            break
    return best, ratio


def is_linear(f: sp.Expr, xi) -> bool:
    """f is a polynomial of degree ≤ 1 in ξ with number coefficients, so its Hessian is exactly 0
    (an exact structural test; False when unsure, which only costs an interval Hessian)."""
    try:
        poly = sp.Poly(sp.expand(f), *xi)
    except sp.PolynomialError:
        return False
    return poly.total_degree() <= 1 and not any(c.free_symbols for c in poly.coeffs())
