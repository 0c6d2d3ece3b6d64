"""The generic interval prover (nlverify/interval/prover.py) against hand-known regions of decrease."""

from __future__ import annotations

import sympy as sp
from flint import arb

from nlverify.budget import Budget
from nlverify.interval.prover import LowerBound, SublevelProver


def test_scalar_region_of_decrease_is_found_and_never_exceeded():
    # x' = -x + x^3, V = x^2: -V' = 2x^2 (1 - x^2) > 0 exactly for 0 < |x| < 1, and = 0 at |x| = 1,
    # so {V <= c} minus 0 is a region of decrease iff c < 1
    x = sp.Symbol("x", real=True)
    f = -2 * x * (-x + x**3)
    prover = SublevelProver((x,), sp.Matrix([[1]]), x**2, f, Budget(4000, 10_000_000))
    assert prover.prove(sp.Rational(9, 10)).holds
    for c in (1, sp.Rational(5, 4), 4):
        assert not prover.prove(sp.Integer(c)).holds


def test_coupled_loop_with_a_second_equilibrium_on_the_boundary():
    # x' = -x + y^2, y' = -y with V = x^2 + y^2: at (x, y) = (t, t) -V'/2 = x^2 + y^2 - x y^2 = 2t^2 - t^3,
    # negative for t > 2 (V = 8); a small level is proven, a level beyond 8 never
    x, y = sp.symbols("x y", real=True)
    F = sp.Matrix([-x + y**2, -y])
    e = sp.Matrix([x, y])
    f = -2 * (e.T * F)[0]
    prover = SublevelProver((x, y), sp.eye(2), x**2 + y**2, f, Budget(20000, 50_000_000))
    assert prover.prove(sp.Rational(1, 2)).holds
    assert not prover.prove(sp.Integer(9)).holds


def test_budget_stops_the_cover_and_says_so():
    x = sp.Symbol("x", real=True)
    f = -2 * x * (-x + x**3)
    prover = SublevelProver((x,), sp.Matrix([[1]]), x**2, f, Budget(16, 10_000_000))
    out = prover.prove(sp.Rational(99, 100))
    assert not out.holds and "max_boxes" in out.detail
    assert prover.exhausted


def test_lower_bound_is_below_the_true_minimum():
    # f = (x - 1/2)^2 on [0, 1] has minimum 0 at 1/2: "f > -1/100" must hold, "f > 1/100" may not
    x = sp.Symbol("x", real=True)
    bound = LowerBound((x - sp.Rational(1, 2)) ** 2, (x,), second_order=True)
    assert bound.exceeds(((0.0, 1.0),), arb(-1) / 100)
    assert not bound.exceeds(((0.0, 1.0),), arb(1) / 100)
    assert bound.exceeds(((0.75, 1.0),), arb(1) / 100)  # (1/4)^2 = 1/16 > 1/100 on the whole box
