"""Soundness holes found in the skeleton, pinned: exact decisions that must not guess, verdicts
that must be booleans, and renderers that must emit valid JSON and XML whatever the evidence."""

import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sympy as sp

from nlverify.spec.loader import Claim
from nlverify.claims.registry import Finding
from nlverify.pipeline import status_of
from nlverify.report.json_report import render_json
from nlverify.report.junit import render_junit
from nlverify.results import ClaimResult, DesignResult, Report, Status
from nlverify.report.terminal import render_table
from nlverify.exact.decide import decide_positive, decide_zero, exact_rank, hurwitz_coefficients

# -- exact decisions --------------------------------------------------------------------------------
NESTED_ZERO = sp.sqrt(2) + sp.sqrt(3) - sp.sqrt(5 + 2 * sp.sqrt(6))  # = 0, not syntactically


def test_decide_zero_proves_or_abstains():
    assert decide_zero(NESTED_ZERO) in (True, None)  # never False: it is zero
    assert decide_zero(sp.exp(-200)) is False  # tiny but certainly non-zero
    assert decide_zero(sp.pi - sp.Rational(355, 113)) is False
    assert decide_zero(sp.sin(10**30)) is False


def test_decide_positive_never_guesses_on_a_hidden_zero():
    assert decide_positive(NESTED_ZERO) in (False, None)
    assert decide_positive(sp.pi - sp.Rational(355, 113)) is False  # pi < 355/113
    assert decide_positive(sp.Rational(355, 113) - sp.pi) is True
    assert decide_positive(-sp.exp(-200)) is False


def test_rank_with_a_hidden_zero_is_not_overcounted():
    m = sp.Matrix([[1, 1], [1, 1 + NESTED_ZERO]])  # rank 1 in truth
    assert exact_rank(m) in (1, None)


def test_hurwitz_coefficients_hand_cases():
    assert hurwitz_coefficients([1, 3, 2])[0] is True          # (s+1)(s+2)
    assert hurwitz_coefficients([1, 0, 1])[0] is False         # +-i
    assert hurwitz_coefficients([-1, -3, -2])[0] is True       # sign of the lead does not matter
    assert hurwitz_coefficients([1, 6, 11, 6])[0] is True      # (s+1)(s+2)(s+3)
    assert hurwitz_coefficients([1, 1, 1, 1])[0] is False      # (s+1)(s^2+1)
    assert hurwitz_coefficients([1, 2, 3, 4, 5])[0] is False   # Delta_3 = 2*3*4 - 4^2 - 2^2*5 < 0
    assert hurwitz_coefficients([0, 1, 1])[0] is True          # leading zeros are dropped


# -- verdicts ---------------------------------------------------------------------------------------
CLAIM = Claim(id="c", kind="k", expect=True, options={}, key="claims[0]", line=3)


@pytest.mark.parametrize("holds, status", [
    (True, Status.PASS), (False, Status.FAIL), (None, Status.INCONCLUSIVE),
    (np.True_, Status.PASS), (np.False_, Status.FAIL), (sp.true, Status.PASS), (sp.false, Status.FAIL),
])
def test_status_of_accepts_booleans_only(holds, status):
    assert status_of(CLAIM, Finding(holds, "s"), bool)[0] is status


@pytest.mark.parametrize("holds", ["yes", 1, 0.0, sp.Symbol("x") > 0, [True]])
def test_status_of_refuses_non_booleans(holds):
    with pytest.raises(TypeError):
        status_of(CLAIM, Finding(holds, "s"), bool)


def test_negative_claims():
    negative = Claim(id="c", kind="k", expect=False, options={}, key="claims[0]", line=3)
    assert status_of(negative, Finding(False, "s"), bool)[0] is Status.PASS
    assert status_of(negative, Finding(True, "s"), bool)[0] is Status.FAIL
    assert status_of(negative, Finding(None, "s"), bool)[0] is Status.INCONCLUSIVE


# -- renderers --------------------------------------------------------------------------------------
def _report(evidence, summary="ok", status=Status.PASS):
    claim = ClaimResult(id="c", kind="k", status=status, summary=summary, evidence=evidence)
    return Report(version="0", designs=(DesignResult(name="d", file="d.toml", title="d", claims=(claim,)),))


