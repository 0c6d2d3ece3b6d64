"""The work bound of the symbolic elimination (theory/feedback_linearization/distributions.py) and the Taylor-polynomial
values ad_f^k g (x0) used after it trips."""

from __future__ import annotations

from pathlib import Path

import sympy as sp

import nlverify.theory.feedback_linearization.distributions as dist
from nlverify.pipeline import verify_spec
from nlverify.pipeline import load_spec
from nlverify.theory.feedback_linearization.affine_system import AffineSystem
from nlverify.theory.feedback_linearization.lie import lie_bracket

ROOT = Path(__file__).parent.parent
x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)


def test_ad_values_at_x0_by_hand() -> None:
    # f = (x2, sin x1), g = (0, 1): ad_f g = -Df g = (-1, 0); ad_f^2 g = [f, (-1, 0)] = -Df (-1, 0)
    # = (0, cos x1) -> (0, 1) at 0 (derived by hand).
    system = AffineSystem((x1, x2), sp.ImmutableMatrix([x2, sp.sin(x1)]), sp.ImmutableMatrix([[0], [1]]), (0, 0))
    values = dist.ad_values_at_x0(system, system.f, 2)
    assert [list(v) for v in values[0]] == [[0, 1], [-1, 0], [0, 1]]


def test_ad_values_at_x0_agree_with_symbolic_brackets() -> None:
    f = sp.Matrix([x2 + sp.sin(x3) * sp.exp(x1 * x2), x3 * sp.cos(x1) + sp.tanh(x2), sp.atan(x1 * x3) + x2 ** 2])
    G = sp.ImmutableMatrix([[x1 ** 2], [sp.exp(x2)], [1 + x3 ** 2]])
    system = AffineSystem((x1, x2, x3), sp.ImmutableMatrix(f), G, (sp.Rational(1, 3), 0, 0))
    x0 = {x1: sp.Rational(1, 3), x2: 0, x3: 0}
    values = dist.ad_values_at_x0(system, f, 2)
    v = sp.Matrix(G)
    for k in range(3):
        if k:
            v = lie_bracket(f, v, (x1, x2, x3))
        assert sp.simplify(v.xreplace(x0) - values[0][k]) == sp.zeros(3, 1), k


SPEC = """
[design]
name = "work-bound"
[plant]
kind = "control_affine"
states = ["x1", "x2", "x3"]
inputs = ["u"]
f = ["sin(x2)", "x3 + x1*x3", "0"]
g = [["0"], ["0"], ["1"]]
[[claims]]
id = "fl"
kind = "feedback_linearizable"
"""


def test_swell_is_never_a_pass(monkeypatch, tmp_path) -> None:
    # y = x1 has relative degree 3 (its third derivative has gain cos(x2) (1 + x1), 1 at 0):
    # linearizable, and the claim passes. With a bound of 1 node the reduction of
    # ad_f g = -(0, 1 + x1, 0) trips it: the claim must then be inconclusive, with the reason
    # and the exact rank at x0.
    spec = tmp_path / "work-bound.toml"
    spec.write_text(SPEC)
    (claim,) = verify_spec(load_spec(spec)).claims
    assert claim.status.label == "pass", claim.summary
    monkeypatch.setattr(dist, "MAX_NODES", 1)
    (claim,) = verify_spec(load_spec(spec)).claims
    assert claim.status.label == "inconclusive", claim.summary
    text = f"{claim.summary} {claim.evidence}"
    assert "grew beyond 1 nodes" in text and "rank G_1(x0) = 2" in text, text
