"""Exact zero decisions for feedback linearization: at x0, and identically near x0.

Pure sympy, no I/O. Every condition of Theorem 1 (ranks of the ad_f^i g, Eq. (23); involutivity;
the relative degree after Eq. (18); the Brunovsky identities of Eq. (17)) comes down to "is this
expression zero?". ``ZeroTester`` answers with a proof or not at all:

- identically zero near x0: an identity (``expand``/``cancel``, then ``simplify``), at the
  parameter values;
- not identically zero near x0: a non-zero exact Taylor coefficient of t -> e(x0 + t d) at t = 0
  for a rational direction d (``TruncatedSeries``). A function analytic at x0 with a non-zero
  Taylor coefficient cannot vanish on a neighbourhood of x0;
- otherwise None (undecided), with a numerical hint at most.
"""

from __future__ import annotations

import random
from collections.abc import Mapping

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.theory.feedback_linearization.affine_system import AffineSystem
from nlverify.exact.decide import decide_zero
from nlverify.theory.feedback_linearization.lie import tidy

__all__ = ["ZeroTester", "NoSeries", "TruncatedSeries", "decide_constant", "format_point", "prove_identities"]


def _witness_points(system: AffineSystem, count: int = 3, seed: int = 20261213) -> list[dict]:
    """Exact rational points near x0 (offsets of a few hundredths to a few tenths), fixed seed."""
    rng = random.Random(seed)
    x0 = [system.numeric(v) for v in system.x0]
    points = []
    for _ in range(count):
        offsets = [sp.Rational(rng.choice((-1, 1)) * rng.randint(3, 40), rng.choice((97, 101, 103)))
                   for _ in system.states]
        points.append({x: c + d for x, c, d in zip(system.states, x0, offsets)})
    return points


class ZeroTester:
    """Decides ``expr == 0`` at x0 and identically near x0, exactly; None when it cannot.

    "Identically zero near x0" is proven by an identity (``expand``/``cancel``, then ``simplify``).
    "Not identically zero near x0" is proven by a non-zero Taylor coefficient at x0: the
    Taylor coefficient of order j <= TAYLOR_ORDER of t -> expr(x0 + t d) at t = 0, for an exact rational
    direction d, evaluated exactly. For a function analytic at x0 that is a proof (it cannot
    vanish on any neighbourhood of x0). A non-zero value at a point farther away is reported as a
    hint only (the answer stays None): the function might be singular in between.
    """

    TAYLOR_ORDER = 6
    SIMPLIFY_OPS = 600
    DIFFERENTIATE_OPS = 80   # the fallback (functions without a series rule) stays small
    DIFFERENTIATE_ORDER = 3

    def __init__(self, system: AffineSystem) -> None:
        self.system = system
        self.points = _witness_points(system)
        self.x0 = dict(zip(system.states, [system.numeric(v) for v in system.x0]))
        self.directions = [{x: p[x] - self.x0[x] for x in system.states} for p in self.points[:2]]
        self.hint = ""

    def value_at(self, expr: sp.Expr, point: Mapping[sp.Symbol, sp.Expr]) -> bool | None:
        """Is the constant expr(point) zero? None when undefined there or undecidable."""
        value = self.system.numeric(as_sympy(expr)).xreplace(dict(point))
        return decide_constant(value)

    def zero_at_x0(self, expr: sp.Expr) -> bool | None:
        return self.value_at(expr, self.x0)

    def identically_zero(self, expr: sp.Expr) -> tuple[bool | None, str]:
        """(True, "") proven zero near x0; (False, witness) proven not; (None, hint) undecided."""
        expr = as_sympy(expr)
        if expr == 0:
            return True, ""
        # The decision is about the design, i.e. at its parameter values; substituting them first
        # also makes ``cancel`` far cheaper than on the symbolic-parameter form.
        numeric = tidy(self.system.numeric(expr))
        if numeric == 0:
            return True, ""
        witness = self._taylor_witness(numeric)
        if witness:
            return False, witness
        if sp.count_ops(numeric) <= self.SIMPLIFY_OPS:  # simplify can take minutes on big ones
            try:
                if sp.simplify(numeric) == 0:
                    return True, ""
            except Exception:  # simplify is a heuristic; failing to prove is not an error
                pass
        for point in self.points:  # a hint only, so a plain 30-digit evaluation is enough
            try:
                approx = sp.N(numeric.xreplace(point), 30)
                big = bool(approx.is_comparable and abs(approx) > sp.Float(10) ** -15)
            except Exception:
                big = False
            if big:
                return None, (f"about {sp.N(approx, 6)} at {format_point(point)}, but its Taylor expansion at "
                              f"x0 vanishes to order {self.TAYLOR_ORDER} along the directions tried")
        return None, "neither proven zero nor shown non-zero"

    def _taylor_witness(self, numeric: sp.Expr) -> str:
        for d in self.directions:
            line = {x: (self.x0[x], d[x]) for x in self.system.states}
            try:
                coeffs = TruncatedSeries(line, self.TAYLOR_ORDER).of(numeric)
            except NoSeries:
                coeffs = self._coefficients_by_differentiation(numeric, d)
            for j, value in enumerate(coeffs):
                if decide_constant(value) is False:
                    if j == 0:
                        return f"it is {_short(value)} != 0 at x0"
                    return (f"its order-{j} Taylor coefficient along x0 + t*{_fmt_vector(d)} is {_short(value)} "
                            "!= 0 (exact), so it does not vanish on any neighbourhood of x0")
        return ""

    def _coefficients_by_differentiation(self, numeric: sp.Expr, d) -> list[sp.Expr]:
        """Fallback for functions the series evaluator lacks; bounded, as derivatives swell."""
        if sp.count_ops(numeric) > self.DIFFERENTIATE_OPS:
            return []
        t = sp.Dummy("t")
        h = numeric.xreplace({x: self.x0[x] + t * d[x] for x in self.system.states})
        out = []
        for j in range(self.DIFFERENTIATE_ORDER + 1):
            if j:
                h = sp.diff(h, t)
            out.append(h.xreplace({t: 0}) / sp.factorial(j))
        return out


