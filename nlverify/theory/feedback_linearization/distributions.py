"""The distributions G_i = span{ad_f^k g_j : k <= i} as reduced bases: ranks, constant rank, involutivity.

Pure sympy, no I/O. Theorem 1's conditions (seed, after Eq. (23); ERRATA item 4) and their
multi-input form (Isidori, *Nonlinear Control Systems*, Thm. 5.2.3): (a) each G_i has constant
dimension near x0, (b) dim G_(n-1)(x0) = n, (c) G_i involutive for i <= n-2 (m = 1: G_(n-2) only).

Every G_i is kept as a *reduced basis*: fields N_k with N_k[p_l] = delta_kl on pivot rows p_l
chosen where the entry is exactly non-zero at x0. A generator is reduced against it; what remains
is identically zero (it lies in G_i near x0), or has an entry non-zero at x0 (a new pivot), or
vanishes at x0 but not identically (the rank jumps at x0). Generators of exact rank n at x0 need
no reduction (full rank is an open condition). The bracket of two basis fields lies in G_i iff
its remainder vanishes identically, so involutivity needs no minors. The rank at x0 is
cross-checked by ``exact_rank`` of the generators at x0. No symbolic determinant is formed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.theory.feedback_linearization.affine_system import AffineSystem, exact_constant
from nlverify.exact.decide import exact_rank
from nlverify.theory.feedback_linearization.lie import is_constant_field, lie_bracket, tidy
from nlverify.theory.feedback_linearization.zero_test import ZeroTester, NoSeries, TruncatedSeries, format_point

__all__ = ["Level", "Distributions", "ReducedBasis", "ExpressionSwell", "distributions", "controllability_indices",
           "pivot_cost", "MAX_NODES"]

# Work bound of the symbolic elimination: no expression with more tree nodes than this is put
# through ``tidy`` (expand/cancel). On the adversarial plant tests/adversarial/hang_fl_transcendental
# a cancel of 3151 nodes took 4 s and returned 21694, the next one 10 s and more: without a bound
# the reduction ran for minutes. The shipped specs stay far below it (largest expression
# checked: 42 nodes, computed-torque-two-link; docs/notes-flhang.md). Past the bound the level
# is undecided, never passed; its rank at x0 is still exact (``ad_values_at_x0``).
MAX_NODES = 1500


class ExpressionSwell(Exception):
    """An intermediate expression of the elimination exceeded ``MAX_NODES`` tree nodes."""

    def __init__(self, nodes: int) -> None:
        super().__init__(f"an expression of more than {nodes} nodes")
        self.nodes = nodes


def node_count(e: sp.Basic, limit: int) -> int:
    """Tree nodes of ``e``, counting stops just past ``limit`` (so the check itself stays cheap)."""
    count, stack = 0, [e]
    while stack:
        a = stack.pop()
        count += 1
        if count > limit:
            return count
        stack.extend(a.args)
    return count


def bounded_tidy(e: sp.Expr, limit: int | None = None) -> sp.Expr:
    """``tidy`` with the work bound: raise ``ExpressionSwell`` on inputs or results beyond it."""
    limit = MAX_NODES if limit is None else limit
    if node_count(e, limit) > limit:
        raise ExpressionSwell(limit)
    out = tidy(e)
    if node_count(out, limit) > limit:
        raise ExpressionSwell(limit)
    return out


@dataclass
class ReducedBasis:
    """A reduced basis under construction: fields[k][pivots[l]] == (k == l)."""

    pivots: list[int] = field(default_factory=list)
    fields: list[sp.Matrix] = field(default_factory=list)
    generators: list[tuple[str, sp.ImmutableMatrix]] = field(default_factory=list)

    def copy(self) -> "ReducedBasis":
        # fields are replaced, never mutated in place, so the snapshot may share them
        return ReducedBasis(list(self.pivots), list(self.fields), list(self.generators))

    def reduce(self, v: sp.MatrixBase) -> sp.Matrix:
        """v minus its components along the basis; raises ``ExpressionSwell`` past ``MAX_NODES``."""
        r = sp.Matrix(v)
        for p, N in zip(self.pivots, self.fields):
            c = r[p]
            if c != 0:
                r = r - c * N
        return r.applyfunc(bounded_tidy)


def pivot_cost(e: sp.Expr) -> tuple[int, int]:
    return (0 if e.is_number else 1, sp.count_ops(e))


@dataclass(frozen=True)
class Level:
    """What is known about G_i: rank at x0, constant rank near x0, involutivity."""

    index: int
    generators: tuple[str, ...]
    rank_at_x0: int | None
    constant_rank: bool | None
    involutive: bool | None  # None: undecided or not examined (see ``involutive_note``)
    rank_note: str = ""
    involutive_note: str = ""
    rank_at_point: int | None = None  # exact rank at a rational point near x0: a lower bound
    point: str = ""                   # on the generic rank (None: not computed)


def _extend(basis: ReducedBasis, label: str, v: sp.ImmutableMatrix, tester: ZeroTester) -> tuple[str, str]:
    """Add generator v: 'pivot', 'dependent', 'jump' (rank not constant at x0), or 'undecided'."""
    try:
        return _extend_bounded(basis, label, v, tester)
    except ExpressionSwell as swell:
        # ``basis`` is unchanged: the pivot update below builds every new field before storing any
        return "swell", f"expressions grew beyond {swell.nodes} nodes while reducing {label}"


def _extend_bounded(basis: ReducedBasis, label: str, v: sp.ImmutableMatrix, tester: ZeroTester) -> tuple[str, str]:
    r = basis.reduce(v)
    candidates = []
    undecided_at_x0 = False
    for i, e in enumerate(r):
        if e == 0:
            continue
        zero = tester.zero_at_x0(e)
        if zero is False:
            candidates.append(i)
        elif zero is None:
            undecided_at_x0 = True
    if candidates:
        p = min(candidates, key=lambda i: (pivot_cost(r[i]), i))
        r = (r / r[p]).applyfunc(bounded_tidy)
        updated = [(N - N[p] * r).applyfunc(bounded_tidy) if N[p] != 0 else N for N in basis.fields]
        basis.fields[:] = updated
        basis.pivots.append(p)
        basis.fields.append(r)
        basis.generators.append((label, v))
        return "pivot", f"{label} is independent of the earlier fields at x0"
    if all(e == 0 for e in r):
        return "dependent", f"{label} lies in the span of the earlier fields"
    decided_zero = True
    for e in r:
        if e == 0:
            continue
        zero, why = tester.identically_zero(e)
        if zero is False:
            return "jump", (f"{label} is dependent on the earlier fields at x0 but not near x0 (a "
                            f"component of its remainder: {why}): the rank is not constant near x0")
        if zero is None:
            decided_zero = False
    if decided_zero and not undecided_at_x0:
        return "dependent", f"{label} lies in the span of the earlier fields (identity proven)"
    return "undecided", f"cannot decide whether {label} lies in the span of the earlier fields near x0"


@dataclass(frozen=True)
class Distributions:
    """The levels G_0..G_(n-1) with the reduced basis of each (S1 of Eq. (24) is read off them)."""

    levels: tuple[Level, ...]
    bases: tuple[ReducedBasis, ...]
    drift: sp.ImmutableMatrix
    full_rank_level: int | None  # the first i with rank G_i(x0) = n
    note: str = ""


def _label(k: int, j: int, m: int) -> str:
    g = "g" if m == 1 else f"g{j + 1}"
    return g if k == 0 else f"ad_f^{k} {g}"


def distributions(system: AffineSystem, drift: sp.MatrixBase, tester: ZeroTester,
                  involutive_levels: Sequence[int]) -> Distributions:
    """G_0, ..., G_(n-1) for the drift ``drift`` (f, or f + G u0), with ranks and involutivity.

    The generators ad_f^k g_j are iterated Lie brackets (Eq. (23)); a level's involutivity is
    examined only when it is in ``involutive_levels`` (Theorem 1, condition 2: G_(n-2) for m = 1).
    """
    n, m = system.n, system.m
    x = system.states
    drift_n = sp.ImmutableMatrix(system.numeric(sp.Matrix(drift)))
    G_n = sp.Matrix(system.numeric(system.G))
    ads: list[list[sp.ImmutableMatrix]] = [[sp.ImmutableMatrix(G_n[:, j]).applyfunc(tidy)] for j in range(m)]
    basis = ReducedBasis()
    levels: list[Level] = []
    bases: list[ReducedBasis] = []
    broken: str | None = None  # the first constant-rank failure ("jump"), undecided step or swell
    jets: list[list[sp.Matrix]] | None = None  # ad_f^k g_j (x0) from Taylor polynomials, after a swell
    full = None
    for i in range(n):
        notes = []
        for j in range(m):
            if i > 0 and full is None and broken != "swell":
                if sum(node_count(e, MAX_NODES) for e in ads[j][-1]) > MAX_NODES:
                    # its bracket would cost minutes (80 s for 3742 nodes on the adversarial plant)
                    broken = "swell"
                    notes.append(f"expressions grew beyond {MAX_NODES} nodes: {_label(i - 1, j, m)} is too "
                                 f"large to form {_label(i, j, m)} symbolically")
                    continue
                ads[j].append(lie_bracket(drift_n, ads[j][-1], x))
        if full is None and not broken and i > 0 and _rank_at_x0(tester, ads, i, m) == n:
            # Rank n at x0 is rank n near x0 (full rank is an open condition): G_i = R^n there, and
            # no reduced basis is needed for it (the costly symbolic elimination is skipped).
            full = i
            levels.append(Level(i, tuple(_label(k, j, m) for k in range(i + 1) for j in range(m)), n, True,
                                None, "rank n at x0 (exact), hence near x0"))
            bases.append(basis.copy())
            continue
        for j in range(m):
            if full is not None or broken:
                continue
            outcome, why = _extend(basis, _label(i, j, m), ads[j][i], tester)
            if outcome in ("jump", "undecided", "swell"):
                broken = outcome
                if outcome == "swell":
                    why += f" against the reduced basis of G_{i - 1}" if j == 0 else f" against G_{i} so far"
                notes.append(why)
        gens = tuple(_label(k, j, m) for k in range(i + 1) for j in range(m))
        if broken:
            # The reduced basis stops at the first failure; the rank at x0 is still exact: the
            # generators evaluated at x0 (parameters substituted) and fraction-free elimination.
            if broken == "swell" and any(len(ads[j]) <= i for j in range(m)) and jets is None:
                jets = ad_values_at_x0(system, drift_n, n - 1) or []
            cols = [sp.Matrix(tester.system.at_x0(ads[j][k])) if k < len(ads[j]) else
                    (jets[j][k] if jets else None) for k in range(i + 1) for j in range(m)]
            rank0 = (exact_rank(sp.Matrix.hstack(*cols).applyfunc(exact_constant))
                     if all(c is not None for c in cols) else None)
            if broken == "swell" and notes:
                notes[-1] += ("; constant rank near x0 is undecided, " +
                              (f"the rank at x0 is still decided exactly: rank G_{i}(x0) = {rank0}" if rank0 is not None
                               else "and so is the rank at x0 (a function of f or g has no series rule)"))
            idle = ((("rank at x0 exact (generators at x0 from the Taylor polynomials of f and g); " if rank0 is not None
                      else "rank at x0 undecided (a function of f or g has no series rule); ") +
                     "constant rank not examined: the symbolic elimination stopped at a lower level (expression growth)")
                    if broken == "swell" else "not examined: a lower distribution already fails constant rank")
            levels.append(Level(i, gens, rank0, False if broken == "jump" else None, None,
                                "; ".join(notes) or idle))
        else:
            if len(basis.pivots) == n and full is None:
                full = i
            if full is not None and full < i:
                levels.append(Level(i, gens, n, True, None, f"contains G_{full} = R^n near x0"))
            else:
                levels.append(Level(i, gens, len(basis.pivots), True, None,
                                    "every generator is a pivot at x0 or proven to lie in the span"))
        bases.append(basis.copy())
    # involutivity
    cache: dict[tuple[str, str], sp.ImmutableMatrix] = {}
    out = []
    for level, b in zip(levels, bases):
        if level.index not in involutive_levels:
            out.append(level)
            continue
        if level.constant_rank is not True:
            out.append(_replace(level, involutive=None, involutive_note="not examined: rank not constant"))
            continue
        if level.rank_at_x0 == n:
            out.append(_replace(level, involutive=True, involutive_note="G_i is all of R^n"))
            continue
        out.append(_involutive(level, b, x, tester, cache))
    out = _cross_check(out, ads, tester, m, formed=None if broken != "swell" else min(len(a) for a in ads) - 1)
    return Distributions(tuple(out), tuple(bases), sp.ImmutableMatrix(drift), full)


def ad_values_at_x0(system: AffineSystem, drift: sp.MatrixBase, k_max: int) -> list[list[sp.Matrix]] | None:
    """ad_f^k g_j (x0) for k <= k_max, exactly, from Taylor polynomials at x0 (no symbolic brackets).

    ad_f^k g (x0) depends only on the Taylor polynomials of f and g at x0 of total degree k
    (each bracket takes one derivative), so f and g are replaced by their exact Taylor
    polynomials of degree k_max in y = x - x0 (``TruncatedSeries`` along x0 + t*y, t = 1) and
    the brackets are taken on polynomials truncated to the degree still needed. Exact and cheap
    where the symbolic brackets swell; None when a function has no series rule.
    """
    x = list(system.states)
    y = [sp.Dummy(f"y{i}") for i in range(len(x))]
    line = {xi: (system.numeric(c), yi) for xi, c, yi in zip(x, system.x0, y)}
    series = TruncatedSeries(line, k_max)

    def jet(e: sp.Expr) -> sp.Expr:
        return sp.expand(sp.Add(*series.of(system.numeric(as_sympy(e)))))

    def truncate(e: sp.Expr, degree: int) -> sp.Expr:
        e = sp.expand(e)
        if e == 0:
            return e
        poly = sp.Poly(e, *y)
        return sp.Add(*[c * sp.Mul(*[v ** p for v, p in zip(y, mono)])
                        for mono, c in poly.terms() if sum(mono) <= degree])

    try:
        f = [jet(e) for e in drift]
        G = sp.Matrix(system.G)
        fields = [[jet(e) for e in G[:, j]] for j in range(G.cols)]
    except NoSeries:
        return None
    at0 = {v: 0 for v in y}
    out = []
    for v in fields:
        values = [sp.Matrix([e.xreplace(at0) for e in v])]
        for k in range(1, k_max + 1):
            d = k_max - k
            v = [truncate(sum((sp.diff(vi, yj) * fj for yj, fj in zip(y, f)), sp.Integer(0))
                          - sum((sp.diff(fi, yj) * vj for yj, vj in zip(y, v)), sp.Integer(0)), d)
                 for vi, fi in zip(v, f)]
            values.append(sp.Matrix([e.xreplace(at0) for e in v]))
        out.append(values)
    return out


def _rank_at_x0(tester: ZeroTester, ads, i: int, m: int) -> int | None:
    """Exact rank at x0 of the generators of G_i (parameters substituted)."""
    system = tester.system
    cols = [sp.Matrix(system.at_x0(ads[j][k])).applyfunc(exact_constant) for k in range(i + 1) for j in range(m)]
    return exact_rank(sp.Matrix.hstack(*cols))


def _cross_check(levels: list[Level], ads, tester: ZeroTester, m: int, formed: int | None = None) -> list[Level]:
    """Exact ranks of the generators at x0 (``exact_rank``) and at a rational point near x0.

    The x0 rank must agree with the pivot count; a disagreement would be an engine bug, and the
    level is then marked undecided rather than trusted. The rank at the point is reported as a
    lower bound on the generic rank. Levels past full rank reuse the generators computed.
    """
    point = tester.points[0]
    system = tester.system
    values: dict[tuple[int, int], tuple[sp.Matrix, sp.Matrix]] = {}
    ranks: dict[int, tuple[int | None, int | None]] = {}
    out = []
    for level in levels:
        if formed is not None and level.index > formed:
            # after a swell these generators were not formed symbolically: their rank at x0 came
            # from Taylor polynomials (exact) and there is no field to evaluate at the point
            out.append(level)
            continue
        k_max = min(level.index, len(ads[0]) - 1)  # past full rank no new generators were formed
        if k_max not in ranks:
            cols0, colsp = [], []
            for k in range(k_max + 1):
                for j in range(m):
                    if (k, j) not in values:
                        v = system.numeric(ads[j][k])
                        values[k, j] = (sp.Matrix(system.at_x0(v)).applyfunc(exact_constant), sp.Matrix(v.xreplace(point)))
                    cols0.append(values[k, j][0])
                    colsp.append(values[k, j][1])
            at_p = sp.Matrix.hstack(*colsp)
            ranks[k_max] = (exact_rank(sp.Matrix.hstack(*cols0)),
                            exact_rank(at_p) if all(e.is_Rational for e in at_p) else None)
        rank0, rank_p = ranks[k_max]
        level = _replace(level, rank_at_point=rank_p, point=format_point(point))
        if level.rank_at_x0 is not None and rank0 is not None and rank0 != level.rank_at_x0:
            level = _replace(level, rank_at_x0=None, constant_rank=None, rank_note=(
                f"internal inconsistency: {level.rank_at_x0} pivots but exact rank {rank0} at x0; "
                "please report this plant"))
        out.append(level)
    return out


def _replace(level: Level, **changes) -> Level:
    return replace(level, **changes)


def _involutive(level: Level, basis: ReducedBasis, x, tester: ZeroTester, cache) -> Level:
    """Frobenius test on a reduced basis (Theorem 1, condition 2): every bracket reduces to zero."""
    gens = basis.generators
    if all(is_constant_field(v, x) for _, v in gens):
        return _replace(level, involutive=True, involutive_note="spanned by constant fields (brackets vanish)")
    undecided = []
    for a in range(len(gens)):
        for b in range(a + 1, len(gens)):
            (la, va), (lb, vb) = gens[a], gens[b]
            key = (la, lb)
            if key not in cache:
                cache[key] = lie_bracket(va, vb, x)
            bracket = cache[key]
            if all(e == 0 for e in bracket):
                continue
            try:
                residual = basis.reduce(bracket)
            except ExpressionSwell as swell:
                return _replace(level, involutive=None, involutive_note=(
                    f"expressions grew beyond {swell.nodes} nodes while reducing [{la}, {lb}] against "
                    f"G_{level.index}: involutivity undecided"))
            for e in residual:
                if e == 0:
                    continue
                zero, why = tester.identically_zero(e)
                if zero is False:
                    return _replace(level, involutive=False, involutive_note=(
                        f"[{la}, {lb}] is not in G_{level.index}: a component of its remainder after "
                        f"reduction against G_{level.index}: {why}"))
                if zero is None:
                    undecided.append(f"[{la}, {lb}]")
                    break
    if undecided:
        return _replace(level, involutive=None, involutive_note=(
            f"cannot prove or refute that {', '.join(undecided[:3])} lie in G_{level.index}"))
    return _replace(level, involutive=True, involutive_note=(
        f"every bracket of the {len(gens)} basis fields is proven to lie in G_{level.index}"))


def controllability_indices(ranks: Sequence[int], m: int) -> tuple[int, ...]:
    """kappa_j = #{i : rank G_i - rank G_(i-1) >= j} (Brunovsky indices, from the rank jumps)."""
    jumps = [ranks[0]] + [ranks[i] - ranks[i - 1] for i in range(1, len(ranks))]
    return tuple(sum(1 for d in jumps if d >= j) for j in range(1, m + 1))
