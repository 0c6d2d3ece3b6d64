"""Regional certificates for the article's output-feedback EL loops (issue 4, §5; seed Props. 7, 8).

PD + observer (Eqs. (75)-(77), Proposition 8) and PI²D (Eqs. (68)-(73), Proposition 7) measure
positions only; their results are semiglobal (Prop. 7) or a uniform ultimate bound (Prop. 8), and
the proofs in the cited papers use gain bounds that are far from any practical design. No
closed-form energy template with cross terms was derived here whose derivative is a clean
identity for these loops (the observer error enters the plant through Kd ê', the filter state
through Kd ϑ, and neither cancels against the kinetic energy as the PID integrator does). So the
certificate is the quadratic V of the linearization, stated in the article's coordinates:

- pd_observer: ξ = (e, e', ê, ê'), e = ỹ = Bᵀ(q − q_d), the x of Prop. 8 (w = ê' − Ld(e − ê));
- pi2d: ξ = (q̃, q', ϑ, v − u*), the x of Prop. 7 (qc = ϑ − B_f y, u* = g(q_d)).

X = X0 + Mξ with M exact and invertible, ξ' = M⁻¹F(X0 + Mξ). P solves AᵀP + PA = −diag(w) for the
float Jacobian A at 0 (weights w chosen on floats) and is rounded to rationals: a float only
*proposes* P; P ≻ 0 is exact (LDLᵀ over QQ) and every decrease is proven by arb interval
arithmetic, never sampled.

LAS on a region R (ball or box in ξ): c is the largest level with {V ≤ c} ⊆ R (exact:
c = λ_min-bound · r² for a ball, min_i h_i² / (P⁻¹)_ii for a box), and −V' > 0 on {V ≤ c} \\ {0},
proven first by ``QuadraticPart`` (−V' ≥ ξᵀ(W − √c Σ_j √P_jj Q_j)ξ: the exact quadratic part
W = −(AᵀP + PA) against interval Hessians of the field on the hull of {V ≤ c}, Lagrange remainder;
one positive-definiteness check, no subdivision), else by the box cover of ``interval.prover.SublevelProver``.

UUB (Prop. 8 as stated: no gravity compensation, friction and load disturbance bounded): the
nominal loop F0 (with u* and without the bounded terms) plus G(ξ)δ, G = (0, D⁻¹, 0, 0)-part,
δ = −B u*_dropped − F(q') − T with ‖δ‖ ≤ Δ(ξ) = ‖B u*‖ + k_t + k_f1 + k_f2‖q'‖ (Eq. (74)). Then
V' ≤ −a(ξ) + 2‖h(ξ)‖Δ(ξ), a = −2ξᵀP F0, h = Gᵀ P ξ (Cauchy–Schwarz), and the claim is proven
when this is < 0 on the annulus {c1 ≤ V ≤ c2}: {V ≤ c2} is invariant, every trajectory from it
enters {V ≤ c1} within (c2 − c1)/m (m the proven decay rate on the annulus) and stays there. The
ultimate bound is η = √(c1 / λ_min(P)) and the initial ball has radius √(c2 / λ_max(P)).
That annulus box cover is the fallback; ``EllipsoidUUB`` is tried first: the constant −B u* moves
the equilibrium, so V = (ξ − ξ*)ᵀP(ξ − ξ*) about the rest point ξ*, and V' < 0 outside an explicit
ellipsoid from matrix bounds (interval Jacobian on the box hull, interval LDLᵀ), no subdivision.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp
from flint import arb, arb_mat

from nlverify.budget import Budget
from nlverify.interval.boxes import Region
from nlverify.interval.cover import Settle, cover
from nlverify.model.system import Model
from nlverify.symbols.names import as_sympy
from nlverify.symbols.printer import format_expr
from nlverify.interval.balls import ArbEvaluator, Unsupported
from nlverify.interval.boxes import box_ball_map
from nlverify.interval.outward import round_down, round_up
from nlverify.interval.matrix import interval_positive_definite
from nlverify.interval.prover import SublevelProver
from nlverify.theory.energy.templates import Step
from nlverify.exact.decide import decide_zero
from nlverify.interval.hurwitz import routh_hurwitz
from nlverify.exact.eigen import containment_factor, eigenvalue_bound
from nlverify.exact.ldl import positive_definite
from nlverify.exact.rounding import above, as_fmpq, as_sympy as rational, below, nearest

__all__ = ["REGION_KINDS", "Coordinates", "EllipsoidUUB", "QuadraticV", "RegionalProof", "UUBProof", "article_coordinates",
           "quadratic_v", "prove_regional", "prove_uub", "uub_system"]

REGION_KINDS = ("pd_observer", "pi2d")


class Refused(Exception):
    """The certificate cannot be set up (the reason is the message)."""


@dataclass(frozen=True)
class Coordinates:
    """X = X0 + M ξ: the loop's states X (plant then controller) in the article's coordinates ξ."""

    xi: tuple[sp.Symbol, ...]
    names: tuple[str, ...]
    X0: tuple[sp.Expr, ...]
    M: sp.ImmutableMatrix
    meaning: str

    def substitution(self, states) -> dict:
        shift = sp.Matrix(self.M) * sp.Matrix(self.xi)
        return {s: x0 + d for s, x0, d in zip(states, self.X0, shift)}


def _num_matrix(model: Model, M) -> sp.Matrix:
    return sp.Matrix(model.numeric(sp.Matrix(M)))


def article_coordinates(model: Model) -> Coordinates:
    """Prop. 8's x = (e, e', ê, ê') for pd_observer; Prop. 7's x = (q̃, q', ϑ, v − u*) for pi2d."""
    el = model.plant.structure
    control = model.controller.structure
    loop = model.closed_loop
    n, m = el.n, el.m
    if n != m:
        raise Refused("the article's coordinates need a fully actuated arm (m = n); this plant has "
                      f"m = {m} < n = {n}")
    Bt = _num_matrix(model, el.B).T
    k = {key: _num_matrix(model, v) for key, v in control.gains.items()}
    X0 = tuple(sp.nsimplify(model.numeric(as_sympy(v))) if model.numeric(as_sympy(v)).has(sp.Float)
               else model.numeric(as_sympy(v)) for v in loop.equilibrium)
    Z, I = sp.zeros(n, n), sp.eye(n)
    qn = [s.name for s in el.q]
    if control.kind == "pd_observer":
        # w = ê' − Ld(Bᵀq̃ − ê): rows (q̃, q', ê, w) in terms of ξ = (e, e', ê, ê'), with q̃ = B⁻ᵀ e
        Binv_t = Bt.inv()
        M = sp.Matrix.vstack(sp.Matrix.hstack(Binv_t, Z, Z, Z), sp.Matrix.hstack(Z, Binv_t, Z, Z),
                             sp.Matrix.hstack(Z, Z, I, Z), sp.Matrix.hstack(-k["ld"], Z, k["ld"], I))
        names = ([f"e{i + 1}" for i in range(n)] + [f"de{i + 1}" for i in range(n)]
                 + [f"e_hat{i + 1}" for i in range(n)] + [f"de_hat{i + 1}" for i in range(n)])
        meaning = ("x = (e, e', e_hat, e_hat') of Proposition 8: e = B'(q - q_d), e_hat the estimate, "
                   "e_hat' = w + Ld(e - e_hat)")
    elif control.kind == "pi2d":
        # qc − qc0 = ϑ − B_f Bᵀ q̃, v − u* = z: rows (q̃, q', v, qc) in terms of ξ = (q̃, q', ϑ, z)
        M = sp.Matrix.vstack(sp.Matrix.hstack(I, Z, Z, Z), sp.Matrix.hstack(Z, I, Z, Z),
                             sp.Matrix.hstack(Z, Z, Z, I), sp.Matrix.hstack(-k["b"] * Bt, Z, I, Z))
        names = ([f"{q}_err" for q in qn] + [s.name for s in el.dq] + [f"theta{i + 1}" for i in range(n)]
                 + [f"z{i + 1}" for i in range(n)])
        meaning = ("x = (q - q_d, q', theta, v - u*) of Proposition 7: theta = qc + B_f y the filter output, "
                   "u* = g(q_d)")
    else:
        raise Refused(f"no article coordinates for controller kind '{control.kind}'")
    if not all(e.is_Rational for e in M):
        raise Refused("the gains are not exact rationals after substituting parameters")
    xi = tuple(sp.Symbol(f"xi_{nm}", real=True) for nm in names)
    return Coordinates(xi, tuple(names), X0, sp.ImmutableMatrix(M), meaning)


def transformed_field(model: Model, coords: Coordinates, field_: sp.Matrix | None = None) -> sp.Matrix:
    """ξ' = M⁻¹ F(X0 + Mξ), parameters substituted (exact)."""
    loop = model.closed_loop
    F = sp.Matrix(model.numeric(sp.Matrix(loop.f if field_ is None else field_)))
    if F.has(sp.Float):
        F = F.applyfunc(lambda e: sp.nsimplify(e, rational=True))
    sub = coords.substitution(loop.states)
    Fx = F.xreplace(sub)
    out = sp.Matrix(coords.M).inv() * Fx
    extra = set().union(*(e.free_symbols for e in out)) - set(coords.xi)
    if extra:
        raise Refused(f"the loop has symbols other than its states after substituting parameters: "
                      f"{sorted(map(str, extra))}")
    return out


# -- the quadratic V ----------------------------------------------------------------------------
@dataclass(frozen=True)
class QuadraticV:
    P: sp.ImmutableMatrix
    V: sp.Expr
    pd: str
    mu_min: sp.Rational
    mu_max: sp.Rational
    hurwitz: str


def proposed(x: float) -> sp.Rational:
    """A float proposal (an entry of P or T, a rest point) as the rational a proof then checks."""
    return rational(nearest(float(x)))


def eigenvalue_bounds(P: sp.Matrix) -> tuple[sp.Rational, sp.Rational]:
    """Rationals 0 < μ_min ≤ λ_min(P) and μ_max ≥ λ_max(P), proven by exact LDLᵀ (``exact.eigen``);
    Refused when either cannot be proven (or μ_min is not positive: P is then of no use)."""
    mu_max = eigenvalue_bound(P, "upper")
    if mu_max is None:
        raise Refused("could not prove a rational bound on the largest eigenvalue of P")
    mu_min = eigenvalue_bound(P, "lower")
    if mu_min is None or not mu_min > 0:
        raise Refused("could not prove a positive rational bound on the smallest eigenvalue of P")
    return mu_min, mu_max


def level_below(c: sp.Rational) -> sp.Rational:
    """c rounded down to 7 significant digits, from c itself: its float may lie above c."""
    return rational(below(Fraction(c)))


def level_above(c) -> sp.Rational:
    """c (a rational, or a float already rounded outward) rounded up to 7 significant digits."""
    return rational(above(Fraction(c)))


def hurwitz_or_refuse(A_exact: sp.Matrix) -> str:
    hurwitz, why = routh_hurwitz(A_exact)
    if hurwitz is False:
        raise Refused(f"the linearization at the set-point is not Hurwitz ({why}): no quadratic V of the "
                      "linearization can prove stability (with an eigenvalue in Re s > 0 the set-point is unstable)")
    if hurwitz is None:
        raise Refused(f"could not decide whether the linearization is Hurwitz ({why})")
    return why


def float_lyapunov(A: np.ndarray, weights) -> np.ndarray:
    from scipy.linalg import solve_continuous_lyapunov

    Pf = solve_continuous_lyapunov(A.T, -np.diag(np.asarray(weights, dtype=float)))
    Pf = (Pf + Pf.T) / 2
    return Pf / np.abs(Pf).max()


def quadratic_v(A_exact: sp.Matrix, xi, weights=None, why: str | None = None) -> QuadraticV:
    """V = ξᵀPξ with P rational, proposed by the float Lyapunov equation AᵀP + PA = −diag(weights)."""
    why = why or hurwitz_or_refuse(A_exact)
    A = np.array(A_exact.evalf(30), dtype=float)
    k = A.shape[0]
    Pf = float_lyapunov(A, weights if weights is not None else np.ones(k))
    return _rational_quadratic_v(Pf, xi, why)


class FloatScreen:
    """Float proxies (hints only) for choosing the Lyapunov weights: samples of V and of the
    decrease margin a − 2‖h‖Δ over an ellipsoid {V ≤ c}."""

    def __init__(self, xi, F0: sp.Matrix, G: sp.Matrix | None, delta: float, k_f2: float, dq_index, A: np.ndarray):
        self.xi, self.k = tuple(xi), len(xi)
        self.F = sp.lambdify(self.xi, list(F0), "numpy")
        self.G = sp.lambdify(self.xi, G.tolist(), "numpy") if G is not None else None
        self.delta, self.k_f2, self.dq_index, self.A = delta, k_f2, list(dq_index), A
        self.rng = np.random.default_rng(3)

    def _field(self, x):
        cols = [x[:, i] for i in range(self.k)]
        N = x.shape[0]
        with np.errstate(all="ignore"):
            F = np.array([np.broadcast_to(np.asarray(e, dtype=float), (N,)) for e in self.F(*cols)]).T
            G = None
            if self.G is not None:
                G = np.array([[np.broadcast_to(np.asarray(e, dtype=float), (N,)) for e in row]
                              for row in self.G(*cols)])  # (k, m, N)
        return F, G

    def sample(self, P: np.ndarray, c: float, N: int = 3000, kappa: bool = False, shell: bool = False):
        L = np.linalg.cholesky(P)
        u = self.rng.normal(size=(N, self.k))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        u *= np.sqrt(c) * (1.0 if shell else self.rng.uniform(0, 1, (N, 1)) ** (1 / self.k))
        x = np.linalg.solve(L.T, u.T).T  # x'Px = |u|^2
        F, G = self._field(x)
        v = np.einsum("ni,ij,nj->n", x, P, x)
        a = -2 * np.einsum("ni,ij,nj->n", x, P, F)
        if kappa:
            # the proof's bound: kappa V - 2x'P N(x) in place of -2x'P F0 (W = -(A'P + PA) >= kappa P)
            W = -(self.A.T @ P + P @ self.A)
            Li = np.linalg.inv(np.linalg.cholesky(P))
            kap = float(np.linalg.eigvalsh(Li @ W @ Li.T).min())
            a = kap * v + a - np.einsum("ni,ij,nj->n", x, W, x)
        if G is None:
            return v, a
        h = np.einsum("imn,ij,nj->nm", G, P, x)
        d = self.delta + self.k_f2 * np.linalg.norm(x[:, self.dq_index], axis=1)
        return v, a - 2 * np.linalg.norm(h, axis=1) * d

    def candidates(self, count: int = 4):
        """Diagonal weights per block of n coordinates, from {0.01, 0.1, 1, 10, 100}."""
        import itertools

        blocks = 4
        n = self.k // blocks
        out = []
        for w in itertools.product((0.01, 0.1, 1.0, 10.0, 100.0), repeat=blocks):
            out.append(np.repeat(np.array(w), n))
        return out

    def best_uub(self, r0: float) -> tuple[np.ndarray | None, float]:
        """The weights whose P gives the smallest sampled eta^2 for the initial ball r0."""
        best, score = None, math.inf
        for w in self.candidates():
            try:
                P = float_lyapunov(self.A, w)
                ev = np.linalg.eigvalsh(P)
                if ev.min() <= 0:
                    continue
                c2 = ev.max() * r0 ** 2
                v, margin = self.sample(P, c2, 2000)
                # the outer boundary decides invariance: sample it densely and ask for a margin
                vb, mb = self.sample(P, c2, 2000, shell=True)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                continue
            if not (mb > 0.05 * vb * (-(self.A.T @ P + P @ self.A)).diagonal().min() / ev.max()).all():
                continue
            bad = ~(margin > 0)
            c1 = float(v[bad].max()) if bad.any() else 0.0
            if c1 > 0.6 * c2:
                continue
            eta2 = 1.3 * c1 / ev.min()
            if eta2 < score:
                best, score = w, eta2
        return best, score

    def best_las(self, region: Region) -> tuple[np.ndarray | None, float]:
        """The weights whose largest sublevel set inside the region has the largest volume, among
        those with no sampled -V' <= 0 up to twice that level (a hint; the proof decides)."""
        best, score = None, -math.inf
        for w in self.candidates():
            try:
                P = float_lyapunov(self.A, w)
                ev = np.linalg.eigvalsh(P)
                if ev.min() <= 0:
                    continue
                if region.kind == "ball":
                    c = ev.min() * region.size[0] ** 2
                else:
                    Pinv = np.linalg.inv(P)
                    c = min(h * h / Pinv[i, i] for i, h in enumerate(region.size))
                v, margin = self.sample(P, 2 * c, 1500)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                continue
            if (~(margin > 0) & (v > 1e-9 * c)).any():
                continue
            # the interval Hessian of -V' in whitened coordinates is L^-1 W L^-T: keep it well
            # conditioned, or the Weyl radius bound cannot prove it positive definite
            Li = np.linalg.inv(np.linalg.cholesky(P))
            wev = np.linalg.eigvalsh(Li @ (-(self.A.T @ P + P @ self.A)) @ Li.T)
            if wev.min() <= 0 or wev.max() / wev.min() > 300:
                continue
            volume = 0.5 * self.k * math.log(c) - 0.5 * float(np.log(ev).sum())
            if volume > score:
                best, score = w, volume
        return best, score


def jacobian_at_zero(F: sp.Matrix, xi) -> sp.Matrix:
    zero = {s: 0 for s in xi}
    for i, fi in enumerate(F):
        if decide_zero(sp.simplify(fi.xreplace(zero))) is not True:
            raise Refused(f"component {i + 1} of the loop's field is not proven zero at the set-point")
    return F.jacobian(xi).xreplace(zero)


def _weights_text(w) -> str:
    return "(" + ", ".join(f"{x:g}" for x in w) + ")" if w is not None else "(1, ..., 1)"


# -- near the origin: the exact quadratic part against a matrix bound of the remainder -----------
@dataclass(frozen=True)
class QuadraticPartProof:
    """−V' > 0 on {0 < V ≤ c} from −V' ≥ ξᵀ(W − √c Σ_j √P_jj Q_j)ξ (see ``QuadraticPart``)."""

    holds: bool
    detail: str
    level_max: float  # a float hint: the level at which the matrix would stop being definite (this box)


def _fq_ball(x) -> arb:
    return arb(as_fmpq(x))


class FieldHessians:
    """Interval Hessians ∇²F_j over a box in ξ, for the components of ξ' = F(ξ) that are not linear
    (compiled once, by the exact forward-mode rules of ``interval.balls``; the linear components'
    Hessians are exactly 0 and are left out)."""

    def __init__(self, xi, F: sp.Matrix) -> None:
        from nlverify.interval.balls import TaylorArbEvaluator

        self.xi, self.k = tuple(xi), len(xi)
        self.nonlinear = [j for j, f in enumerate(F) if not _is_linear(f, self.xi)]
        self.eval = {j: TaylorArbEvaluator(F[j], self.xi, order=2) for j in self.nonlinear}

    def at(self, box) -> dict | None:
        """{j: Hessian rows (balls)} enclosing ∇²F_j on the box; None when an entry is not finite."""
        balls = [arb(lo).union(arb(hi)) for lo, hi in box]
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
        from flint import ctx

        from nlverify.interval.balls import ball_matrix

        self.hessians, self.k = hessians, hessians.k
        self.P = sp.Matrix(P)
        self.Pinv = self.P.inv()
        old, ctx.prec = ctx.prec, self.PREC
        try:
            self.W = ball_matrix(-(A.T * self.P + self.P * A))
            self.root_pjj = {j: _fq_ball(self.P[j, j]).sqrt() for j in hessians.nonlinear}
        finally:
            ctx.prec = old
        self.Wf = np.array([[float(x.mid()) for x in row] for row in self.W])

    def hull(self, c: sp.Rational) -> tuple[float, ...]:
        return tuple(round_up(float((_fq_ball(c * self.Pinv[i, i])).sqrt().upper())) for i in range(self.k))

    def prove(self, c: sp.Rational) -> QuadraticPartProof:
        from flint import ctx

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
            root_c = _fq_ball(c).sqrt()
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
    import itertools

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


def _is_linear(f: sp.Expr, xi) -> bool:
    """f is a polynomial of degree ≤ 1 in ξ with number coefficients, so its Hessian is exactly 0
    (an exact structural test; False when unsure, which only costs an interval Hessian)."""
    try:
        poly = sp.Poly(sp.expand(f), *xi)
    except sp.PolynomialError:
        return False
    return poly.total_degree() <= 1 and not any(c.free_symbols for c in poly.coeffs())


# -- LAS on a region ------------------------------------------------------------------------------
@dataclass(frozen=True)
class RegionalProof:
    holds: bool | None
    steps: tuple[Step, ...]
    level: sp.Rational | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)


