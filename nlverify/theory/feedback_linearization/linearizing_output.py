"""The linearizing output S1 (seed Eq. (24)) and its multi-input analogue: annihilators and integrating factors.

Pure sympy, no I/O. A given output is used when its (vector) relative degree sums to n.
Otherwise, for m = 1, S1 must satisfy dS1 . ad_f^i g = 0 for i <= n-2 and dS1 . ad_f^(n-1) g != 0
at x0 (Eq. (24)): the covector w annihilating G_(n-2) is read off the reduced basis and
integrated when it is exact, after an integrating factor (1 / a component non-zero at x0, or
exp(phi(x_k)) of one state) when that makes it closed. The integral must be a coordinate at x0
(finite, dS1(x0) != 0); when it is singular at x0, 1/S is tried. Every integral is checked by
differentiating back. Multi-input: for each controllability index kappa, exact covectors
annihilating G_(kappa-2) (Isidori, proof of Thm. 5.2.3).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from nlverify.theory.feedback_linearization.affine_system import AffineSystem, jacobian_at_x0
from nlverify.theory.feedback_linearization.distributions import Distributions, ReducedBasis, controllability_indices, pivot_cost
from nlverify.exact.decide import exact_rank
from nlverify.theory.feedback_linearization.lie import iterated_lie_derivatives, tidy
from nlverify.theory.feedback_linearization.relative_degree import io_linearization
from nlverify.theory.feedback_linearization.zero_test import ZeroTester, decide_constant

__all__ = ["construct_output", "linearizing_outputs"]


def _annihilator(basis: ReducedBasis, n: int) -> sp.Matrix:
    """The covector w with w . v = 0 for v in span(basis), when the basis has n - 1 fields.

    A field v of the span has v = sum_k v[p_k] N_k, so at the one non-pivot row q,
    v_q = sum_k N_k[q] v[p_k]: w = e_q - sum_k N_k[q] e_(p_k).
    """
    (q,) = [i for i in range(n) if i not in basis.pivots]
    w = sp.zeros(1, n)
    w[q] = 1
    for p, N in zip(basis.pivots, basis.fields):
        w[p] = -N[q]
    return w.applyfunc(tidy)


def _integrate_closed(w: sp.Matrix, x: Sequence[sp.Symbol], tester: ZeroTester) -> sp.Expr | None:
    """S with dS = w, when w is closed and sympy integrates it; checked by differentiating back."""
    n = len(x)
    for i in range(n):
        for j in range(i + 1, n):
            zero, _ = tester.identically_zero(sp.diff(w[i], x[j]) - sp.diff(w[j], x[i]))
            if zero is not True:
                return None
    S = sp.Integer(0)
    for i in range(n):
        rest = tidy(w[i] - sp.diff(S, x[i]))
        if rest == 0:
            continue
        if any(rest.has(x[k]) for k in range(i)):
            zero = all(tester.identically_zero(sp.diff(rest, x[k]))[0] is True for k in range(i))
            if not zero:
                return None
            rest = rest.xreplace({x[k]: 0 for k in range(i)})
        try:
            term = sp.integrate(rest, x[i])
        except Exception:
            return None
        if term.has(sp.Integral):
            return None
        S = S + term
    if all(tester.identically_zero(sp.diff(S, xi) - wi)[0] is True for xi, wi in zip(x, w)):
        return S
    return None


def _one_variable_factor(w: sp.Matrix, x: Sequence[sp.Symbol], tester: ZeroTester) -> list[sp.Expr]:
    """Integrating factors lambda = exp(phi(x_k)) that could make lambda*w closed.

    lambda*w closed needs, for the pair (i, k): d_k w_i - d_i w_k + w_i phi'(x_k) = 0, so
    phi' = (d_i w_k - d_k w_i) / w_i must depend on x_k alone; the caller checks closedness.
    """
    out = []
    for k, xk in enumerate(x):
        for i, wi in enumerate(w):
            if i == k or wi == 0:
                continue
            dphi = tidy((sp.diff(w[k], x[i]) - sp.diff(wi, xk)) / wi)
            if dphi == 0 or dphi.free_symbols & (set(x) - {xk}):
                continue
            try:
                phi = sp.integrate(dphi, xk)
            except Exception:
                continue
            if not phi.has(sp.Integral):
                out.append(sp.exp(phi))
            break
    return out


def _integrate_with_factor(w: sp.Matrix, x: Sequence[sp.Symbol], system: AffineSystem,
                           tester: ZeroTester) -> tuple[sp.Expr | None, str]:
    """S with dS = lambda w for a lambda tried in order: 1; 1 / w_i for a component non-zero at x0
    (cheapest first); exp(phi(x_k)) for phi of one state. S(x0) = 0; checked by differentiating."""
    n = len(x)
    order = sorted((i for i in range(n) if w[i] != 0 and tester.zero_at_x0(w[i]) is False),
                   key=lambda i: (pivot_cost(w[i]), i))
    candidates = [(sp.Integer(1) / w[i], "exact" if w[i].is_number else
                   f"closed after multiplying by the integrating factor 1/({w[i]})") for i in order]
    for factor in _one_variable_factor(w, x, tester):
        candidates.append((factor, f"closed after multiplying by the integrating factor {factor}"))
    for factor, how in candidates:
        S = _integrate_closed((w * factor).applyfunc(tidy), x, tester)
        if S is None:
            continue
        for candidate, extra in ((S, ""), (1 / S, "; S1 = 1/S for the integral S, singular at x0")):
            candidate = tidy(candidate)
            at0 = system.at_x0(candidate)
            if decide_constant(at0) is None and not at0.is_number:
                continue
            if at0.has(sp.zoo, sp.nan, sp.oo, -sp.oo) or decide_constant(at0) is None:
                continue
            candidate = tidy(candidate - at0)
            gradient = jacobian_at_x0(system, [candidate])
            if any(decide_constant(e) is False for e in gradient):  # dS1(x0) != 0: a true coordinate
                return candidate, how + extra
    return None, ""


def construct_output(system: AffineSystem, basis: ReducedBasis, tester: ZeroTester) -> tuple[sp.Expr | None, str]:
    """Solve Eq. (24) for S1: integrate the annihilator of G_(n-2), with an integrating factor."""
    n = system.n
    w = _annihilator(basis, n)
    S, how = _integrate_with_factor(w, system.states, system, tester)
    if S is not None:
        return S, f"S1 integrates the covector annihilating G_{n - 2} ({how})"
    return None, (f"the covector annihilating G_{n - 2} is {list(w)}; it is not exact and no integrating "
                  "factor (1 / a component, or exp of a function of one state) was found, so S1 was "
                  "not constructed")


def linearizing_outputs(system: AffineSystem, outputs, dist: Distributions, tester: ZeroTester):
    """The spec's outputs when their relative degrees sum to n; else S1 constructed (m = 1)."""
    n, m = system.n, system.m
    notes = []
    if outputs is not None and 0 < len(outputs) <= m:
        io = io_linearization(system, outputs, tester, want_law=False)
        if io.holds and sum(io.vector) == n:
            shifted = [tidy(h - system.at_x0(h)) for h in outputs]
            extra = "" if all(s == h for s, h in zip(shifted, outputs)) else " (shifted so that S(x0) = 0)"
            return shifted, (f"the plant's output{'s' if m > 1 else ''} "
                             f"{'has relative degree' if m == 1 else 'have vector relative degree'} "
                             f"{io.vector[0] if m == 1 else io.vector}, summing to n = {n}{extra}"), list(io.vector)
        notes.append(f"the plant's outputs are not linearizing outputs (relative degree {io.vector}, "
                     f"{io.note})")
    if m == 1:
        basis = dist.bases[n - 2] if n >= 2 else ReducedBasis()
        if n == 1:
            return [tidy(system.states[0] - system.at_x0(system.states[0]))], "n = 1: S1 = x - x0", [1]
        S1, why = construct_output(system, basis, tester)
        notes.append(why)
        if S1 is None:
            return None, "; ".join(notes), None
        return [S1], "; ".join(notes), [n]
    S, why = _construct_mimo(system, dist, tester)
    notes.append(why)
    if S is None:
        return None, "; ".join(notes), None
    return S[0], "; ".join(notes), S[1]


