"""Sound bounds of properties P1-P3: d_m, d_M (Eq. (48)), k_c (Eq. (50)), k_g, k_v (Eqs. (51)-(52)).

Each bound is computed by interval (ball) arithmetic with python-flint's ``arb`` over boxes that
cover the configuration space: one period [0, 2π] of every coordinate on which the quantity
depends periodically, the plant's declared ``ranges`` for the others. A box's bound holds for
every q in it (arb encloses every elementary function rigorously, and positive definiteness of a
whole interval matrix is proven by an interval LDLᵀ whose pivots are all certainly positive).
Branch and bound refines the worst box until the bound is within a tolerance of the best value
sampled at box centres; the samples are only used to report how tight the bound is.

What each number bounds:
- d_m ≤ inf_q λ_min(D(q)),  d_M ≥ sup_q λ_max(D(q))               (Eq. (48))
- k_c ≥ sup_q sqrt(Σ_ijk c_ijk(q)²) ≥ sup ‖C(q, y)‖₂ / ‖y‖          (Eq. (50), by Cauchy–Schwarz)
- k_g ≥ sup_q ‖∂²V/∂q²‖₂,  k_v ≥ sup_q ‖∂V/∂q‖₂                   (Eqs. (51)-(52))
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp
from flint import arb

from nlverify.model.system import as_sympy
from nlverify.model.euler_lagrange import ELData, christoffel
from nlverify.interval.balls import ArbEvaluator, Unsupported

__all__ = ["Bound", "Unbounded", "Unsupported", "ArbEvaluator", "configuration_domain", "el_bounds",
           "bound_d_m", "bound_d_M", "bound_k_c", "bound_k_g", "bound_k_v", "interval_positive_definite",
           "matrix_min_eig_lower"]

_TWO_PI = 2 * math.pi
_PAD = 1e-9  # the top-level angle interval is [−pad, 2π + pad]: a float cover of one full period


class Unbounded(Exception):
    """The quantity depends non-periodically on a coordinate that has no declared range."""


@dataclass(frozen=True)
class Bound:
    """One sound bound: ``value`` is a lower (``side = 'lower'``) or upper bound, or None."""

    name: str
    side: str
    value: float | None
    best_sample: float | None
    method: str
    boxes: int = 0
    reason: str | None = None

    @property
    def gap(self) -> float | None:
        if self.value is None or self.best_sample is None:
            return None
        return abs(self.best_sample - self.value)

    def as_evidence(self) -> dict:
        out = {"value": self.value, "side": self.side, "method": self.method,
               "best_sampled": self.best_sample, "gap_to_best_sampled": self.gap, "boxes": self.boxes}
        if self.reason:
            out["reason"] = self.reason
        return out


def _down(x: float) -> float:
    return math.nextafter(math.nextafter(x, -math.inf), -math.inf)


def _up(x: float) -> float:
    return math.nextafter(math.nextafter(x, math.inf), math.inf)


def _lower(x: arb) -> float:
    return _down(float(x.lower()))


def _upper(x: arb) -> float:
    return _up(float(x.upper()))


def _is_periodic(exprs: Sequence[sp.Expr], x: sp.Symbol) -> bool:
    shifted = {x: x + 2 * sp.pi}
    return all(sp.simplify(e.xreplace(shifted) - e) == 0 for e in exprs if e.has(x))


def configuration_domain(exprs: Sequence[sp.Expr], el: ELData) -> dict[sp.Symbol, tuple[float, float]]:
    """The box to cover for ``exprs``: one period for periodic coordinates, ``ranges`` otherwise."""
    domain: dict[sp.Symbol, tuple[float, float]] = {}
    free = set().union(*(as_sympy(e).free_symbols for e in exprs)) if exprs else set()
    for x in el.q:
        if x not in free:
            continue
        if x in el.ranges:
            lo, hi = el.ranges[x]
            domain[x] = (_down(float(lo)), _up(float(hi)))
        elif _is_periodic(exprs, x):
            domain[x] = (-_PAD, _TWO_PI + _PAD)
        else:
            raise Unbounded(f"depends on {x.name} non-periodically and plant.ranges gives no range for it")
    other = free - set(el.q)
    if other:
        raise Unsupported(f"depends on {sorted(map(str, other))}, not only on the coordinates")
    return domain


Box = tuple[tuple[float, float], ...]


def _balls(box: Box, variables) -> dict:
    # the ball is the hull of the two exact float endpoints: no rounding of a midpoint can
    # leave a sliver of the box uncovered
    return {x: arb(lo).union(arb(hi)) for x, (lo, hi) in zip(variables, box)}


def _centre(box: Box, variables) -> dict:
    return {x: arb((lo + hi) / 2) for x, (lo, hi) in zip(variables, box)}


def _split(box: Box) -> tuple[Box, Box]:
    widths = [hi - lo for lo, hi in box]
    i = int(np.argmax(widths))
    lo, hi = box[i]
    mid = (lo + hi) / 2
    a, b = list(box), list(box)
    a[i] = (lo, mid)
    b[i] = (mid, hi)
    return tuple(a), tuple(b)


def _minimize(domain: Mapping[sp.Symbol, tuple[float, float]], box_lower: Callable, point_value: Callable,
              rel_tol: float, max_boxes: int) -> tuple[float, float, int]:
    """Branch and bound: a sound lower bound of min over the domain, and the best sampled value."""
    variables = tuple(domain)
    root: Box = tuple(domain[x] for x in variables)
    if not variables:
        lower = box_lower({})
        value = point_value({})
        return lower, value, 1
    initial = [root]
    for _ in range(2 * len(variables)):  # start from a grid: fewer pathological first boxes
        initial = [half for box in initial for half in _split(box)]
    heap = []
    best = math.inf
    count = 0
    for box in initial:
        lb = box_lower(_balls(box, variables))
        best = min(best, point_value(_centre(box, variables)))
        heapq.heappush(heap, (lb, count, box))
        count += 1
    while heap and count < max_boxes:
        lb, _, box = heap[0]
        if best - lb <= rel_tol * max(abs(best), 1e-6) + 1e-12:
            break
        heapq.heappop(heap)
        for half in _split(box):
            hl = box_lower(_balls(half, variables))
            best = min(best, point_value(_centre(half, variables)))
            heapq.heappush(heap, (hl, count, half))
            count += 1
    return heap[0][0], best, count


def interval_positive_definite(M: Sequence[Sequence[arb]]) -> bool:
    """Every symmetric matrix inside the ball matrix M is positive definite (interval LDLᵀ)."""
    n = len(M)
    A = [list(row) for row in M]
    for k in range(n):
        pivot = A[k][k]
        if not pivot > 0:
            return False
        for i in range(k + 1, n):
            factor = A[i][k] / pivot
            for j in range(k + 1, n):
                A[i][j] = A[i][j] - factor * A[k][j]
    return True


def matrix_min_eig_lower(M: Sequence[Sequence[arb]]) -> float:
    """A sound lower bound of λ_min over the ball matrix M = Mc + Δ (−inf when it cannot be proven).

    Weyl: λ_min(Mc + Δ) ≥ λ_min(Mc) − ‖Δ‖₂, and for symmetric Δ with |Δ_ij| ≤ r_ij,
    ‖Δ‖₂ ≤ max_i Σ_j r_ij. λ_min(Mc) ≥ μ − η is proven by an interval LDLᵀ of the point matrix
    Mc − (μ − η) I (μ a floating-point estimate), so no floating-point eigenvalue decides anything.
    Interval LDLᵀ of the whole box would suffer from the dependency problem; Weyl does not.
    """
    n = len(M)
    if not all(x.is_finite() for row in M for x in row):
        return -math.inf
    # Mc: the symmetrized midpoints (as balls, so the averaging itself is rigorous); the true
    # symmetric matrix differs from Mc by a symmetric Δ with |Δ_ij| ≤ r_ij + |m_ij − m_ji| / 2
    mids = [[(arb(M[i][j].mid()) + arb(M[j][i].mid())) / 2 for j in range(n)] for i in range(n)]
    mid = np.array([[float(x.mid()) for x in row] for row in mids])
    mu = float(np.linalg.eigvalsh(mid).min())
    scale = 1.0 + float(np.abs(mid).max())
    spread_up = 0.0
    for i in range(n):
        row = arb(0)
        for j in range(n):
            row += arb(M[i][j].rad()) + abs(arb(M[i][j].mid()) - arb(M[j][i].mid())) / 2
        spread_up = max(spread_up, _upper(row))  # upper ends of balls, rounded up: a true maximum
    spread = arb(spread_up)
    for eta in (1e-13 * scale, 1e-10 * scale, 1e-7 * scale):
        t = arb(mu) - arb(eta)
        shifted = [[mids[i][j] - (t if i == j else arb(0)) for j in range(n)] for i in range(n)]
        if interval_positive_definite(shifted):
            return _lower(t - spread)
    return -math.inf


def _centred_min_eig_lower(values: Mapping[sp.Symbol, arb], evals, slopes) -> float:
    """A sound lower bound of λ_min(M(q)) over the box ``values`` by a preconditioned centred form.

    Weyl's bound on the natural enclosure takes the first-order variation with absolute values;
    for an ill-conditioned D (a three-link arm: λ_min ≈ 0.002 against λ_max ≈ 0.85) it never
    proves positivity, and near a flat extremum it converges only linearly. Here, with q_c the
    box centre: M(q) = M(q_c) + Σ_i ∂_iM(ξ)(q_i − q_ci) entrywise (mean value theorem on the
    convex box), so M(q) − tI lies in A = M(q_c) − tI + Σ_i ∂_iM(box)·[−r_i, r_i]. With a shift t
    just below λ_min(M(q_c)) and S = Q (Λ − t)^(-1/2) from the floats M(q_c) ≈ QΛQᵀ (S is used as
    exact numbers, so it costs no rigour), SᵀAS has midpoint ≈ I; Weyl gives λ_min(SᵀAS) ≥ p, so
    M(q) − tI ⪰ p (SSᵀ)⁻¹, and λ_min(M(q)) ≥ t + p / λ_max(SᵀS) (p > 0) or t + p / λ_min(SᵀS)
    (p ≤ 0), with λ(SᵀS) enclosed by Gershgorin. Returns −inf when it cannot bound.
    """
    centre = {x: arb(float(b.mid())) for x, b in values.items()}
    Mc = [[e(centre) for e in row] for row in evals]
    n = len(Mc)
    if not all(x.is_finite() for row in Mc for x in row):
        return -math.inf
    A = [row[:] for row in Mc]
    spread = np.zeros((n, n))
    for x, slope in zip(values, slopes):
        r = _upper(abs(values[x] - centre[x]))
        G = [[e(values) for e in row] for row in slope]
        if not all(g.is_finite() for row in G for g in row):
            return -math.inf
        delta = arb(0, r)
        A = [[A[i][j] + G[i][j] * delta for j in range(n)] for i in range(n)]
        spread += np.array([[abs(float(g.mid())) + float(g.rad()) for g in row] for row in G]) * r
    mid = np.array([[float(x.mid()) for x in row] for row in Mc])
    lam, Q = np.linalg.eigh((mid + mid.T) / 2)
    # the shifts: below λ_min(M(q_c)) by about the first-order variation (SᵀAS stays near I), and
    # no shift when M(q_c) ≻ 0 (relative perturbation of an ill-conditioned D); the best one wins
    eta = float(np.abs(spread).sum(axis=1).max()) + 1e-12 * (1.0 + float(np.abs(mid).max()))
    shifts = [float(lam.min()) - eta] + ([0.0] if lam.min() > 0 else [])
    return max(_shifted_lower(A, lam, Q, t) for t in shifts)


def _shifted_lower(A, lam, Q, t: float) -> float:
    """λ_min over the ball matrix A is at least t + p / λ(SᵀS), S = Q (Λ − t)^(-1/2) (see above)."""
    n = len(A)
    scale = lam - t
    if not scale.min() > 0:
        return -math.inf
    S = [[arb(float(v)) for v in row] for row in Q / np.sqrt(scale)]
    At = [[A[i][j] - (arb(t) if i == j else arb(0)) for j in range(n)] for i in range(n)]
    P = [[sum((S[k][i] * At[k][l] * S[l][j] for k in range(n) for l in range(n)), arb(0)) for j in range(n)]
         for i in range(n)]
    p = matrix_min_eig_lower(P)
    if not math.isfinite(p):
        return -math.inf
    T = [[sum((S[k][i] * S[k][j] for k in range(n)), arb(0)) for j in range(n)] for i in range(n)]
    off = [sum((abs(T[i][j]) for j in range(n) if j != i), arb(0)) for i in range(n)]
    if p > 0:
        top = max(_upper(T[i][i] + off[i]) for i in range(n))
        return _lower(arb(t) + arb(p) / arb(top))
    low = min(_lower(T[i][i] - off[i]) for i in range(n))
    if not low > 0:
        return -math.inf
    return _lower(arb(t) + arb(p) / arb(low))


def _point_min_eig(M: Sequence[Sequence[arb]]) -> float:
    mid = np.array([[float(x.mid()) for x in row] for row in M])
    return float(np.linalg.eigvalsh((mid + mid.T) / 2).min())


def _identically_zero(e: sp.Expr) -> bool:
    """simplify(e) == 0, after a cheap proof of the common answer: a ball that excludes 0 at one
    point shows e is not identically zero (simplify of a trigonometric entry costs ~0.1 s)."""
    e = as_sympy(e)
    if e == 0:
        return True
    free = sorted(e.free_symbols, key=lambda x: x.name)
    try:
        ball = ArbEvaluator(e, free)({x: arb(k + 2) / 7 for k, x in enumerate(free)})
        if ball.is_finite() and not ball.contains(0):
            return False
    except (Unsupported, ZeroDivisionError, ValueError):
        pass
    return sp.simplify(e) == 0


def _matrix_evaluators(matrix: sp.MatrixBase, variables) -> list[list[ArbEvaluator]]:
    return [[ArbEvaluator(matrix[i, j], variables) for j in range(matrix.cols)] for i in range(matrix.rows)]


def _eig_bound(name: str, matrix: sp.MatrixBase, el: ELData, side: str, rel_tol: float,
               max_boxes: int, method: str) -> Bound:
    """Lower bound of inf λ_min(M) (side 'lower') or upper bound of sup λ_max(M) (side 'upper')."""
    sign = 1 if side == "lower" else -1
    matrix = sp.Matrix(matrix) * sign
    if all(_identically_zero(e) for e in matrix):
        return Bound(name, side, 0.0, 0.0, "exact: the matrix is identically zero")
    try:
        domain = configuration_domain(list(matrix), el)
        evals = _matrix_evaluators(matrix, tuple(domain))
    except (Unbounded, Unsupported) as exc:
        return Bound(name, side, None, None, method, reason=str(exc))
    slopes = None
    if all(e.is_polynomial(*domain) or not e.has(sp.Abs, sp.sign, sp.Piecewise, sp.Min, sp.Max)
           for e in matrix):
        try:  # the centred form needs the entries' derivatives (smooth entries only: no abs, sign, sat)
            slopes = [_matrix_evaluators(matrix.diff(x), tuple(domain)) for x in domain]
        except (Unsupported, ValueError, TypeError):
            slopes = None

    def box_lower(values):
        weyl = matrix_min_eig_lower([[e(values) for e in row] for row in evals])
        if slopes is None:
            return weyl
        return max(weyl, _centred_min_eig_lower(values, evals, slopes))

    def point(values):
        return _point_min_eig([[e(values) for e in row] for row in evals])

    lb, best, count = _minimize(domain, box_lower, point, rel_tol, max_boxes)
    if not math.isfinite(lb):
        return Bound(name, side, None, sign * best, method, count,
                     reason="the interval enclosure did not converge within the box budget")
    return Bound(name, side, sign * lb, sign * best, method, count)


_METHOD_EIG = ("arb interval LDL' of D(q) - t I over boxes covering one period of the angles and plant.ranges "
               "(branch and bound)")


def bound_d_m(el: ELData, numeric: Callable, rel_tol: float = 1e-3, max_boxes: int = 4000) -> Bound:
    """d_m ≤ inf_q λ_min(D(q)) (Eq. (48))."""
    return _eig_bound("d_m", numeric(sp.Matrix(el.D)), el, "lower", rel_tol, max_boxes, _METHOD_EIG)


def bound_d_M(el: ELData, numeric: Callable, rel_tol: float = 1e-3, max_boxes: int = 4000) -> Bound:
    """d_M ≥ sup_q λ_max(D(q)) (Eq. (48))."""
    return _eig_bound("d_M", numeric(sp.Matrix(el.D)), el, "upper", rel_tol, max_boxes, _METHOD_EIG)


def _sup_bound(name: str, exprs: Sequence[sp.Expr], el: ELData, box_upper, point_value,
               rel_tol: float, max_boxes: int, method: str, report=None) -> Bound:
    if all(_identically_zero(e) for e in exprs):  # V = 0: k_v is exactly 0 (it printed 3.1e-162)
        return Bound(name, "upper", 0.0, 0.0, "exact: identically zero")
    try:
        domain = configuration_domain(list(exprs), el)
        evals = [ArbEvaluator(e, tuple(domain)) for e in exprs]
    except (Unbounded, Unsupported) as exc:
        return Bound(name, "upper", None, None, method, reason=str(exc))
    lb, best, count = _minimize(domain, lambda v: -box_upper([e(v) for e in evals]),
                                lambda v: -point_value([e(v) for e in evals]), rel_tol, max_boxes)
    if report is not None:  # the sampled value of the quantity itself, not of its bound's surrogate
        best = -max(report([e(v) for e in evals]) for v in _grid(domain))
    if not math.isfinite(lb):
        return Bound(name, "upper", None, -best, method, count,
                     reason="the interval enclosure did not converge within the box budget")
    return Bound(name, "upper", -lb, -best, method, count)


def _grid(domain: Mapping[sp.Symbol, tuple[float, float]], total: int = 1024) -> list[dict]:
    """Sample points on a regular grid of the domain (about ``total`` of them)."""
    variables = tuple(domain)
    if not variables:
        return [{}]
    per = max(2, int(round(total ** (1 / len(variables)))))
    axes = [np.linspace(lo, hi, per) for lo, hi in (domain[x] for x in variables)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return [{x: arb(float(m.flat[i])) for x, m in zip(variables, mesh)} for i in range(mesh[0].size)]


def _norm_upper(values: Sequence[arb]) -> float:
    total = arb(0)
    for v in values:
        total += v**2
    if not total.is_finite():
        return math.inf
    return _up(math.sqrt(max(_upper(total), 0.0)))


def _norm_mid(values: Sequence[arb]) -> float:
    return math.sqrt(sum(float(v.mid()) ** 2 for v in values))


def bound_k_v(el: ELData, numeric: Callable, rel_tol: float = 1e-3, max_boxes: int = 4000) -> Bound:
    """k_v ≥ sup_q ‖∂V/∂q‖₂ (Eq. (52))."""
    g = [numeric(e) for e in el.g]
    return _sup_bound("k_v", g, el, _norm_upper, _norm_mid, rel_tol, max_boxes,
                      "arb enclosure of |dV/dq| over boxes covering one period of the angles and plant.ranges "
                      "(branch and bound)")


def bound_k_c(el: ELData, numeric: Callable, rel_tol: float = 1e-3, max_boxes: int = 4000) -> Bound:
    """k_c ≥ sup_q sqrt(λ_max(G(q))), G_il = Σ_jk c_ijk c_ljk, so ‖C(q, y)‖₂ ≤ k_c ‖y‖ (Eq. (50)).

    ‖C(q, y)‖₂ ≤ ‖C(q, y)‖_F and ‖C(q, y)‖_F² = Σ_kj (Σ_i c_ijk y_i)² = yᵀ G(q) y ≤ λ_max(G) ‖y‖².
    The sampled value reported is sup_q max_‖y‖=1 ‖C(q, y)‖₂ on a grid, the quantity itself, so
    the gap shows what the Frobenius step gives away.
    """
    n = el.n
    c = {(i, j, k): sp.expand(numeric(christoffel(el.D, el.q, i, j, k)))
         for i in range(n) for j in range(n) for k in range(n)}
    G = sp.Matrix(n, n, lambda i, l: sp.expand(sum(c[i, j, k] * c[l, j, k] for j in range(n) for k in range(n))))
    method = ("arb interval LDL' of the Gram matrix of the Christoffel symbols (Frobenius bound of C) over "
              "boxes covering one period of the angles and plant.ranges; sampled value: spectral norm of C(q, y) "
              "over unit y on a grid")
    gram = _eig_bound("k_c", G, el, "upper", rel_tol, max_boxes, method)
    if gram.value is None:
        return gram
    value = 0.0 if gram.value == 0.0 else _up(math.sqrt(max(gram.value, 0.0)))
    flat = [c[i, j, k] for i in range(n) for j in range(n) for k in range(n)]
    try:
        domain = configuration_domain(flat, el)
        evals = [ArbEvaluator(e, tuple(domain)) for e in flat]
    except (Unbounded, Unsupported):
        return Bound("k_c", "upper", value, None, method, gram.boxes)
    directions = np.array(_sphere(n))
    best = 0.0
    for point in _grid(domain, 256):
        t = np.array([float(e(point).mid()) for e in evals]).reshape(n, n, n)  # [i, j, k]
        # all directions at once: the largest singular value of each C(q, y) (the spectral norm)
        mats = np.einsum("ijk,mi->mkj", t, directions)
        best = max(best, float(np.linalg.svd(mats, compute_uv=False).max()))
    return Bound("k_c", "upper", value, best, method, gram.boxes)


def _sphere(n: int, count: int = 64) -> list[np.ndarray]:
    if n == 1:
        return [np.array([1.0])]
    rng = np.random.default_rng(0)
    pts = [np.eye(n)[i] for i in range(n)]
    if n == 2:
        pts += [np.array([math.cos(a), math.sin(a)]) for a in np.linspace(0, math.pi, count)]
    else:
        raw = rng.normal(size=(count * n, n))
        pts += list(raw / np.linalg.norm(raw, axis=1, keepdims=True))
    return pts


def gradient_jump_reason(V: sp.Expr) -> str | None:
    """Why the Hessian of V need not say anything about its gradient (None when it does).

    sat's derivative is the almost-everywhere one (a Piecewise 1 or 0), and sympy differentiates a
    Piecewise branch by branch, so the jumps of ∂V/∂q where a saturation switches leave no trace
    (no delta) in ∂²V/∂q²: for V = 5 sat(q) the Hessian is exactly 0 while g jumps by 5 at
    |q| = 1. A Lipschitz constant (k_g) or a convexity bound read off that Hessian is then false.
    (abs and sign differentiate to sign and DiracDelta, which the interval evaluators refuse.)"""
    from nlverify.symbols.parse import sat

    if as_sympy(V).has(sat, sp.Piecewise):
        return ("the potential contains sat(.): its gradient may jump where the saturation switches, and the "
                "Hessian (taken almost everywhere) does not bound it; write the potential without sat")
    return None


def bound_k_g(el: ELData, numeric: Callable, rel_tol: float = 1e-3, max_boxes: int = 4000) -> Bound:
    """k_g ≥ sup_q ‖∂²V/∂q²‖₂ = sup_q max(λ_max, −λ_min) of the Hessian (Eq. (51)); the sup of the
    Hessian is the Lipschitz constant of g only when g has no jumps (``gradient_jump_reason``)."""
    method = ("arb interval LDL' of the Hessian of V (both eigenvalue ends) over boxes covering one period of the "
              "angles and plant.ranges")
    jump = gradient_jump_reason(numeric(el.V))
    if jump is not None:
        return Bound("k_g", "upper", None, None, method, reason=jump)
    H = numeric(sp.hessian(el.V, el.q))
    upper = _eig_bound("k_g", H, el, "upper", rel_tol, max_boxes, "")
    lower = _eig_bound("k_g", H, el, "lower", rel_tol, max_boxes, "")
    if upper.value is None or lower.value is None:
        return Bound("k_g", "upper", None, None, method, upper.boxes + lower.boxes,
                     reason=upper.reason or lower.reason)
    value = max(upper.value, -lower.value, 0.0)
    best = max(upper.best_sample, -lower.best_sample, 0.0)
    return Bound("k_g", "upper", value, best, method, upper.boxes + lower.boxes)


_BOUNDS = {"d_m": bound_d_m, "d_M": bound_d_M, "k_c": bound_k_c, "k_g": bound_k_g, "k_v": bound_k_v}


def el_bounds(el: ELData, numeric: Callable, names: Sequence[str] = tuple(_BOUNDS),
              rel_tol: float = 1e-3, max_boxes: int = 4000) -> dict[str, Bound]:
    """The requested bounds of P1-P3 for the plant, keyed by name."""
    return {name: _BOUNDS[name](el, numeric, rel_tol, max_boxes) for name in names}