def level_inside(region: Region, P: sp.Matrix, mu_min: sp.Rational) -> sp.Rational:
    """The largest c (exact) with {ξᵀPξ ≤ c} ⊆ region: μ r² for a ball (μ ≤ λ_min P), and
    min_i h_i² / (P⁻¹)_ii for a box (the hull of the ellipsoid has half-widths √(c (P⁻¹)_ii))."""
    if region.kind == "ball":
        r = sp.Rational(Fraction(region.size[0]))
        c = mu_min * r**2
    else:
        Pinv = sp.Matrix(P).inv()
        c = min(sp.Rational(Fraction(h)) ** 2 / Pinv[i, i] for i, h in enumerate(region.size))
    # a smaller level is as good (its set is inside too): round down
    return level_below(c)


def _sublevel_step(region: Region, c: sp.Rational, names) -> Step:
    return Step("sublevel set inside the region", True,
                f"{{V <= {c}}} ⊆ {region.describe(names)} (exact: " +
                ("c = mu r^2, mu <= lambda_min(P) by exact LDL')" if region.kind == "ball"
                 else "c = min h_i^2 / (P^-1)_ii, the ellipsoid's box hull)"))


def _hull_text(c: sp.Rational, P: sp.Matrix, names) -> str:
    """The per-coordinate extent of {V <= c}: |x_i| <= √(c (P⁻¹)_ii) (rounded up)."""
    Pinv = sp.Matrix(P).inv()
    return ", ".join(f"|{nm}| <= {round_up(float(_fq_ball(c * Pinv[i, i]).sqrt().upper())):.4g}"
                     for i, nm in enumerate(names))


