"""The closed loop as an exact polynomial vector field about its equilibrium.

``loop_from_field`` takes the loop's right-hand side (parameters substituted as exact rationals),
shifts to error coordinates e = X - X0, and turns a rational right-hand side into a polynomial one
by multiplying
through by a common denominator D(e) that is proven positive everywhere. Trajectories of
e' = D(e) F(e) are those of e' = F(e) traversed with a positive time change, so Lyapunov,
asymptotic stability and region-of-attraction statements carry over (the SOSTOOLS demo-2 trick).
Anything else (sin, cos, sqrt, abs, a denominator of unproven sign) is refused with the reason;
sin/cos of states can instead be recast (``certify.trig``) on request.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from fractions import Fraction

import sympy as sp

from nlverify.certify.poly import make_ring, poly_terms
from nlverify.symbols.names import as_sympy

__all__ = ["PolynomialLoop", "NotPolynomial", "loop_from_field", "loop_hash"]


class NotPolynomial(Exception):
    """The closed loop is outside what the SOS engine can prove things about; says why."""


@dataclass(frozen=True)
class PolynomialLoop:
    """e' = f(e) with f exact polynomials over QQ; e_i = X_i - X0_i.

    ``multiplier`` is D (1 when F was already polynomial); ``f`` is D*F. ``names`` are the spec's
    state names; ``shift`` the equilibrium X0 as exact rationals; ``sha256`` identifies the loop
    a certificate was made for (the exact polynomials, not the spec's text).
    """

    names: tuple[str, ...]
    shift: tuple[Fraction, ...]
    ring: object
    gens: tuple
    f: tuple
    multiplier: object
    multiplier_reason: str
    sha256: str
    # sin/cos recast (``certify.trig``): (angle, sin variable, 1 - cos variable) per angle; the
    # lifted variables come after the states in ``names``/``gens``; () for a polynomial loop
    recast: tuple = ()

    @property
    def n(self) -> int:
        """Variables of the ring (the states, then any recast s_j, v_j)."""
        return len(self.names)

    @property
    def n_states(self) -> int:
        """The original state dimension (phi margins and regions live here)."""
        return len(self.names) - 2 * len(self.recast)

    def canonical(self) -> dict:
        """The loop as plain data (sorted exponents, exact coefficients) — what the hash covers."""
        def terms(p):
            return [[list(e), str(c)] for e, c in sorted(poly_terms(p).items())]
        out = {"states": list(self.names), "equilibrium": [str(s) for s in self.shift],
               "f": [terms(fi) for fi in self.f], "multiplier": terms(self.multiplier)}
        if self.recast:  # only then: the hashes of polynomial loops stay what they were
            out["recast"] = [list(r) for r in self.recast]
        return out

    def field_text(self) -> list[str]:
        from nlverify.certify.poly import poly_to_expr
        from nlverify.symbols.printer import format_expr

        symbols = [sp.Symbol(n, real=True) for n in self.names]
        return [format_expr(poly_to_expr(fi, symbols)) for fi in self.f]

    def display_text(self, p) -> str:
        """A ring element in spec syntax, recast variables written as sin/cos of their angle."""
        from nlverify.certify.poly import poly_to_expr
        from nlverify.symbols.printer import format_expr

        return format_expr(self.display_expr(poly_to_expr(p, [sp.Symbol(n, real=True) for n in self.names])))

    def display_expr(self, expr: sp.Expr) -> sp.Expr:
        """A lifted-ring expression back in the spec's terms: s -> sin(theta), v -> 1 - cos(theta)."""
        sub = {}
        for angle, sname, vname in self.recast:
            t = sp.Symbol(angle, real=True)
            sub[sp.Symbol(sname, real=True)] = sp.sin(t)
            sub[sp.Symbol(vname, real=True)] = 1 - sp.cos(t)
        return expr.xreplace(sub)


def loop_hash(data: dict) -> str:
    """The sha256 of a loop's canonical data: what a stored certificate is bound to."""
    import json

    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def loop_from_field(states, exprs, shift=None) -> PolynomialLoop:
    """An exact polynomial loop from sympy expressions in ``states`` (parameters already numbers)."""
    states = tuple(states)
    names = tuple(s.name for s in states)
    shift = tuple(shift) if shift is not None else tuple(Fraction(0) for _ in states)
    at = {s: s + sp.Rational(v.numerator, v.denominator) for s, v in zip(states, shift)}
    numerators, denominators = [], []
    for s, e in zip(states, exprs):
        e = as_sympy(e).xreplace(at)
        if e.has(sp.Float):
            e = sp.nsimplify(e, rational=True)
        num, den = sp.fraction(sp.together(sp.expand(e)))
        for part in (num, den):
            bad = [a for a in sp.preorder_traversal(part)
                   if isinstance(a, sp.Function) or (isinstance(a, sp.Pow) and not a.exp.is_Integer)]
            if bad or not part.free_symbols <= set(states):
                what = bad[0] if bad else ", ".join(sorted(str(x) for x in part.free_symbols - set(states)))
                raise NotPolynomial(
                    f"d{s.name}/dt is not a rational function of the states ({what}); the SOS engine "
                    "needs polynomial or rational dynamics (recast sin/cos, or linearize)")
        numerators.append(sp.Poly(sp.expand(num), *states, domain=sp.QQ))
        denominators.append(sp.Poly(sp.expand(den), *states, domain=sp.QQ))
    common = sp.Poly(1, *states, domain=sp.QQ)
    for d in denominators:
        common = common.lcm(d) if not d.is_ground else common
    reason = "polynomial right-hand side"
    if not common.is_ground:
        sign, reason = _positive_everywhere(common)
        if sign is None:
            raise NotPolynomial(
                f"cannot prove the denominator {common.as_expr()} keeps one sign on all of the state "
                "space; multiplying through by it would not preserve the trajectories' direction")
        common = common * sign
    R, gens = make_ring(names)
    to_ring = lambda P: R.from_dict({k: R.domain.convert(v) for k, v in P.as_dict().items()}) if not P.is_zero else R.zero
    f = []
    for num, den in zip(numerators, denominators):
        q, r = (common * num).div(den)
        assert r.is_zero
        f.append(to_ring(q))
    D = to_ring(common)
    draft = PolynomialLoop(names, shift, R, gens, tuple(f), D, reason, "")
    return PolynomialLoop(names, shift, R, gens, tuple(f), D, reason, loop_hash(draft.canonical()))


def _positive_everywhere(P: sp.Poly) -> tuple[int | None, str]:
    """(+1 or -1, why) when P (or -P) is provably > 0 on R^n: a positive constant term plus
    terms that are all even powers with positive coefficients. None when not shown."""
    for sign in (1, -1):
        terms = (P * sign).terms()
        const = [c for e, c in terms if not any(e)]
        rest = [(e, c) for e, c in terms if any(e)]
        if const and const[0] > 0 and all(c > 0 and all(k % 2 == 0 for k in e) for e, c in rest):
            return sign, (f"multiplied through by the denominator {(P * sign).as_expr()}, which is "
                          "positive everywhere (a positive constant plus even powers with positive "
                          "coefficients)")
    return None, ""
