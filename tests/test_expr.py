"""The safe expression language: hostile input is refused (fast, with a located message), good
input builds the sympy expression a human would write down."""

import pytest
import sympy as sp

from nlverify.errors import SpecError
from nlverify.symbols.parse import MAX_DEPTH, MAX_LENGTH, exact_number, parse_expression, sat

x, y, k = sp.symbols("x y k", real=True)
NAMES = {"x": x, "y": y, "k": k}


def parse(text):
    return parse_expression(text, NAMES, key="plant.f[1]", what="states and parameters")


def refused(text, fragment=None):
    # the limits are checked before anything is evaluated (the fragments name the limit hit); a
    # stopwatch would only make the test flaky on a loaded machine
    with pytest.raises(SpecError) as info:
        parse(text)
    err = info.value
    assert err.key == "plant.f[1]"
    if fragment:
        assert fragment in str(err), str(err)
    return err


# -- hostile input ------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, fragment", [
    ("__import__('os')", "unknown function '__import__'"),
    ("__import__('os').system('echo pwned')", "only the listed functions"),
    ("x.__class__", "attribute access"),
    ("().__class__.__bases__[0]", "not allowed"),
    ("(lambda: 1)()", "only the listed functions may be called"),
    ("lambda: 1", "lambda is not allowed"),
    ("[i for i in range(10)]", "comprehensions"),
    ("sum(i for i in range(10))", "unknown function 'sum'"),
    ("{i: i for i in x}", "comprehensions"),
    ("f'{x}'", "strings are not allowed"),
    ("'abc'", "is not a number"),
    ("b'abc'", "is not a number"),
    ("True", "is not a number"),
    ("None", "is not a number"),
    ("...", "is not a number"),
    ("1j", "is not a number"),
    ("x if y else k", "conditional"),
    ("x < y", "comparisons"),
    ("x and y", "'and'/'or'"),
    ("not x", "operator Not"),
    ("~x", "operator Invert"),
    ("x % 2", "operator Mod"),
    ("x // 2", "operator FloorDiv"),
    ("x @ y", "operator MatMult"),
    ("x << 2", "operator LShift"),
    ("(y := 3)", "assignment"),
    ("x[0]", "indexing"),
    ("sin(*[x])", "not allowed"),
    ("sin(x=1)", "keyword arguments"),
    ("exec('1')", "unknown function 'exec'"),
    ("eval('1')", "unknown function 'eval'"),
    ("import os", "cannot parse"),
    ("x = 1", "cannot parse"),
    ("x; y", "cannot parse"),
])
def test_hostile_input_is_refused(text, fragment):
    refused(text, fragment)


def test_huge_exponents_are_errors_not_hangs():
    refused("9**9**9", "exponent")
    refused("9^9^9", "exponent")
    refused("x**1000", "larger than 64")
    refused("2**x", "must be a number")
    refused("2**k", "must be a number")
    refused("(10**64*10)**2", "too large")


def test_deep_nesting_is_refused():
    refused("-(" * (MAX_DEPTH + 1) + "x" + ")" * (MAX_DEPTH + 1), "nested")
    refused("sin(" * (MAX_DEPTH + 1) + "x" + ")" * (MAX_DEPTH + 1), "nested")
    refused("(" * 300 + "x" + ")" * 300)  # Python's own parser limit, still a SpecError


def test_long_flat_sums_and_products_are_not_nesting():
    text = " + ".join(f"{i}*x**2*y" for i in range(1, 200))
    assert sp.expand(parse(text) - sum(range(1, 200)) * x**2 * y) == 0
    assert parse("*".join(["x"] * 60)) == x**60


def test_very_long_input_is_refused():
    refused("x+" * MAX_LENGTH + "x", "characters long")


def test_nul_non_ascii_and_empty_are_refused():
    refused("x\x00+1", "NUL")
    refused("ｘ + 1", "ASCII")  # fullwidth x would silently become x under NFKC
    refused("x\u200b + 1", "ASCII")
    refused("   ", "empty")


def test_non_strings_are_refused():
    for value in (True, None, [1], {"a": 1}):
        with pytest.raises(SpecError):
            parse(value)


def test_non_finite_and_non_real_results_are_refused():
    refused("1/0", "division by zero")
    refused("x/(y - y)", "division by zero")
    refused("log(0)", "not finite")
    refused("sqrt(-1)", "not a real number")
    refused("1e999", "not finite")


def test_unknown_names_get_did_you_mean():
    err = refused("x + kk", "unknown name 'kk'")
    assert "Did you mean 'k'" in str(err)
    err = refused("sine(x)", "unknown function 'sine'")
    assert "Did you mean 'sin'" in str(err)
    refused("t + x", "unknown name 't'")
    refused("sin + 1", "is a function")
    refused("sin(x, y)", "takes 1 argument")


# -- good input -----------------------------------------------------------------------------------
def test_caret_is_power_with_power_precedence():
    assert parse("x^2") == x**2
    assert parse("-2^2") == -4           # -(2^2), as in math
    assert parse("2^3^2") == 512         # right-associative
    assert parse("k*x^2 + 1") == k * x**2 + 1
    assert parse("x^-1") == 1 / x


def test_decimals_are_exact_as_written():
    assert parse("0.1") == sp.Rational(1, 10)
    assert parse("1e-3") == sp.Rational(1, 1000)
    assert parse("2.5E2") == 250
    assert parse("1_000.5") == sp.Rational(2001, 2)
    # more digits than a double holds: kept, not rounded to 1/10
    assert parse("0.1000000000000000055511151231257827") == \
        sp.Rational("0.1000000000000000055511151231257827")
    assert exact_number(0.1) == sp.Rational(1, 10)
    with pytest.raises(TypeError):
        exact_number(True)


def test_functions_and_constants():
    assert parse("sin(x)**2 + cos(x)**2").simplify() == 1
    assert parse("atan2(y, x)") == sp.atan2(y, x)
    assert parse("abs(x) + sign(y)") == sp.Abs(x) + sp.sign(y)
    assert parse("sat(2)") == 1 and parse("sat(-3)") == -1 and parse("sat(1/2)") == sp.Rational(1, 2)
    assert isinstance(parse("sat(x)"), sat)
    assert parse("2*pi") == 2 * sp.pi
    assert parse("-(m)".replace("m", "x")) == -x
    assert parse("+x") == x


def test_syntax_error_columns_refer_to_the_text_as_written():
    # the parser sees 'x + )' (stripped) and 'x**2 + )' ('^' widened); the ')' is column 7 of both texts
    refused("  x + )", "at column 7")
    refused("x^2 + )", "at column 7")