def test_json_is_strict_whatever_the_evidence():
    x = sp.Symbol("x", real=True)
    evidence = {"nan": float("nan"), "inf": float("inf"), "expr": sp.Abs(x) / 2, "matrix": sp.Matrix([[x, 1]]),
                "array": np.array([1.5, 2.0]), "tuple": (1, 2), 3: "int key"}
    text = render_json(_report(evidence))
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-JSON constant {c}"))
    ev = doc["designs"][0]["claims"][0]["evidence"]
    assert ev["expr"] == "abs(x)/2" and ev["matrix"] == [["x", "1"]] and ev["array"] == [1.5, 2.0]
    assert ev["nan"] == "nan" and ev["3"] == "int key"


def test_junit_and_table_survive_control_characters():
    report = _report({}, summary="bad \x00\x01\x1b[31m text", status=Status.FAIL)
    root = ET.fromstring(render_junit(report).split("\n", 1)[1])
    failure = root.find("testsuite/testcase/failure")
    assert failure is not None and "\\x1b" in failure.get("message")
    table = render_table(report)
    assert "\x1b" not in table and "\x00" not in table and "\\x1b" in table


# -- huge numbers: refused or undecided, never a hang ----------------------------------------------
HUGE = sp.sin(sp.exp(sp.exp(20)))  # sympy's own is_positive on this would compute 2e8 digits of pi


def test_exact_decisions_abstain_on_huge_constants_without_evaluating_them(constant_bits):
    assert decide_zero(HUGE) is None and decide_zero(HUGE - 1) is None
    assert decide_positive(HUGE + 2) is None
    assert exact_rank(sp.Matrix([[HUGE, 1], [1, 1]])) is None
    from nlverify.interval.hurwitz import routh_hurwitz

    assert routh_hurwitz(sp.Matrix([[-HUGE - 2]]))[0] is None
    assert constant_bits["bits"] < 10_000  # sin(exp(exp(20))) itself would need ~7e8 bits of pi


def test_huge_numbers_in_a_spec_are_refused_or_undecided(tmp_path):
    from nlverify.errors import SpecError
    from nlverify.symbols.parse import parse_expression

    for text in ("sin(exp(exp(20)))", "exp(231)", "10**64*10**64", "(-8)**(1/3)", "asin(2)"):
        with pytest.raises(SpecError):
            parse_expression(text, {})
    # a huge value that only appears once a parameter is substituted: undecided, so a spec error
    from nlverify.pipeline import load_spec

    spec = tmp_path / "s.toml"
    spec.write_text('[design]\nname = "h"\n[parameters]\np = 1e300\n[plant]\nkind = "ode"\n'
                    'states = ["x"]\nf = ["-x + sin(exp(p))"]\n'
                    '[[claims]]\nid = "c"\nkind = "hurwitz"\nmatrix = "A"\nlinearization = true\n')
    with pytest.raises(SpecError, match="cannot prove"):
        load_spec(spec)


def test_a_huge_matrix_entry_makes_lti_claims_inconclusive_not_slow(tmp_path, constant_bits):
    from nlverify.pipeline import verify_file

    spec = tmp_path / "big.toml"
    spec.write_text('[design]\nname = "big"\n[parameters]\np = 1000\n[plant]\nkind = "lti"\n'
                    'A = [["-exp(p)"]]\nB = [[1]]\nK = [[1]]\n'
                    '[[claims]]\nid = "h"\nkind = "hurwitz"\nmatrix = "A-BK"\n'
                    '[[claims]]\nid = "s"\nkind = "stabilizable"\n'
                    '[[claims]]\nid = "c"\nkind = "hurwitz"\nmatrix = "closed_loop"\n')
    result = verify_file(spec)
    assert constant_bits["bits"] < 10_000  # exp(1000) is never evaluated to its full size
    assert result.spec_error is None, result.spec_error
    assert [c.status for c in result.claims] == [Status.INCONCLUSIVE] * 3
