"""Which certificate: a Lyapunov claim as SOS conditions over a ``PolynomialLoop``.

For V (free polynomial of degree d, a template V0 + sum_k u_k V_k, or a fixed V) and
phi(x) = sum_j sum_k eps_jk x_j^(2k) with eps_jk >= 0 and sum_k eps_jk > 0 for every j (so phi is
positive definite and radially unbounded):

    positivity   V - phi_V = z^T Q z                               V >= phi_V: p.d., rad. unbounded
    GAS strict   -L_f V - phi_dot = z^T Q z                        V' <= -phi_dot  (Lyapunov)
    GAS lasalle  -L_f V = z^T Q z  (+ the invariance argument of ``lasalle``)
    LAS level c  -L_f V - phi_dot + s (V - c) = z^T Q z, s SOS     V' < 0 on {0 < V <= c}

f here is D*F (``loop.multiplier``): D > 0, so every sign statement about L_f V holds for F too.
``exponential`` is the quadratic case: eps x^T x <= V <= beta x^T x and V' <= -eps x^T x.
The same builder serves the search (unknowns as decision variables) and the solver-free check
(values substituted from the certificate), so there is one meaning of each condition.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp

from nlverify.model.system import as_sympy
from nlverify.certify.basis import clique_cover, gram_basis, sparse_bases
from nlverify.certify.loop import PolynomialLoop
from nlverify.certify.poly import frac_to_qq, lie_derivative, monomials_of_degree, poly_terms
from nlverify.certify.program import CONST, SOSProgram
from nlverify.certify.symmetry import loop_group, split_bases

__all__ = ["Region", "Setup", "Layout", "build_program", "template_parts"]


@dataclass(frozen=True)
class Region:
    """A local claim's region: ``ball`` radius, ``box`` bounds, or ``estimate`` (largest level)."""

    ball: Fraction | None = None
    box: tuple[tuple[Fraction, Fraction], ...] | None = None
    estimate: bool = False

    def describe(self) -> dict:
        if self.ball is not None:
            return {"ball": str(self.ball)}
        if self.box is not None:
            return {"box": [[str(a), str(b)] for a, b in self.box]}
        return {"estimate": True}


@dataclass(frozen=True)
class Setup:
    """What the claim asks for, in terms the builder needs (no spec objects)."""

    property: str                 # GAS | LAS | exponential
    method: str                   # quadratic | template | sos
    degree: int = 2
    relaxation: str = "sos"
    template: tuple | None = None  # (V0 terms, ((name, Vk terms), ...)) in error coordinates
    region: Region | None = None
    decrease: str = "strict"      # strict | lasalle | level
    sparsity: str = "none"        # none | correlative (V and the Gram blocks follow cliques)
    symmetry: bool = True         # sign-symmetry reduction (certify.symmetry); never changes soundness


@dataclass
class Layout:
    """Where V and the phi's live among the program's decision variables."""

    v_const: dict = field(default_factory=dict)                  # exponent -> Fraction
    v_vars: list = field(default_factory=list)                   # (exponent, var) for free V
    v_unknowns: list = field(default_factory=list)               # (name, var, {exponent: Fraction})
    phi: dict = field(default_factory=dict)                      # name -> [[var per k] per j]
    multiplier_grams: dict = field(default_factory=dict)         # name -> gram index
    level: Fraction | None = None
    symmetry: object = None                                      # the SignGroup the program used


def template_parts(expr: sp.Expr, unknowns: list[sp.Symbol], loop: PolynomialLoop, states) -> tuple:
    """A template V(X) = V0 + sum_k u_k V_k as exact polynomials in error coordinates e = X - X0."""
    at = {s: s + sp.Rational(v.numerator, v.denominator) for s, v in zip(states, loop.shift)}
    e = sp.expand(as_sympy(expr).xreplace(at))
    parts = []
    rest = e
    for u in unknowns:
        coeff = sp.expand(e.coeff(u))
        parts.append((u.name, _terms(coeff, states)))
        rest = sp.expand(rest - coeff * u)
    return _terms(rest, states), tuple(parts)


def _terms(expr: sp.Expr, states) -> dict:
    P = sp.Poly(expr, *states, domain=sp.QQ)
    return {tuple(k): Fraction(int(v.p), int(v.q)) for k, v in P.as_dict().items()} if not P.is_zero else {}


def _phi(prog: SOSProgram, name: str, n: int, K: int, support, keys=None) -> list[list[int]]:
    """eps_jk >= 0 for x_j^(2k), k = 1..K; the sum over k must be > 0 for each j. Only powers
    the polynomial can contain get a variable: any other eps_jk is forced to 0 by the matching,
    and leaving it in would put a structural zero on the Gram diagonal (no interior point)."""
    out = []
    if keys is not None:  # the re-check: exactly the coefficients the certificate names
        K = max([K] + [int(key.rsplit("[", 1)[1].rstrip("]")) for key in keys if key.startswith(name + "[")])
    for j in range(n):
        ks = []
        for k in range(1, K + 1):
            e = tuple(2 * k if i == j else 0 for i in range(n))
            if (e in support) if keys is None else (f"{name}[{j}][{k}]" in keys):
                ks.append(prog.variable(f"{name}[{j}][{k}]", nonneg=True))
        out.append(ks)
    return out


def _add(poly: dict, exp, var, coeff: Fraction) -> None:
    if coeff == 0:
        return
    slot = poly.setdefault(tuple(exp), {})
    slot[var] = slot.get(var, Fraction(0)) + coeff


def _phi_into(poly: dict, phi: list[list[int]], n: int, sign: int, prog_names: list[str]) -> None:
    for j, ks in enumerate(phi):
        for var in ks:
            k = int(prog_names[var].rsplit("[", 1)[1].rstrip("]"))
            e = [0] * n
            e[j] = 2 * k
            _add(poly, e, var, Fraction(sign))