def _construct_mimo(system: AffineSystem, dist: Distributions, tester: ZeroTester):
    """Multi-input outputs from exact covectors annihilating G_(k-2) (Isidori, proof of Thm 5.2.3).

    For each controllability index kappa, the functions with differentials annihilating
    G_(kappa-2) and independent of the ones already found give outputs of relative degree kappa.
    Only exact covectors read off a reduced basis with one missing row are integrated here.
    """
    n = system.n
    ranks = [l.rank_at_x0 for l in dist.levels]
    # an index 0 is an input that adds nothing (G has rank < m): it gets no output, and the law
    # uses a right inverse of the (then wide) decoupling matrix
    indices = sorted((kk for kk in controllability_indices(ranks, system.m) if kk > 0), reverse=True)
    outputs: list[sp.Expr] = []
    degrees: list[int] = []
    x = system.states
    for kappa in sorted(set(indices), reverse=True):
        count = indices.count(kappa)
        basis = dist.bases[kappa - 2] if kappa >= 2 else ReducedBasis()
        missing = [i for i in range(n) if i not in basis.pivots]
        covectors = []
        for q in missing:
            w = sp.zeros(1, n)
            w[q] = 1
            for p, N in zip(basis.pivots, basis.fields):
                w[p] = -N[q]
            covectors.append(w.applyfunc(tidy))
        found = []
        for w in covectors:
            S, _ = _integrate_with_factor(w, x, system, tester)
            if S is None:
                continue
            candidate = outputs + found + [S]
            chains = []
            for h, r in zip(candidate, degrees + [kappa] * (len(found) + 1)):
                chains.extend(iterated_lie_derivatives(h, system.f, x, r - 1))
            if exact_rank(jacobian_at_x0(system, chains)) == len(chains):
                found.append(S)
            if len(found) == count:
                break
        if len(found) < count:
            return None, (f"could not construct {count} output(s) of relative degree {kappa} from exact "
                          f"covectors annihilating G_{kappa - 2}")
        outputs.extend(found)
        degrees.extend([kappa] * count)
    return (outputs, degrees), "linearizing outputs integrated from exact covectors annihilating G_(kappa-2)"