class NoSeries(Exception):
    """The expression uses something the truncated-series evaluator does not handle."""


class TruncatedSeries:
    """Exact Taylor coefficients c_0..c_K of t -> e(x0 + t d), by truncated power-series arithmetic.

    Far cheaper than differentiating K times (which swells the expression): every node of the
    tree becomes K + 1 exact coefficients, combined by the standard recurrences (products by
    Cauchy sums; a^p, exp, log, sin/cos by their ODE recurrences, which need a_0 != 0 for a^p
    with non-integer or negative p and for log; a zero a_0 there raises ``NoSeries``).
    """

    def __init__(self, line: Mapping[sp.Symbol, tuple[sp.Expr, sp.Expr]], order: int) -> None:
        self.line = line
        self.K = order
        self.memo: dict[sp.Basic, list[sp.Expr]] = {}

    def const(self, value) -> list[sp.Expr]:
        return [as_sympy(value)] + [sp.Integer(0)] * self.K

    def of(self, e: sp.Expr) -> list[sp.Expr]:
        if e in self.memo:
            return self.memo[e]
        out = self._of(e)
        out = [sp.expand(c) if not c.is_Rational else c for c in out]
        self.memo[e] = out
        return out

    def _of(self, e: sp.Expr) -> list[sp.Expr]:
        K = self.K
        if e in self.line:
            c0, d = self.line[e]
            c0, d = as_sympy(c0), as_sympy(d)
            return [c0, d] + [sp.Integer(0)] * (K - 1) if K >= 1 else [c0]
        if e.is_number:
            return self.const(e)
        if e.is_Add:
            acc = [sp.Integer(0)] * (K + 1)
            for arg in e.args:
                acc = [a + b for a, b in zip(acc, self.of(arg))]
            return acc
        if e.is_Mul:
            acc = self.const(1)
            for arg in e.args:
                acc = self.mul(acc, self.of(arg))
            return acc
        if e.is_Pow:
            base, p = e.args
            if not p.is_number:
                raise NoSeries
            a = self.of(base)
            if p.is_Integer and p >= 0:
                out, power, k = self.const(1), a, int(p)
                while k:
                    if k & 1:
                        out = self.mul(out, power)
                    power = self.mul(power, power)
                    k >>= 1
                return out
            return self.power(a, p)
        if len(e.args) == 1:
            a = self.of(e.args[0])
            if isinstance(e, sp.exp):
                return self.exp(a)
            if isinstance(e, (sp.sin, sp.cos)):
                s, c = self.sincos(a)
                return s if isinstance(e, sp.sin) else c
            if isinstance(e, sp.log):
                return self.log(a)
            if isinstance(e, sp.tan):
                s_, c_ = self.sincos(a)
                return self.mul(s_, self.power(c_, sp.Integer(-1)))
            if isinstance(e, (sp.sinh, sp.cosh, sp.tanh)):
                ep, em = self.exp(a), self.exp([-c for c in a])
                sh = [(u - v) / 2 for u, v in zip(ep, em)]
                ch = [(u + v) / 2 for u, v in zip(ep, em)]
                if isinstance(e, sp.sinh):
                    return sh
                return ch if isinstance(e, sp.cosh) else self.mul(sh, self.power(ch, sp.Integer(-1)))
            if isinstance(e, sp.atan):
                # b' = a' / (1 + a^2): integrate the product series term by term
                q = self.power([1 + c for c in self.mul(a, a)][:1] + self.mul(a, a)[1:], sp.Integer(-1))
                b = [sp.atan(a[0])]
                for k in range(1, self.K + 1):
                    b.append(sp.Rational(1, k) * sum((j * a[j] * q[k - j] for j in range(1, k + 1)), sp.Integer(0)))
                return b
        raise NoSeries

    def mul(self, a, b):
        return [sum((a[j] * b[k - j] for j in range(k + 1)), sp.Integer(0)) for k in range(self.K + 1)]

    def power(self, a, p):
        if decide_constant(a[0]) is not False:
            raise NoSeries
        b = [a[0] ** p]
        for k in range(1, self.K + 1):
            b.append(sum((((p + 1) * j - k) * a[j] * b[k - j] for j in range(1, k + 1)), sp.Integer(0)) / (k * a[0]))
        return b

    def exp(self, a):
        b = [sp.exp(a[0])]
        for k in range(1, self.K + 1):
            b.append(sp.Rational(1, k) * sum((j * a[j] * b[k - j] for j in range(1, k + 1)), sp.Integer(0)))
        return b

    def sincos(self, a):
        s, c = [sp.sin(a[0])], [sp.cos(a[0])]
        for k in range(1, self.K + 1):
            s.append(sp.Rational(1, k) * sum((j * a[j] * c[k - j] for j in range(1, k + 1)), sp.Integer(0)))
            c.append(-sp.Rational(1, k) * sum((j * a[j] * s[k - j] for j in range(1, k + 1)), sp.Integer(0)))
        return s, c

    def log(self, a):
        if decide_constant(a[0]) is not False:
            raise NoSeries
        b = [sp.log(a[0])]
        for k in range(1, self.K + 1):
            b.append((a[k] - sp.Rational(1, k) * sum((j * b[j] * a[k - j] for j in range(1, k)), sp.Integer(0))) / a[0])
        return b