def build_program(loop: PolynomialLoop, setup: Setup, *, fixed_v: dict | None = None,
                  level: Fraction | None = None, phi_keys=None) -> tuple[SOSProgram, Layout]:
    """The SOS program of a Lyapunov claim. ``fixed_v`` ({exponent: Fraction}) fixes V (local
    claims, and the re-check of a stored certificate); ``level`` is c for LAS; ``phi_keys`` (the
    re-check) names the phi coefficients a certificate uses, instead of choosing them by support."""
    n, R, gens = loop.n, loop.ring, loop.gens
    prog = SOSProgram(n)
    lay = Layout(level=level)
    group = loop_group(loop, setup, fixed_v)  # exact; trivial when nothing is symmetric
    lay.symmetry = group
    # V and its Lie derivative, both affine in the decision variables
    V: dict = {}
    Vdot: dict = {}

    def lie(terms: dict) -> dict:
        p = R.from_dict({k: frac_to_qq(v) for k, v in terms.items()}) if terms else R.zero
        return poly_terms(lie_derivative(p, loop.f, gens))

    if fixed_v is not None:
        lay.v_const = dict(fixed_v)
        for e, c in fixed_v.items():
            _add(V, e, CONST, c)
        for e, c in lie(fixed_v).items():
            _add(Vdot, e, CONST, c)
        dv = max((sum(e) for e in fixed_v), default=2)
    elif setup.method == "template":
        v0, parts = setup.template
        lay.v_const = dict(v0)
        for e, c in v0.items():
            _add(V, e, CONST, c)
        for e, c in lie(v0).items():
            _add(Vdot, e, CONST, c)
        for name, terms in parts:
            var = prog.variable(name)
            lay.v_unknowns.append((name, var, terms))
            for e, c in terms.items():
                _add(V, e, var, c)
            for e, c in lie(terms).items():
                _add(Vdot, e, var, c)
        dv = max((sum(e) for part in [v0] + [t for _, t in parts] for e in part), default=2)
    else:
        d = 2 if setup.method == "quadratic" else setup.degree
        dv = d
        monos = monomials_of_degree(n, 2, d)
        if setup.sparsity == "correlative":
            # V restricted to the cliques of the coupling graph of f (x_i with the variables of f_i)
            sets = []
            for i, fi in enumerate(loop.f):
                vs = {i} | {j for e in fi.monoms() for j, k in enumerate(e) if k}
                sets.append(tuple(sorted(vs)))
            cliques = [set(c) for c in clique_cover(sets, n)]
            monos = [e for e in monos if any({j for j, k in enumerate(e) if k} <= c for c in cliques)]
        monos = [e for e in monos if group.invariant(e)]  # the group average of V is a certificate too
        for e in monos:
            var = prog.variable(f"V{list(e)}")
            lay.v_vars.append((e, var))
            _add(V, e, var, Fraction(1))
            for e2, c in lie({e: Fraction(1)}).items():
                _add(Vdot, e2, var, c)
    dv = max(2, dv + (dv % 2))
    # positivity: V - phi_V = SOS
    phi_v = _phi(prog, "phi_V", n, 1 if setup.property == "exponential" else dv // 2, set(V), phi_keys)
    lay.phi["phi_V"] = phi_v
    pos = {e: dict(c) for e, c in V.items()}
    _phi_into(pos, phi_v, n, -1, prog.var_names)
    def bases(support):
        if setup.sparsity == "correlative":
            return split_bases(group, sparse_bases(support, n), support)
        return split_bases(group, gram_basis(support, n, exclude_constant=True), support)

    prog.sos("positivity", pos, bases(pos.keys()))
    # decrease
    ddot = max((sum(e) for e in Vdot), default=2)
    ddot = max(2, ddot - ddot % 2)
    dec = {e: {k: -v for k, v in c.items()} for e, c in Vdot.items()}
    if setup.decrease != "lasalle":
        phi_d = _phi(prog, "phi_dot", n, 1 if setup.property == "exponential" else ddot // 2, set(Vdot), phi_keys)
        lay.phi["phi_dot"] = phi_d
        _phi_into(dec, phi_d, n, -1, prog.var_names)
    multipliers = []
    if setup.decrease == "level":
        # s (V - c) with s = z_s^T S z_s, s(0) = 0; deg s = deg(V') - deg(V), even, >= 2
        ds = max(2, ddot - dv + (ddot - dv) % 2)
        sbasis = np.array(monomials_of_degree(n, 1, ds // 2), dtype=np.int64).reshape(-1, n)
        g = {e: c for e, c in (fixed_v or {}).items()}
        g[tuple([0] * n)] = g.get(tuple([0] * n), Fraction(0)) - level
        support = set(dec)
        # s's Gram is block diagonal by character (blocks decrease.s#k; search merges them back
        # into one block-diagonal decrease.s for the certificate)
        for k, sb in enumerate(group.split(sbasis)):
            s_gram = prog.gram("decrease.s" + (f"#{k}" if k else ""), sb)
            if not k:
                lay.multiplier_grams["decrease.s"] = s_gram
            multipliers.append((s_gram, g))
            for zs in sb:
                for zs2 in sb:
                    for e in g:
                        support.add(tuple(int(a + b + c) for a, b, c in zip(zs, zs2, e)))
        basis = split_bases(group, gram_basis(support, n, exclude_constant=True), support)
    else:
        basis = bases(dec.keys())
    prog.sos("decrease", dec, basis, multipliers)
    return prog, lay


def positive_sums(lay: Layout) -> list[list[int]]:
    """Index groups whose sum must be > 0 (one per state, per phi)."""
    return [ks for phi in lay.phi.values() for ks in phi]