def prove_regional(model: Model, region: Region, budget: Budget) -> RegionalProof:
    """LAS of a pd_observer / pi2d loop on ``region`` (in the article's coordinates ξ).

    First the quadratic-part bound (``QuadraticPart``: κV against a Lagrange remainder, one interval
    Hessian per field component, no subdivision), with weights chosen for it; when it does not
    reach the region's level, the box cover of ``interval.prover`` (interval Hessian of −V' near 0,
    lower bounds of −V' elsewhere) with weights chosen for that, within ``budget``.
    """
    steps: list[Step] = []
    el = model.plant.structure
    if any(sp.Matrix(el.F).has(f) for f in (sp.sign, sp.Abs, sp.Heaviside)):
        steps.append(Step("smooth closed loop", None, "the friction F(q') is not differentiable at q' = 0 (Coulomb "
                          "sign or |.|): the linearization, hence this quadratic V, does not apply; the UUB claim "
                          "(property = \"UUB\") takes such friction as a bounded input via friction_bound"))
        return RegionalProof(None, tuple(steps))
    try:
        coords = article_coordinates(model)
        F = transformed_field(model, coords)
        A = jacobian_at_zero(F, coords.xi)
        why = hurwitz_or_refuse(A)
    except Refused as exc:
        steps.append(Step("quadratic V of the linearization", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    Af = np.array(A.evalf(30), dtype=float)
    names = list(coords.names)
    steps.append(Step("set-point is an equilibrium; linearization Hurwitz", True,
                      f"F(X0) = 0 (exact); A = dF/dx(0): {why}"))
    tried: dict = {}
    # 1. the quadratic-part bound: cheap, and near 0 it is what the box cover struggles with
    try:
        ops = int(sp.count_ops(F))
        if ops > MAX_FIELD_OPS:
            raise Refused(f"the loop's field has {ops} operations (limit {MAX_FIELD_OPS})")
        hessians = FieldHessians(coords.xi, F)
        H0 = hessians.at_zero()
        attempts, seen = [], []
        for margin in QP_MARGINS:
            weights, estimate = quadratic_part_weights(Af, H0, region, margin)
            if weights is None or estimate <= 1 or any(np.array_equal(weights, w) for w in seen):
                continue  # (estimate <= 1: a float hint that the bound cannot reach the level)
            seen.append(weights)
            Q = quadratic_v(A, coords.xi, weights, why)
            c = level_inside(region, Q.P, Q.mu_min)
            qp = QuadraticPart(hessians, sp.Matrix(Q.P), A).prove(c)
            attempts.append(f"W = diag{_weights_text(weights)}: {qp.detail}")
            if qp.holds:
                steps.append(Step("V = x'Px positive definite", True, (
                    f"P rational (proposed by the float Lyapunov equation A'P + PA = -W, W = diag{_weights_text(weights)} "
                    f"chosen for the quadratic-part bound on float estimates, rounded); {Q.pd}")))
                steps.append(_sublevel_step(region, c, names))
                steps.append(Step("-V' > 0 on the sublevel set", True, qp.detail))
                radius = math.sqrt(float(c / Q.mu_max)) * (1 - 1e-9)
                evidence = {"coordinates": coords.meaning, "P": [[str(v) for v in row] for row in Q.P.tolist()],
                            "V": format_expr(Q.V), "level": str(c), "region": region.describe(names),
                            "method": "quadratic part against a matrix bound of the Lagrange remainder (no box subdivision)",
                            "level_max_hint": f"{qp.level_max:.4g} (float estimate with this box's Hessians)",
                            "sublevel_hull": _hull_text(c, Q.P, names), "attempts": len(attempts),
                            "boxes": 0,
                            "ball_inside": f"{{V <= {c}}} contains the ball |x| <= {radius:.6g} (P <= {Q.mu_max} I)"}
                return RegionalProof(True, tuple(steps), c, 0, evidence)
        tried = {"quadratic_part": attempts or ["no weights with an estimated margin"]}
    except Refused as exc:
        tried = {"quadratic_part": [str(exc)]}
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return RegionalProof(None, tuple(steps))
    # 2. the box cover
    try:
        screen = FloatScreen(coords.xi, F, None, 0.0, 0.0, (), Af)
        weights, _ = screen.best_las(region)
        Q = quadratic_v(A, coords.xi, weights, why)
    except Refused as exc:
        steps.append(Step("quadratic V of the linearization", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    steps.append(Step("V = x'Px positive definite", True, f"P rational (proposed by the float Lyapunov equation "
                      f"A'P + PA = -W, W = diag{_weights_text(weights)} chosen on float samples, rounded); {Q.pd}"))
    c = level_inside(region, Q.P, Q.mu_min)
    try:
        # the proof runs in whitened coordinates u (x = T u, T'PT ~ I): same V, same level c
        wh = whiten(coords.xi, F, None, sp.Matrix(Q.P), A, ())
        size_guard(wh)
        u = sp.Matrix(wh.u)
        minus_vdot = -2 * (u.T * (wh.P * wh.F0))[0]  # product form: compiled as is, no expansion
        prover = SublevelProver(wh.u, wh.P, wh.V, minus_vdot, budget)
    except Refused as exc:
        steps.append(Step("interval proof set-up", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return RegionalProof(None, tuple(steps), evidence=tried)
    ok, why = prover.prove(c)
    evidence = {"coordinates": coords.meaning, "P": [[str(v) for v in row] for row in Q.P.tolist()],
                "V": format_expr(Q.V), "level": str(c), "region": region.describe(names),
                "method": "box cover (interval Hessian of -V' near 0, lower bounds of -V' elsewhere)",
                "whitening": "the interval proof runs in u with x = T u, T = " + str(wh.T.tolist()),
                "sublevel_hull": _hull_text(c, Q.P, names),
                "boxes": prover.boxes, **tried}
    steps.append(_sublevel_step(region, c, names))
    if not ok and tried.get("quadratic_part"):
        why = f"{why}; before it, the quadratic-part bound: {tried['quadratic_part'][-1]}"
    steps.append(Step("-V' > 0 on the sublevel set", True if ok else None, why))
    if not ok:
        return RegionalProof(None, tuple(steps), None, prover.boxes, evidence)
    radius = math.sqrt(float(c / Q.mu_max)) * (1 - 1e-9)
    evidence["ball_inside"] = f"{{V <= {c}}} contains the ball |x| <= {radius:.6g} (P <= {Q.mu_max} I)"
    return RegionalProof(True, tuple(steps), c, prover.boxes, evidence)


# -- UUB (Proposition 8 as stated) --------------------------------------------------------------
@dataclass(frozen=True)
class UUBSystem:
    """ξ' = F0(ξ) + G(ξ) δ with ‖δ‖ ≤ Δ(ξ) = delta_const + k_f2 ‖q'‖ (the terms of Eq. (74))."""

    coords: Coordinates
    F0: sp.Matrix
    G: sp.Matrix
    delta_const: arb
    k_f2: sp.Rational
    dq_index: tuple[int, ...]
    inputs: tuple[str, ...]
    # the same inputs split for the shifted ellipsoid bound (``EllipsoidUUB``): the constant part
    # δ0 = −B u* (exact; zero when u* is kept), and ‖δ − δ0‖ ≤ d_rest + k_f2‖q'‖
    delta0: sp.Matrix | None = None
    d_rest: sp.Rational = sp.Integer(0)


def uub_system(model: Model, drop_compensation: bool) -> UUBSystem:
    """The nominal loop and the bounded inputs: the uncompensated gravity −B u* (when the law is
    analysed without u*), the friction (through ``friction_bound`` when the plant gives it;
    otherwise its expression stays in the loop) and the load disturbance (``disturbance_bound``)."""
    el = model.plant.structure
    control = model.controller.structure
    loop = model.closed_loop
    n = el.n
    coords = article_coordinates(model)
    D = _num_matrix(model, el.D)
    B = _num_matrix(model, el.B)
    u_star = _num_matrix(model, control.u_star)
    friction = _num_matrix(model, el.F)
    has_friction = any(e != 0 for e in friction)
    inputs = []
    kf1, kf2 = sp.Integer(0), sp.Integer(0)
    field_ = sp.Matrix(model.numeric(sp.Matrix(loop.f)))
    Dinv = D.inv() if n == 1 else D.adjugate() / D.det()
    if has_friction and el.friction_bound is not None:
        checked, why = friction_bound_holds(friction, el.dq, *(sp.Rational(model.numeric(v)) for v in el.friction_bound))
        if not checked:
            raise Refused(f"the declared friction_bound is not verified for F(q') = {format_expr(friction.T)}: {why}")
        # take F(q') out of the loop: it re-enters as a bounded input |F| <= k_f1 + k_f2 |q'|.
        # The plant equation D q'' = B u - C q' - g - R q' - F, rebuilt without F
        q, dq = sp.Matrix(el.q), sp.Matrix(el.dq)
        tau = B * sp.Matrix(model.numeric(sp.Matrix(loop.u))) - _num_matrix(model, el.C) * dq \
            - _num_matrix(model, el.g) - _num_matrix(model, el.R) * dq
        _same_plant(model, field_, Dinv * (tau - friction))
        accel = Dinv * tau
        for i in range(n):
            field_[n + i] = accel[i]
        kf1, kf2 = (sp.Rational(model.numeric(v)) for v in el.friction_bound)
        inputs.append(f"friction F(q'), |F| <= {kf1} + {kf2}|q'| (friction_bound)")
    elif has_friction:
        inputs.append("friction: its expression F(q') stays in the loop (no friction_bound given)")
    comp = control.gravity_compensation
    const = arb(0)
    delta0 = sp.zeros(n, 1)
    d_rest = kf1
    if comp and drop_compensation:
        # the loop of the spec adds u*; the article's law does not: −B u* is a constant input
        vec = B * u_star
        delta0 = -sp.Matrix(vec)
        from nlverify.interval.balls import ball_matrix

        balls = ball_matrix(vec)
        const += sum((b[0] ** 2 for b in balls), arb(0)).sqrt()
        inputs.append("uncompensated gravity -g(q_d): the law u = -Kd e_hat' - Kp e_hat of Eqs. (75)-(77)")
    elif not comp:
        inputs.append("the spec's law has no gravity compensation; g(q_d) = 0 at this set-point")
    if el.disturbance_bound is not None:
        kt = sp.Rational(model.numeric(el.disturbance_bound))
        const += arb(int(kt.p)) / arb(int(kt.q))
        d_rest += kt
        inputs.append(f"load disturbance T, |T| <= {kt} (disturbance_bound)")
    const += arb(int(kf1.p)) / arb(int(kf1.q))
    F0 = transformed_field(model, coords, field_)
    # G: δ enters q'' through D⁻¹; in ξ, M⁻¹ (0, D⁻¹, 0, 0)
    Gx = sp.zeros(len(coords.xi), n)
    Gx[n:2 * n, :] = Dinv
    G = sp.Matrix(coords.M).inv() * Gx.xreplace(coords.substitution(loop.states))
    if control.kind == "pd_observer":
        dq_index = tuple(range(n, 2 * n))  # e' = B'q' = q' for B = I; ‖q'‖ ≤ ‖B⁻ᵀ‖‖e'‖ otherwise
        if sp.Matrix(B) != sp.eye(n):
            raise Refused("UUB with friction bounds is implemented for B = I")
    else:
        dq_index = tuple(range(n, 2 * n))
    return UUBSystem(coords, F0, G, const, kf2, dq_index, tuple(inputs), delta0, d_rest)


def friction_bound_holds(F: sp.Matrix, dq, k_f1: sp.Rational, k_f2: sp.Rational) -> tuple[bool, str]:
    """‖F(q')‖ ≤ k_f1 + k_f2‖q'‖ for all q' (Eq. (74)), for friction made of c·q'_j (viscous) and
    c·sign(q'_j), c·tanh(a q'_j), c·atan(a q'_j) (bounded) terms: ‖F‖ ≤ ‖b‖ + ‖L‖_F ‖q'‖ with L the
    viscous matrix and b_i the sum of the bounded terms' sup (exact comparisons of squares)."""
    n = len(dq)
    L = sp.zeros(F.rows, n)
    b = [sp.Integer(0)] * F.rows
    index = {s: j for j, s in enumerate(dq)}
    for i, f in enumerate(F):
        for term in sp.Add.make_args(sp.expand(f)):
            if term == 0:
                continue
            c, rest = term.as_coeff_Mul()
            if not c.is_Rational:
                return False, f"a coefficient of F_{i + 1} is not rational"
            if rest in index:
                L[i, index[rest]] += c
            elif rest.func in (sp.sign, sp.tanh) and rest.args[0].free_symbols <= set(dq):
                b[i] += abs(c)
            elif rest.func is sp.atan and rest.args[0].free_symbols <= set(dq):
                b[i] += abs(c) * sp.pi / 2
            else:
                return False, (f"the term {format_expr(term)} of F_{i + 1} is not of a recognized form "
                               "(c q', c sign(q'), c tanh(a q'), c atan(a q'))")
    b_norm2 = sum((x**2 for x in b), sp.Integer(0))
    L_norm2 = sum((x**2 for x in L), sp.Integer(0))
    ok1 = bool(sp.Integer(0) <= k_f1) and (b_norm2 <= k_f1**2) == sp.true
    ok2 = bool(sp.Integer(0) <= k_f2) and (L_norm2 <= k_f2**2) == sp.true
    if ok1 and ok2:
        return True, "the bounded terms give at most k_f1 and the viscous matrix's Frobenius norm is at most k_f2"
    return False, (f"the friction needs k_f1 >= {float(sp.sqrt(b_norm2)):.4g} and k_f2 >= {float(sp.sqrt(L_norm2)):.4g}"
                   f" (declared {k_f1}, {k_f2})")


def _same_plant(model: Model, field_: sp.Matrix, accel: sp.Matrix) -> None:
    """A guard against a mismatch between the rebuilt plant equation and the loop (a bug, not a
    verdict): both accelerations at a few rational points must agree to 1e-9."""
    loop = model.closed_loop
    n = model.plant.structure.n
    rng = np.random.default_rng(7)
    for _ in range(3):
        pt = {s: sp.Rational(int(rng.integers(-900, 900)), 1000) for s in loop.states}
        for i in range(n):
            a = complex(sp.N(field_[n + i].xreplace(pt), 20))
            b = complex(sp.N(accel[i].xreplace(pt), 20))
            if abs(a - b) > 1e-9 * (1 + abs(a)):
                raise Refused("internal: the rebuilt plant equation disagrees with the loop; please report")


def _norm_upper(values) -> arb:
    """An exact float ≥ the Euclidean norm of every vector in the balls (a ball straddling 0
    squares to a ball with a negative lower end, whose sqrt is nan: bound |x_i| first)."""
    total = arb(0)
    for v in values:
        a = float(abs(v).upper())
        if not math.isfinite(a):
            return arb("inf")
        total += arb(a) * arb(a)
    return arb(float(total.upper())).sqrt() + arb(0, 0)


def _arb_max(a: arb, b: arb) -> arb:
    """A ball whose lower end is the larger of the two lower ends (both are lower bounds)."""
    return a if a.lower() >= b.lower() else b


def _kappa(A: sp.Matrix, P: sp.Matrix) -> arb | None:
    """κ > 0 with W − κP ≻ 0, W = −(AᵀP + PA) (A may have transcendental constants: arb balls,
    interval LDLᵀ); a float generalized eigenvalue proposes κ. None when no κ is proven."""
    from nlverify.interval.balls import ball_matrix
    from nlverify.interval.matrix import interval_positive_definite

    Wb = ball_matrix(-(A.T * P + P * A))
    Pb = ball_matrix(P)
    k = A.rows
    Wf = np.array([[float(x.mid()) for x in row] for row in Wb])
    Pf = np.array([[float(x.mid()) for x in row] for row in Pb])
    L = np.linalg.cholesky(Pf)
    Li = np.linalg.inv(L)
    lam = float(np.linalg.eigvalsh(Li @ ((Wf + Wf.T) / 2) @ Li.T).min())
    for slack in (1e-3, 1e-2, 0.1):
        kap = rational(below(lam * (1 - slack)))  # kappa must stay below lambda_min: rounded down
        if kap <= 0:
            return None
        kb = arb(int(kap.p)) / arb(int(kap.q))
        M = [[Wb[i][j] - kb * Pb[i][j] for j in range(k)] for i in range(k)]
        if interval_positive_definite(M):
            return kb
    return None


@dataclass(frozen=True)
class Whitened:
    """The loop in u with ξ = T u, T rational with TᵀPT ≈ I: sublevel sets of V are then nearly
    balls, which axis-aligned boxes cover far better than the original thin ellipsoids."""

    u: tuple[sp.Symbol, ...]
    T: sp.Matrix
    F0: sp.Matrix
    G: sp.Matrix
    P: sp.Matrix
    V: sp.Expr
    A: sp.Matrix
    dq: tuple[sp.Expr, ...]


def whitening(P: sp.Matrix) -> sp.Matrix:
    """A rational T ≈ L⁻ᵀ (P = LLᵀ in floats), lower-triangular part rounded; invertible because its
    diagonal is non-zero (triangular)."""
    Pf = np.array(sp.Matrix(P).evalf(30), dtype=float)
    Tf = np.linalg.inv(np.linalg.cholesky(Pf)).T  # upper triangular
    k = Pf.shape[0]
    T = sp.Matrix(k, k, lambda i, j: proposed(Tf[i, j]) if j >= i else sp.Integer(0))
    if any(T[i, i] == 0 for i in range(k)):
        raise Refused("internal: the whitening matrix is singular")
    return T


def whiten(xi, F0: sp.Matrix, G: sp.Matrix | None, P: sp.Matrix, A: sp.Matrix, dq_index) -> Whitened:
    T = whitening(P)
    u = tuple(sp.Symbol(f"u{i + 1}", real=True) for i in range(len(xi)))
    sub = dict(zip(xi, list(T * sp.Matrix(u))))
    Ti = T.inv()
    F0u = Ti * F0.xreplace(sub)
    Gu = Ti * G.xreplace(sub) if G is not None else sp.zeros(len(xi), 1)
    Pu = T.T * P * T
    uu = sp.Matrix(u)
    Vu = sp.expand((uu.T * Pu * uu)[0])
    dq = tuple(sp.expand(e) for e in (T * uu)[list(dq_index), 0]) if dq_index else ()
    return Whitened(u, T, F0u, Gu, Pu, Vu, Ti * A * T, dq)


# Measured: a one-link loop's whitened field has about 80 operations, the two-link Pelican's about
# 3900; with -V' in product form through the compiled evaluator (forward-mode Hessian, nothing
# expanded symbolically) the Pelican observer loop proves ball 0.1 in about 3 s. The guard only
# stops loops whose set-up alone would take minutes.
MAX_FIELD_OPS = 20000


def size_guard(wh: Whitened) -> None:
    ops = int(sp.count_ops(wh.F0)) + int(sp.count_ops(wh.G))
    if ops > MAX_FIELD_OPS:
        raise Refused(f"the loop's field in whitened coordinates has {ops} operations (limit {MAX_FIELD_OPS}): "
                      f"compiling -V' with its Hessian for this {len(wh.u)}-state loop is beyond the claim's "
                      "budget; a smaller version of the design is supported")


@dataclass(frozen=True)
class UUBProof:
    holds: bool | None
    steps: tuple[Step, ...]
    c1: sp.Rational | None = None
    c2: sp.Rational | None = None
    eta: float | None = None
    initial_radius: float | None = None
    decay: float | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)


class _Annulus:
    """−V' ≥ a(ξ) − 2‖h(ξ)‖Δ(ξ) > 0 on {c1 ≤ V ≤ c2}, box by box (arb)."""

    def __init__(self, w: "Whitened", delta_const: arb, k_f2: sp.Rational, budget: Budget):
        xi = sp.Matrix(w.u)
        self.xi = w.u
        self.k = len(self.xi)
        self.delta_const, self.k_f2 = delta_const, k_f2
        P, A = w.P, w.A
        a = sp.expand(-2 * (xi.T * P * w.F0)[0])
        h = (w.G.T * P * xi)
        # −2uᵀP F0 = uᵀWu − 2uᵀP N(u), W = −(AᵀP + PA), N = F0 − Au; uᵀWu ≥ κ V for all u
        # (W − κP ≻ 0 by interval LDLᵀ), and a mean-value form on each box: both avoid the
        # dependency problem of the quadratic part
        self.r_ev = ArbEvaluator(sp.expand(2 * (xi.T * P * (w.F0 - A * xi))[0]), self.xi)
        self.kappa = _kappa(A, P)
        from nlverify.interval.balls import ball_matrix

        self.W = ball_matrix(-(A.T * P + P * A))
        self.a_ev = ArbEvaluator(a, self.xi)
        self.h_ev = [ArbEvaluator(sp.expand(e), self.xi) for e in h]
        self.dq_ev = [ArbEvaluator(e, self.xi) for e in w.dq]
        self.V_ev = ArbEvaluator(w.V, self.xi)
        self.Pinv = P.inv()
        self.budget = budget
        self.boxes = 0
        # float copies, for proposing c1 only
        self.a_f = sp.lambdify(self.xi, a, "numpy")
        self.h_f = sp.lambdify(self.xi, list(h), "numpy")
        self.V_f = sp.lambdify(self.xi, w.V, "numpy")
        self.dq_f = sp.lambdify(self.xi, list(w.dq), "numpy")

    @property
    def exhausted(self) -> bool:
        return self.budget.exhausted() is not None

    def hull(self, c: sp.Rational) -> tuple[float, ...]:
        return tuple(round_up(math.sqrt(float(c * self.Pinv[i, i])) * (1 + 1e-9)) for i in range(self.k))

    def _delta(self, balls) -> arb:
        d = self.delta_const
        if self.k_f2 != 0:
            nrm = _norm_upper([e(balls) for e in self.dq_ev])
            d = d + arb(int(self.k_f2.p)) / arb(int(self.k_f2.q)) * nrm
        return d

    def _quad_low(self, balls) -> arb:
        """ξᵀWξ ≥ cᵀWc − 2 Σ|(Wc)_i| w_i on the box c ± w (mean-value form; d'Wd ≥ 0 as W ≻ 0)."""
        c = [arb(float(balls[x].mid())) for x in self.xi]
        w = [arb(float(balls[x].rad())) for x in self.xi]
        Wc = [sum((self.W[i][j] * c[j] for j in range(self.k)), arb(0)) for i in range(self.k)]
        val = sum((c[i] * Wc[i] for i in range(self.k)), arb(0))
        return val - 2 * sum((abs(Wc[i]) * w[i] for i in range(self.k)), arb(0))

    def margin(self, balls, V_low: arb) -> arb:
        """A lower bound of −V' at the box's points with V ≥ V_low (≥ c1 on the annulus)."""
        hh = _norm_upper([h(balls) for h in self.h_ev])
        if self.kappa is None:
            quad = self.a_ev(balls) + self.r_ev(balls)  # ξᵀWξ itself, by plain interval evaluation
        else:
            quad = _arb_max(self._quad_low(balls), self.kappa * V_low)
        return quad - self.r_ev(balls) - 2 * hh * self._delta(balls)

    def propose_c1(self, c2: sp.Rational, samples: int = 6000) -> float:
        """The largest sampled V (inside {V <= c2}) where the float margin is <= 0: a hint for c1."""
        rng = np.random.default_rng(1)
        hull = np.array(self.hull(c2))
        # points spread over the ellipsoid's volume: directions on the hull scaled radially
        x = rng.uniform(-1, 1, (samples, self.k)) * hull
        x *= rng.uniform(0, 1, (samples, 1)) ** (1 / self.k)
        cols = [x[:, i] for i in range(self.k)]
        with np.errstate(all="ignore"):
            v = np.broadcast_to(np.asarray(self.V_f(*cols), dtype=float), (samples,))
            h = np.array([np.broadcast_to(np.asarray(e, dtype=float), (samples,)) for e in self.h_f(*cols)])
            dq = np.array([np.broadcast_to(np.asarray(e, dtype=float), (samples,)) for e in self.dq_f(*cols)])
            d = float(self.delta_const.mid()) + float(self.k_f2) * np.linalg.norm(dq, axis=0)
            a = np.broadcast_to(np.asarray(self.a_f(*cols), dtype=float), (samples,))
            bad = (v <= float(c2)) & ~(a - 2 * np.linalg.norm(h, axis=0) * d > 0)
        return float(v[bad].max()) if bad.any() else 0.0

    def prove(self, c1: sp.Rational, c2: sp.Rational) -> tuple[bool, str, float]:
        lo_c, hi_c = arb(as_fmpq(c1)), arb(as_fmpq(c2))
        hull = self.hull(c2)
        tiny = 1e-4 * max(hull)
        best = [math.inf]

        def classify(box):
            balls = box_ball_map(box, self.xi)
            Vb = self.V_ev(balls)
            if Vb < lo_c or Vb > hi_c:
                return Settle.DONE  # inside {V < c1} or outside {V <= c2}
            low = arb(max(round_down(float(Vb.lower())), 0.0))
            m = self.margin(balls, lo_c if not low > lo_c else low)
            if m > 0:
                best[0] = min(best[0], float(m.lower()))
                return Settle.DONE
            return Settle.STUCK if max(b - a for a, b in box) < tiny else Settle.SPLIT

        res = cover(tuple((-h, h) for h in hull), classify, self.budget)
        count = res.boxes
        self.boxes += count
        if not res.proven:
            why = (f"{res.detail} ({self.boxes} boxes)" if self.exhausted
                   else f"interval bounds could not show V' < 0 on {{{c1} <= V <= {c2}}} ({count} boxes)")
            return False, why, 0.0
        return True, (f"V' <= -a + 2|h| Delta < 0 on {{{c1} <= V <= {c2}}}: arb lower bound of the margin "
                      f">= {round_down(best[0]):.4g} on every box meeting the annulus ({count} boxes)"), round_down(best[0])


def prove_uub(model: Model, initial_radius: float, drop_compensation: bool, budget: Budget) -> UUBProof:
    """Uniform ultimate boundedness with an explicit η, for initial conditions ‖x(0)‖ ≤ initial_radius.

    The ellipsoid about the rest point is tried first (a fixed number of candidate P's, no boxes);
    the annulus box cover, within ``budget``, only when it fails."""
    steps: list[Step] = []
    try:
        sys_ = uub_system(model, drop_compensation)
    except Refused as exc:
        return UUBProof(None, (Step("the loop with bounded inputs", None, str(exc)),))
    # 1. the ellipsoid about the rest point (matrix bounds, about a second); 2. the annulus box cover
    ell = _prove_uub_ellipsoid(sys_, initial_radius)
    if ell.holds:
        return ell
    steps.extend(s for s in ell.steps if s.holds is not True)
    try:
        A = jacobian_at_zero(sys_.F0, sys_.coords.xi)
        why = hurwitz_or_refuse(A)
        screen = FloatScreen(sys_.coords.xi, sys_.F0, sys_.G, float(sys_.delta_const.mid()), float(sys_.k_f2),
                             sys_.dq_index, np.array(A.evalf(30), dtype=float))
        weights, _ = screen.best_uub(initial_radius)
        if weights is None:
            raise Refused(f"on float samples no Lyapunov weight tried gives V' < 0 near the boundary of the ball "
                          f"|x| <= {initial_radius:g}: the bounded inputs are too large for these gains on this ball")
        Q = quadratic_v(A, sys_.coords.xi, weights, why)
        wh = whiten(sys_.coords.xi, sys_.F0, sys_.G, sp.Matrix(Q.P), A, sys_.dq_index)
        size_guard(wh)
        ann = _Annulus(wh, sys_.delta_const, sys_.k_f2, budget)
    except Refused as exc:
        steps.append(Step("quadratic V of the nominal linearization", None, str(exc)))
        return UUBProof(None, tuple(steps), evidence=ell.evidence)
    except Unsupported as exc:
        steps.append(Step("interval evaluation", None, str(exc)))
        return UUBProof(None, tuple(steps), evidence=ell.evidence)
    names = list(sys_.coords.names)
    steps.append(Step("V = x'Px positive definite", True,
                      f"P from the nominal loop's linearization ({Q.hurwitz}): A'P + PA = -W, "
                      f"W = diag{_weights_text(weights)} chosen on float samples, rounded to rationals; {Q.pd}"))
    r0 = sp.Rational(Fraction(initial_radius))
    c2 = Q.mu_max * r0**2  # the ball |x| <= r0 lies inside {V <= c2}
    c2 = level_above(c2)  # rounded up: the ball stays inside
    guess = ann.propose_c1(c2)
    evidence = {"coordinates": sys_.coords.meaning, "bounded_inputs": list(sys_.inputs),
                "P": [[str(v) for v in row] for row in Q.P.tolist()], "V": format_expr(Q.V)}
    tried: list[dict] = []
    if guess >= 0.75 * float(c2):
        steps.append(Step("V' < 0 on an annulus", None, f"the sampled non-decrease region reaches V = {guess:.4g}, "
                          f"near c2 = {float(c2):.4g}: the initial ball is too large (or the inputs too large) for "
                          "these gains"))
        return UUBProof(None, tuple(steps), evidence=evidence)
    # the largest annulus first (most likely provable), then bisection on log c1 down to the
    # sampled non-decrease level; the smallest proven c1 wins
    hi, lo = proposed(0.75 * float(c2)), max(guess, float(c2) * 1e-4)
    ok, why, decay = ann.prove(hi, c2)
    tried.append({"c1": str(hi), "holds": ok, "detail": why})
    best = (hi, why, decay) if ok else None
    while best is not None and not ann.exhausted and float(best[0]) / lo > 1.3:
        mid = proposed(math.sqrt(lo * float(best[0])))
        good, w, d = ann.prove(mid, c2)
        tried.append({"c1": str(mid), "holds": good, "detail": w})
        if good:
            best = (mid, w, d)
        else:
            lo = float(mid)
    evidence["tried"] = tried
    evidence["boxes"] = ann.boxes
    if best is None:
        steps.append(Step("V' < 0 on an annulus", None, why))
        return UUBProof(None, tuple(steps), boxes=ann.boxes, evidence=evidence)
    c1, why, decay = best
    steps.append(Step("V' < 0 on the annulus {c1 <= V <= c2}", True, why))
    eta = round_up(float((arb(as_fmpq(c1)) / arb(as_fmpq(Q.mu_min))).sqrt().upper()))
    steps.append(Step("ultimate bound", True,
                      f"{{V <= {c1}}} ⊆ {{|x| <= {eta:.6g}}} (lambda_min(P) >= {Q.mu_min}, exact LDL'); "
                      f"|x(0)| <= {float(r0):g} gives V(x(0)) <= {c2} (lambda_max(P) <= {Q.mu_max}); "
                      f"{{V <= {c2}}} is invariant and {{V <= {c1}}} is reached within "
                      f"t1 <= (c2 - c1)/{decay:.4g} = {float(c2 - c1) / decay:.4g} s and never left"))
    Pinv = sp.Matrix(Q.P).inv()
    comp = []
    for i, nm in enumerate(names):
        v = arb(as_fmpq(c1 * Pinv[i, i]))
        comp.append(f"|{nm}| <= {round_up(float(v.sqrt().upper())):.4g}")
    evidence["ultimate_box"] = ", ".join(comp)
    evidence.update({"c1": str(c1), "c2": str(c2), "eta": eta, "initial_radius": float(r0),
                     "t1_bound": float(c2 - c1) / decay, "decay_rate": decay,
                     "annulus": f"{{{c1} <= V <= {c2}}}"})
    return UUBProof(True, tuple(steps), c1, c2, eta, float(r0), decay, ann.boxes, evidence)


# -- UUB about the rest point: an explicit ellipsoid from matrix bounds (no box cover) ------------
def _ball(x) -> arb:
    """An exact rational (or float) as a ball at the current precision."""
    if isinstance(x, float):
        return arb(x)
    return _fq_ball(x)


def _upper_float(x: arb) -> float:
    return round_up(float(x.upper()))


def _gershgorin_upper(X) -> arb:
    """A ball ≥ λ_max of every symmetric matrix in the ball matrix X (max row sum of |X_ab|)."""
    best = arb(0)
    for row in X:
        s = sum((abs(x) for x in row), arb(0))
        best = s if s.upper() > best.upper() else best
    return arb(_upper_float(best))


@dataclass(frozen=True)
class EllipsoidBound:
    """The outcome of ``EllipsoidUUB.bound`` for one P (floats: a hint; rational P: the proof).

    On {V ≤ c2}, V = yᵀPy, y = ξ − ξ*: V' ≤ −κ_eff (V − v*) (``b`` holds v*), so V' < 0 on
    {c1 ≤ V ≤ c2} with c1 = (1 + ε)² v*, and V − v* decays at least like e^(−κ_eff t)."""

    holds: bool
    detail: str
    c1: float = math.inf
    c2: float = 0.0
    kappa: float = 0.0
    kappa_eff: float = 0.0
    b: float = 0.0
    eta: float = math.inf
    t1: float = math.inf
    c1_exact: sp.Rational | None = None
    c2_exact: sp.Rational | None = None


class EllipsoidUUB:
    """Prop. 8's ultimate bound about the loop's own rest point ξ*, by matrix inequalities.

    The uncompensated gravity −B u* is a *constant* input: it moves the equilibrium rather than
    acting as a disturbance. So the loop ξ' = F1(ξ) + G(ξ)(δ − δ0), F1 = F0 + G δ0, is written about
    a rational ξ* ≈ its rest point (a float root only proposes ξ*; the residual r = F1(ξ*) is kept,
    exact in balls), y = ξ − ξ*, V = yᵀPy. On the convex set {V ≤ c2} (which holds the initial ball
    ‖ξ‖ ≤ r0 when √c2 ≥ √λ_max r0 + ‖ξ*‖_P):
    (i)   F1(ξ* + y) = r + J y, row j of J the gradient of F1_j at a point of the segment [ξ*, ξ* + y]
          (mean value theorem), inside the box hull B of the set; J lies in the interval Jacobian on B;
    (ii)  J = Jm + Σ_jb ρ_jb θ_jb e_j e_bᵀ (|θ| ≤ 1), so yᵀ(−(JᵀP + PJ))y ≥ yᵀMy with
          M = −(JmᵀP + PJm) − Σ_jb ρ_jb (t p_j p_jᵀ + e_b e_bᵀ/t), p_j = P e_j (2|p_jᵀy||y_b| ≤
          t(p_jᵀy)² + y_b²/t; t = √((P⁻¹)_bb / P_jj) balances the two in P's metric);
    (iii) M − κP ≻ 0 by interval LDLᵀ;
    (iv)  the inputs: U ≥ PGGᵀP on B (midpoint + row sums of radii), ‖δ − δ0‖ ≤ d + k_f2‖q'‖ (Eq. (74));
          the friction part 2‖GᵀPy‖k_f2‖y_dq‖ ≤ t yᵀUy + (k_f2²/t)‖y_dq‖² goes into M; the load part by
          the S-procedure 2d‖GᵀPy‖ ≤ τ yᵀUy + d²/τ, so (iii) is M − κP − τU ≻ 0;
          |2yᵀPr| ≤ 2√V ‖r‖_P ≤ 2√c2 ‖r‖_P.
    So −V' ≥ κ(V − v*), v* = (d²/τ + 2‖r‖_P √c2)/κ, on all of {V ≤ c2}: V' < 0 on {c1 ≤ V ≤ c2} for
    c1 = (1 + ε)² v*, and V − v* ≤ (V0 − v*) e^(−κt) (comparison lemma) bounds t1.
    The ultimate set is the ellipsoid {(ξ − ξ*)ᵀP(ξ − ξ*) ≤ c1} — shifted, not around 0 — so η
    (Euclidean, Prop. 8) is ‖ξ*‖ + √(c1/λ_min(P)), and per coordinate ξ*_i ± √(c1 (P⁻¹)_ii).
    No box is subdivided: one interval Jacobian of the field (and of G) on one box.
    """

    PREC = 212
    EPS = sp.Rational(1, 20)  # c1 is 5 % (in √V) above the limit level, so t1 is finite

    def __init__(self, sys_: UUBSystem) -> None:
        from flint import ctx
        from scipy.optimize import fsolve

        from nlverify.interval.balls import MatrixArbEvaluator, TaylorArbEvaluator, ball_matrix

        xi = sys_.coords.xi
        self.sys, self.xi, self.k = sys_, xi, len(xi)
        delta0 = sys_.delta0 if sys_.delta0 is not None else sp.zeros(sys_.G.cols, 1)
        F1 = sys_.F0 + sys_.G * delta0
        if any(F1.has(fn) for fn in (sp.sign, sp.Abs, sp.Heaviside, sp.Max, sp.Min, sp.floor, sp.ceiling)):
            # the mean value theorem of (i) needs a differentiable field
            raise Refused("the loop is not differentiable (friction with sign or |.| left in the loop: give "
                          "friction_bound to take it out as a bounded input)")
        f = sp.lambdify(xi, list(F1), "numpy")
        with np.errstate(all="ignore"):
            root, info, ok, _ = fsolve(lambda x: np.array(f(*x), dtype=float), np.zeros(self.k), full_output=True)
        if ok != 1 or not np.all(np.isfinite(root)) or np.linalg.norm(root) > 1e3:
            root = np.zeros(self.k)
        # components that are exactly 0 at the rest point (velocities) stay exactly 0
        self.center = tuple(sp.Integer(0) if abs(v) < 1e-12 else proposed(v) for v in root)
        at_center = dict(zip(xi, self.center))
        shift = {s: c + s for s, c in zip(xi, self.center)}
        self.F = F1.xreplace(shift)
        self.G = sys_.G.xreplace(shift)
        old, ctx.prec = ctx.prec, self.PREC
        try:
            self.r = [row[0] for row in ball_matrix(F1.xreplace(at_center))]
            self.grads = [TaylorArbEvaluator(fj, xi, order=1) for fj in self.F]
            self.G_ev = MatrixArbEvaluator(self.G, xi)
            zero = [arb(0)] * self.k
            self.A = np.array([[float(g.mid()) for g in ev.at(zero)[1]] for ev in self.grads])
        finally:
            ctx.prec = old
        self.dq = list(sys_.dq_index)
        self.dq_center = math.sqrt(sum(float(self.center[i]) ** 2 for i in self.dq))

    # the bound for one P ---------------------------------------------------------------------------
    def bound(self, P, r0: float, mu=None, kappa_slack=(1e-3, 1e-2, 0.1), start=None) -> EllipsoidBound:
        """The ultimate level c1 for V = yᵀPy and initial ball r0. P rational with exact eigenvalue
        bounds mu = (μ_min, μ_max) (the proof), or a float matrix (a hint for choosing P).
        ``start = (P0, c0)``: the initial set is the invariant ellipsoid {yᵀP0y ≤ c0} proven by an
        earlier stage instead of the ball (P0 rational, c0 rational)."""
        from flint import ctx

        old, ctx.prec = ctx.prec, self.PREC
        try:
            return self._bound(P, r0, mu, kappa_slack, start)
        finally:
            ctx.prec = old

    def _bound(self, P, r0, mu, kappa_slack, start=None) -> EllipsoidBound:
        k = self.k
        exact = mu is not None
        if exact:
            Pm = sp.Matrix(P)
            Pb = [[_fq_ball(Pm[a, b]) for b in range(k)] for a in range(k)]
            Pinv_m = Pm.inv()
            Pinv = [[_fq_ball(Pinv_m[a, b]) for b in range(k)] for a in range(k)]
            mu_min, mu_max = _fq_ball(mu[0]), _fq_ball(mu[1])
            Pf = np.array(Pm.evalf(20), dtype=float)
        else:
            Pf = np.asarray(P, dtype=float)
            Pb = [[arb(float(Pf[a, b])) for b in range(k)] for a in range(k)]
            Pinv_f = np.linalg.inv(Pf)
            Pinv = [[arb(float(Pinv_f[a, b])) for b in range(k)] for a in range(k)]
            ev = np.linalg.eigvalsh(Pf)
            if ev.min() <= 0:
                return EllipsoidBound(False, "P is not positive definite")
            mu_min, mu_max = arb(float(ev.min())), arb(float(ev.max()))
        cen = [_ball(c) for c in self.center]
        norm_c = sum((cen[a] * Pb[a][b] * cen[b] for a in range(k) for b in range(k)), arb(0))
        norm_c = arb(_upper_float(norm_c)).sqrt() if float(norm_c.upper()) > 0 else arb(0)
        if start is None:
            root_c2 = mu_max.sqrt() * _ball(sp.Rational(Fraction(r0))) + norm_c
            c2f = _upper_float(root_c2 * root_c2)
        else:
            # {y'P0y <= c0} ⊆ {y'Py <= lam c0} when lam P0 - P >= 0 (exact LDL' for the proof)
            P0, c0 = start
            lam = containment_factor(sp.Matrix(P0), Pm) if exact else _float_containment(P0, Pf)
            if lam is None:
                return EllipsoidBound(False, "the earlier stage's ellipsoid is not proven inside {V <= c2}")
            c2f = _upper_float(_ball(lam) * _ball(sp.Rational(c0)))
        c2 = level_above(c2f) if exact else c2f  # rounded up: the initial set stays inside
        c2b = _ball(c2)
        hull = [_upper_float((c2b * Pinv[i][i]).sqrt()) for i in range(k)]
        box = [arb(0, h) for h in hull]
        # (i) interval Jacobian on the hull box, (ii) M = Hm - diag(row sums of R)
        J = [ev.at(box)[1] for ev in self.grads]
        if not all(x.is_finite() for row in J for x in row):
            return EllipsoidBound(False, "the field's Jacobian is not bounded on the box hull of {V <= c2}")
        Jm = [[arb(x.mid()) for x in row] for row in J]
        PJ = [[sum((Pb[a][j] * Jm[j][b] for j in range(k)), arb(0)) for b in range(k)] for a in range(k)]
        M = [[-(PJ[a][b] + PJ[b][a]) for b in range(k)] for a in range(k)]
        # J = Jm + sum rho_jb theta_jb e_j e_b' (|theta| <= 1): each term of -(J'P + PJ) is bounded by
        # |2 (p_j'y) y_b| rho_jb <= rho_jb (t (p_j'y)^2 + y_b^2 / t), p_j = P e_j, t balanced in P's metric
        for j in range(k):
            for bb in range(k):
                rad = arb(round_up(float(J[j][bb].rad())) + round_up(abs(float(J[j][bb].mid()) - float(Jm[j][bb].mid()))))
                if float(rad.upper()) == 0:
                    continue
                t = arb(math.sqrt(max(float(Pinv[bb][bb].mid()), 1e-300) / max(float(Pb[j][j].mid()), 1e-300)))
                for a in range(k):
                    for c in range(k):
                        M[a][c] = M[a][c] - rad * t * Pb[a][j] * Pb[c][j]
                M[bb][bb] = M[bb][bb] - rad / t
        # the friction part of the inputs, |delta_f| <= k_f2 |q'|, in the matrix too:
        # 2 |G'Py| k_f2 |y_dq| <= t y'PGG'Py + (k_f2^2 / t) |y_dq|^2 (when q'* = 0)
        Gb = self.G_ev.at(box)
        n = len(Gb[0])
        PG = [[sum((Pb[a][j] * Gb[j][b] for j in range(k)), arb(0)) for b in range(n)] for a in range(k)]
        X = [[sum((Gb[j][a] * PG[j][b] for j in range(k)), arb(0)) for b in range(n)] for a in range(n)]
        sigma = _gershgorin_upper(X).sqrt()
        kf2 = _ball(self.sys.k_f2)
        friction_in_matrix = self.sys.k_f2 != 0 and self.dq_center == 0
        # U >= PGG'P on the box (mid + row sums of the radii): |G'Py|^2 <= y'Uy
        U = [[sum((PG[a][i] * PG[c][i] for i in range(n)), arb(0)) for c in range(k)] for a in range(k)]
        U = [[arb(U[a][c].mid()) + (sum((arb(U[a][j].rad()) for j in range(k)), arb(0)) if a == c else arb(0))
              for c in range(k)] for a in range(k)]
        if friction_in_matrix:
            # 2 |G'Py| k_f2 |y_dq| <= t y'Uy + (k_f2^2 / t) |y_dq|^2, t balanced in P's metric
            rho_f = _gershgorin_upper([[Pinv[a][c] for c in self.dq] for a in self.dq]).sqrt()
            t = arb(float((kf2 * rho_f / sigma).mid())) if sigma > 0 else arb(1)
            for a in range(k):
                for c in range(k):
                    M[a][c] = M[a][c] - t * U[a][c]
            for i in self.dq:
                M[i][i] = M[i][i] - kf2 * kf2 / t
        # (iii) the load term by the S-procedure: 2 d |G'Py| <= tau |G'Py|^2 + d^2 / tau, so with
        # M - kappa P - tau U > 0 (interval LDL'): -V' >= kappa V - d^2 / tau - (the sqrt(V) terms).
        # tau maximizes tau kappa(tau) on floats (a hint); the check decides
        d = _ball(self.sys.d_rest)
        Mf = np.array([[float(x.mid()) for x in row] for row in M])
        Uf = np.array([[float(x.mid()) for x in row] for row in U])
        try:
            Li = np.linalg.inv(np.linalg.cholesky(Pf))
            Mt, Ut = Li @ ((Mf + Mf.T) / 2) @ Li.T, Li @ ((Uf + Uf.T) / 2) @ Li.T
            lam0 = float(np.linalg.eigvalsh(Mt).min())
        except np.linalg.LinAlgError:
            return EllipsoidBound(False, "P is not positive definite (floats)")
        if not lam0 > 0:
            return EllipsoidBound(False, f"the quadratic part is not definite on the box hull of {{V <= c2}} "
                                  f"(float estimate of its level against P: {lam0:.3g})", c2=float(c2))
        u_top = float(np.linalg.eigvalsh(Ut).max())
        taus = [0.0] if float(d.upper()) == 0 or u_top <= 0 else [lam0 / u_top * f for f in np.linspace(0.02, 0.98, 49)]
        tau_f, lam = 0.0, lam0
        if taus != [0.0]:
            best = -math.inf
            for tf in taus:
                kap = float(np.linalg.eigvalsh(Mt - tf * Ut).min())
                if tf * kap > best:
                    best, tau_f, lam = tf * kap, tf, kap
        tau = arb(tau_f)
        kappa = None
        for slack in kappa_slack:
            kap = arb(float(below(lam * (1 - slack))))  # below the float estimate; the check decides
            if interval_positive_definite([[M[a][c] - kap * Pb[a][c] - tau * U[a][c] for c in range(k)]
                                           for a in range(k)]):
                kappa = kap
                break
        if kappa is None:
            return EllipsoidBound(False, f"M - kappa P - tau U > 0 not proven (float kappa about {lam:.3g})", c2=float(c2))
        # (iv) the remaining terms: friction (when not in M) and the residual, both times sqrt(V)
        rho = _gershgorin_upper([[Pinv[a][c] for c in self.dq] for a in self.dq]).sqrt() if self.dq else arb(0)
        r_P = sum((self.r[a] * Pb[a][c] * self.r[c] for a in range(k) for c in range(k)), arb(0))
        r_P = arb(_upper_float(r_P)).sqrt() if float(r_P.upper()) > 0 else arb(0)
        kappa_eff = kappa if friction_in_matrix else kappa - 2 * sigma * kf2 * rho
        if not kappa_eff > 0:
            return EllipsoidBound(False, "the friction bound k_f2 |q'| uses up the decay rate "
                                  f"(kappa = {float(kappa.mid()):.4g}, 2 sigma k_f2 rho = "
                                  f"{float((2 * sigma * kf2 * rho).mid()):.4g})", c2=float(c2))
        if tau_f > 0:
            const, lin = d * d / tau, r_P + sigma * kf2 * arb(round_up(self.dq_center))
        else:  # no load term in M: Cauchy-Schwarz, 2 d |G'Py| <= 2 d sigma sqrt(V)
            const, lin = arb(0), r_P + sigma * (d + kf2 * arb(round_up(self.dq_center)))
        # on {V <= c2}: -V' >= kappa_eff V - const - 2 lin sqrt(c2) = kappa_eff (V - v*)
        v_star = (const + 2 * lin * c2b.sqrt()) / kappa_eff
        c1f = _upper_float((1 + _ball(self.EPS)) ** 2 * v_star)
        c1 = level_above(c1f) if exact else c1f  # rounded up: V' < 0 from c1 on needs c1 >= c1f
        c1b = _ball(c1)
        if not c1b < c2b:
            return EllipsoidBound(False, f"the ultimate level c1 = {c1f:.4g} is not below c2 = {float(c2):.4g}: the "
                                  "bounded inputs are too large for these gains on this ball", c1=c1f, c2=float(c2),
                                  kappa=float(kappa.mid()), kappa_eff=float(kappa_eff.lower()), b=float(v_star.upper()))
        if not c1b > v_star:
            # v* = 0: no input reaches the loop, V - v* = V only decays exponentially and no finite t1
            # reaches {V <= 0}; that is stability (claim LAS), not an ultimate bound
            return EllipsoidBound(False, "no bounded input reaches the loop (v* = 0): the ultimate set would be the "
                                  "rest point itself, reached in no finite time; claim LAS instead", c1=c1f,
                                  c2=float(c2))
        eta = _upper_float(arb(round_up(math.sqrt(sum(float(c) ** 2 for c in self.center)) * (1 + 1e-12)))
                           + (c1b / mu_min).sqrt())
        # V - v* <= (V0 - v*) exp(-kappa_eff t): the time to reach c1 from c2
        t1 = _upper_float(((c2b - v_star) / (c1b - v_star)).log() / kappa_eff)
        friction_note = ", the friction's k_f2 |q'| in M" if friction_in_matrix else ""
        detail = (f"-V' >= kappa (V - v*) on {{V <= {c2}}} (y = x - x*, V = y'Py): kappa = {float(kappa_eff.lower()):.4g} "
                  f"with M - kappa P - tau U > 0 (interval LDL'; M from the interval Jacobian on the box hull"
                  f"{friction_note}; U >= PGG'P, tau = {tau_f:.4g} for the load d = {float(self.sys.d_rest):g}: "
                  f"2 d |G'Py| <= tau |G'Py|^2 + d^2/tau), v* = (d^2/tau + 2 (|r|_P + ...) sqrt(c2)) / kappa <= "
                  f"{float(v_star.upper()):.4g} (|r|_P <= {float(r_P.upper()):.3g}); so V' < 0 on {{{c1} <= V <= {c2}}}")
        return EllipsoidBound(True, detail, c1f, float(c2), float(kappa.lower()), float(kappa_eff.lower()),
                              float(v_star.upper()), eta, t1, c1 if exact else None, c2 if exact else None)

    # choosing P -----------------------------------------------------------------------------------
    def weights(self, r0: float, objective=None, start=None,
                grid=(0.01, 0.1, 1.0, 10.0, 100.0)) -> tuple[np.ndarray | None, EllipsoidBound | None]:
        """W = diag(w) for AᵀP + PA = −W (A the Jacobian at ξ*) minimizing the estimated η (or
        ``objective(bound, P)``): block weights from ``grid``⁴, then at most three rounds of a
        coordinate-wise refinement. Floats only: the proof decides."""
        import itertools

        score_of = objective or (lambda bd, P: bd.eta)
        n = self.k // 4

        def score(w):
            try:
                P = float_lyapunov(self.A, w)
                bd = self.bound(P, r0, start=start)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                return math.inf, None
            return (score_of(bd, P) if bd.holds else math.inf), bd

        best, best_s, best_bd = None, math.inf, None
        for w in itertools.product(grid, repeat=4):
            w = np.repeat(np.array(w), n)
            s, bd = score(w)
            if s < best_s:
                best, best_s, best_bd = w, s, bd
        if best is None:
            return None, None
        for _ in range(3):
            improved = False
            for i in range(self.k):
                for f in (0.1, 0.3, 3.0, 10.0):
                    w = best.copy()
                    w[i] *= f
                    s, bd = score(w)
                    if s < best_s * (1 - 1e-6):
                        best, best_s, best_bd, improved = w, s, bd, True
            if not improved:
                break
        return best, best_bd

    def gramian_candidates(self, r0: float, start=None, objective=None):
        """Float P's of the invariant-ellipsoid family of the linear part: X = P⁻¹ solves
        (A + α/2)X + X(A + α/2)ᵀ + ggᵀ/α + εI = 0 (g = G at ξ*), the ellipsoid that
        x' = Ax + gδ, |δ| ≤ 1, keeps for every α in (0, 2 min |Re λ(A)|). Returns the (P, bound)
        with the smallest estimated η, or (None, None). Floats: the proof decides."""
        from scipy.linalg import solve_continuous_lyapunov

        score_of = objective or (lambda bd, P: bd.eta)
        ev = np.linalg.eigvals(self.A)
        if not (ev.real < 0).all():
            return None, None
        g = np.array([[float(x.mid()) for x in row] for row in self.G_ev.at([arb(0)] * self.k)])
        a_max = 2 * float(-ev.real.max())
        best, best_bd = None, None
        for frac in np.linspace(0.05, 0.95, 19):
            for eps in (1e-6, 1e-3):
                alpha = a_max * frac
                Q = g @ g.T / alpha
                Q = Q + eps * max(float(np.trace(Q)), 1e-12) * np.eye(self.k)
                try:
                    X = solve_continuous_lyapunov(self.A + alpha / 2 * np.eye(self.k), -Q)
                    X = (X + X.T) / 2
                    P = np.linalg.inv(X)
                    P = (P + P.T) / 2
                    P = P / np.abs(P).max()
                    bd = self.bound(P, r0, start=start)
                except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                    continue
                if bd.holds and (best_bd is None or score_of(bd, P) < score_of(best_bd, best)):
                    best, best_bd = P, bd
        return best, best_bd

    def position_reach(self, bd: EllipsoidBound, P) -> float:
        """Floats (a hint): the largest |x_i| over the ultimate ellipsoid for the position errors (the
        first quarter of x: e, or q - q_d)."""
        Pinv = np.linalg.inv(np.array(sp.Matrix(P).evalf(20), dtype=float) if isinstance(P, sp.MatrixBase) else P)
        return max(abs(float(self.center[i])) + math.sqrt(max(bd.c1, 0.0) * Pinv[i, i]) for i in range(self.k // 4))


def _rational_quadratic_v(Pf: np.ndarray, xi,
                          why: str = "P proposed by the invariant-ellipsoid Gramian at the rest point") -> QuadraticV:
    """V = ξᵀPξ with P the float matrix rounded to rationals (8 digits); P ≻ 0 and its eigenvalue
    bounds exact."""
    k = Pf.shape[0]
    P = sp.Matrix(k, k, lambda i, j: proposed(Pf[min(i, j), max(i, j)]))
    pd = positive_definite(P)
    if not pd.holds:
        raise Refused(f"the rounded Lyapunov matrix is not positive definite ({pd.reason})")
    x = sp.Matrix(xi)
    mu_min, mu_max = eigenvalue_bounds(P)
    return QuadraticV(sp.ImmutableMatrix(P), sp.expand((x.T * P * x)[0]), pd.reason, mu_min, mu_max, why)


def _float_containment(P0, P: np.ndarray) -> float | None:
    """Floats (a hint): λ_max(P0⁻¹P), the factor with {yᵀP0y ≤ c} ⊆ {yᵀPy ≤ λc}."""
    P0f = np.array(sp.Matrix(P0).evalf(20), dtype=float)
    try:
        Li = np.linalg.inv(np.linalg.cholesky(P0f))
    except np.linalg.LinAlgError:
        return None
    return float(np.linalg.eigvalsh(Li @ P @ Li.T).max()) * (1 + 1e-9)


def _group_bounds(c1: sp.Rational, P: sp.Matrix, center, names) -> dict[str, float]:
    """Per group of coordinates (plant e, e' / observer or filter states): ‖x_g‖ ≤ ‖x*_g‖ +
    √(c1 λ_max((P⁻¹)_gg)) on the ellipsoid {(x − x*)ᵀP(x − x*) ≤ c1} (Gershgorin, exact rationals)."""
    Pinv = sp.Matrix(P).inv()
    k = len(names)
    half = k // 2
    out = {}
    for label, idx in (("plant (first half of x)", range(half)), ("controller (second half of x)", range(half, k))):
        idx = list(idx)
        top = max(sum(abs(Pinv[a, b]) for b in idx) for a in idx)
        c_norm = math.sqrt(sum(float(center[i]) ** 2 for i in idx))
        out[label + ": " + ", ".join(names[i] for i in idx)] = round_up(c_norm * (1 + 1e-12) + round_up(
            float(_fq_ball(c1 * top).sqrt().upper())))
    return out


MAX_UUB_STAGES = 4


def _stage_v(proposal: np.ndarray, A: sp.Matrix, xi) -> QuadraticV:
    """The rational V of a float proposal: a full P (Gramian) or weights for A'P + PA = -diag(w)."""
    if proposal.ndim == 2:
        return _rational_quadratic_v(proposal, xi)
    return quadratic_v(A, xi, proposal, why="P proposed at the rest point")


def _proposal_text(proposal: np.ndarray) -> str:
    if proposal.ndim == 2:
        return "P from the invariant-ellipsoid Gramian of the linear part at x*"
    return f"P from A'P + PA = -W at x*, W = diag{_weights_text(proposal)}"


def _prove_uub_ellipsoid(sys_: UUBSystem, r0: float) -> UUBProof:
    """UUB by ``EllipsoidUUB``: P chosen on floats for the smallest η, then the bound with P rational.

    Then in stages: the proven ultimate ellipsoid {V_k ≤ c1_k} is invariant, so it can serve as the
    initial set of a new V_{k+1} (c2_{k+1} = λ c1_k with λP_k − P_{k+1} ≻ 0, exact): its box hull is
    small, the interval Jacobian nearly the linear one, and the next ultimate set smaller. Each stage
    is a complete proof; every stage's ellipsoid contains the trajectories from its t1 on, so the
    ultimate box is their intersection and t1 the sum."""
    name = "V' < 0 outside an ellipsoid about the rest point (matrix bounds)"
    stages: list[tuple] = []  # (weights, QuadraticV, EllipsoidBound)
    try:
        E = EllipsoidUUB(sys_)
        A = sp.Matrix(E.A.tolist())
        start = None
        while len(stages) < MAX_UUB_STAGES:
            grid = (0.01, 0.1, 1.0, 10.0, 100.0) if not stages else (0.01, 1.0, 100.0)
            weights, hint = E.weights(r0, start=start, grid=grid)
            gram, gram_hint = E.gramian_candidates(r0, start=start)
            if gram is not None and (hint is None or gram_hint.eta < hint.eta):
                weights, hint = gram, gram_hint  # a full float P, not weights
            if weights is None:
                if not stages:
                    return UUBProof(None, (Step(name, None, "no Lyapunov weight tried gives a float estimate of the "
                                                "bound with c1 < c2 (the interval Jacobian on the hull of the initial "
                                                "level set is too wide, or the inputs too large)"),))
                break
            if stages and not hint.eta < 0.98 * stages[-1][2].eta:
                break  # the float estimate says the next stage would not shrink eta by 2 %
            try:
                Q = _stage_v(weights, A, sys_.coords.xi)
            except Refused:
                if not stages:
                    raise
                break  # the earlier stages stand on their own
            bd = E.bound(Q.P, r0, (Q.mu_min, Q.mu_max), start=start)
            if not bd.holds:
                if not stages:
                    return UUBProof(None, (Step(name, None, f"with P rational: {bd.detail}"),))
                break
            stages.append((weights, Q, bd))
            start = (sp.Matrix(Q.P), bd.c1_exact)
        # one more V from the last ellipsoid, chosen for the position error (the ultimate box is
        # the intersection of all the proven ellipsoids, so a V that is good for e alone helps)
        if stages:
            reach = E.position_reach
            weights, hint = E.weights(r0, objective=reach, start=start, grid=(0.01, 1.0, 100.0))
            gram, gram_hint = E.gramian_candidates(r0, start=start, objective=reach)
            if gram is not None and (hint is None or reach(gram_hint, gram) < reach(hint, float_lyapunov(E.A, weights))):
                weights, hint = gram, gram_hint
            best_reach = min(reach(st[2], st[1].P) for st in stages)
            if weights is not None and reach(hint, weights if weights.ndim == 2 else float_lyapunov(E.A, weights)) < 0.98 * best_reach:
                try:
                    Q = _stage_v(weights, A, sys_.coords.xi)
                    bd = E.bound(Q.P, r0, (Q.mu_min, Q.mu_max), start=start)
                    if bd.holds:
                        stages.append((weights, Q, bd))
                except Refused:
                    pass  # the earlier stages stand on their own
    except Refused as exc:
        return UUBProof(None, (Step(name, None, str(exc)),))
    except Unsupported as exc:
        return UUBProof(None, (Step(name, None, f"interval evaluation: {exc}"),))
    names = list(sys_.coords.names)
    center = E.center
    y = sp.Matrix([s - c for s, c in zip(sys_.coords.xi, center)])
    lo_box = [-math.inf] * len(names)
    hi_box = [math.inf] * len(names)
    steps: list[Step] = []
    evidence_stages = []
    t1 = 0.0
    for k, (weights, Q, bd) in enumerate(stages):
        c1, c2 = bd.c1_exact, bd.c2_exact
        Pinv = sp.Matrix(Q.P).inv()
        for i in range(len(names)):
            h = round_up(float(_fq_ball(c1 * Pinv[i, i]).sqrt().upper()))
            lo_box[i] = max(lo_box[i], round_down(float(center[i]) - h))
            hi_box[i] = min(hi_box[i], round_up(float(center[i]) + h))
        t1 = round_up(t1 + bd.t1)
        label = f"stage {k + 1}: "
        if k == 0:
            steps.append(Step("V = (x - x*)'P(x - x*) positive definite", True,
                              f"x* = ({', '.join(format_expr(c) for c in center)}) rational, near the rest point of the "
                              "loop without u* (a float root proposes it; the residual F(x*) is kept as a bounded term); "
                              f"{_proposal_text(weights)}, chosen on float estimates of eta, rounded; {Q.pd}"))
            steps.append(Step("initial ball inside {V <= c2}", True,
                              f"sqrt(c2) >= sqrt(lambda_max(P)) r0 + |x*|_P with lambda_max(P) <= {Q.mu_max} "
                              f"(exact LDL'), r0 = {r0:g}"))
        else:
            steps.append(Step(label + "the previous ultimate ellipsoid inside {V <= c2}", True,
                              f"V_{k + 1}, {_proposal_text(weights)}: lambda P_{k} - P_{k + 1} > 0 (exact LDL') "
                              f"and c2 = lambda c1_{k}; {Q.pd}"))
        steps.append(Step(label + name, True, bd.detail))
        steps.append(Step(label + "ultimate bound", True,
                          f"{{V <= {c1}}} ⊆ {{|x| <= {bd.eta:.6g}}} (|x*| + sqrt(c1 / lambda_min(P)), lambda_min(P) >= "
                          f"{Q.mu_min}); {{V <= {c2}}} is invariant and {{V <= {c1}}} is reached within {bd.t1:.4g} s "
                          "(V - v* decays at least like exp(-kappa t)) and never left"))
        evidence_stages.append({"P": [[str(v) for v in row] for row in Q.P.tolist()], "c1": str(c1), "c2": str(c2),
                                "eta": bd.eta, "t1": bd.t1, "kappa": bd.kappa, "b": bd.b,
                                "proposal": _proposal_text(weights)})
    weights, Q, bd = stages[-1]
    eta = min(st[2].eta for st in stages)
    c1, c2 = bd.c1_exact, bd.c2_exact
    V = sp.expand((y.T * sp.Matrix(Q.P) * y)[0])
    box = ", ".join(f"{nm} in [{lo:.4g}, {hi:.4g}]" for nm, lo, hi in zip(names, lo_box, hi_box))
    evidence = {"coordinates": sys_.coords.meaning, "bounded_inputs": list(sys_.inputs),
                "method": (f"ellipsoid about the rest point in {len(stages)} stage(s): interval Jacobian on the box "
                           "hull of {V <= c2}, matrix bounds (no box cover)"),
                "center": [format_expr(c) for c in center],
                "P": [[str(v) for v in row] for row in Q.P.tolist()], "V": format_expr(V),
                "c1": str(c1), "c2": str(c2), "eta": eta, "initial_radius": float(r0),
                "t1_bound": t1, "decay_rate": bd.kappa_eff, "kappa": bd.kappa, "b": bd.b,
                "ultimate_box": box, "stages": evidence_stages,
                "eta_groups": {k: round(v, 6) for k, v in _group_bounds(c1, Q.P, center, names).items()},
                "annulus": f"{{{c1} <= V <= {c2}}}", "boxes": 0}
    return UUBProof(True, tuple(steps), c1, c2, eta, float(r0), bd.kappa_eff, 0, evidence)