def decide_constant(value: sp.Expr) -> bool | None:
    """Is the constant ``value`` zero? Exact (``decide_zero``); None when undefined or undecided."""
    value = as_sympy(value)
    if not value.is_number or value.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        return None
    try:
        return decide_zero(value)
    except (ValueError, TypeError, ZeroDivisionError):
        return None


def _short(value: sp.Expr) -> str:
    text = str(value)
    return text if len(text) <= 60 else f"{sp.N(value, 8)}..."


def _fmt_vector(d: Mapping[sp.Symbol, sp.Expr]) -> str:
    return "(" + ", ".join(str(v) for v in d.values()) + ")"


def format_point(point: Mapping[sp.Symbol, sp.Expr] | None) -> str:
    """(x1=..., x2=...) for messages."""
    if not point:
        return ""
    return "(" + ", ".join(f"{k.name}={v}" for k, v in point.items()) + ")"


def prove_identities(residuals, tester: ZeroTester, what: str) -> tuple[bool | None, str]:
    """Prove every residual identically zero near x0 (e.g. the Brunovsky identities of Eq. (17))."""
    for e in residuals:
        zero, why = tester.identically_zero(e)
        if zero is False:
            return False, f"{what} fails: a residual is not identically zero ({why})"
        if zero is None:
            return None, f"could not prove {what} (a residual did not simplify to zero)"
    return True, f"{what} proven symbolically ({len(residuals)} identities)"
