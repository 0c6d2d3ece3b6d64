"""The safe expression language of specs: text → sympy, without ever evaluating the text.

Specs arrive in pull requests and run in CI, so reading one must never execute code. The text is
parsed by Python's ``ast`` in ``eval`` mode and walked against a whitelist; the sympy expression is
built node by node. Nothing is passed to ``eval``, ``exec``, ``sympify`` or ``parse_expr``.

Accepted: numbers (ints and decimals, kept exact: ``0.1`` is 1/10, read from the digits as
written), the constant ``pi``, declared names, ``+ - * / **`` (``^`` is read as ``**``, with its
precedence), unary ``+``/``-``, parentheses, and calls of the functions in ``FUNCTIONS``. The text
must be ASCII. The work is bounded: text length, nesting depth (a flat sum or product of many terms
counts as one level, so long polynomials are fine) and exponent size; a result that is not a finite
real expression (``log(0)``, ``sqrt(-1)``) is refused.
"""

from __future__ import annotations

import ast
import difflib
import math
from collections.abc import Mapping

import sympy as sp

from nlverify.symbols.names import as_sympy
from nlverify.errors import SpecError

__all__ = [
    "FUNCTIONS",
    "RESERVED_NAMES",
    "MAX_LENGTH",
    "MAX_DEPTH",
    "MAX_EXPONENT",
    "MAX_MAGNITUDE",
    "sat",
    "parse_expression",
    "exact_number",
]

MAX_LENGTH = 4000
MAX_DEPTH = 40
MAX_EXPONENT = 64
#: No number in an expression may exceed this in size: sympy evaluates numbers to decide even
#: simple questions, and sin(exp(exp(20))) would need 2e8 digits of pi (a hang).
MAX_MAGNITUDE = 10**100


class sat(sp.Function):
    """Unit saturation sat(x) = max(-1, min(1, x)) (Arimoto's PID of Eq. (66) uses it)."""

    nargs = 1
    is_real = True

    @classmethod
    def eval(cls, x):
        if x.is_number and x.is_comparable:
            if x >= 1:
                return sp.Integer(1)
            if x <= -1:
                return sp.Integer(-1)
            return x
        return None

    def fdiff(self, argindex=1):
        x = self.args[0]
        return sp.Piecewise((1, sp.Abs(x) < 1), (0, True))

    def _eval_rewrite_as_Piecewise(self, x, **kwargs):
        return sp.Piecewise((-1, x <= -1), (1, x >= 1), (x, True))


# name → (sympy callable, number of arguments)
FUNCTIONS: Mapping[str, tuple[object, int]] = {
    "sin": (sp.sin, 1),
    "cos": (sp.cos, 1),
    "tan": (sp.tan, 1),
    "asin": (sp.asin, 1),
    "acos": (sp.acos, 1),
    "atan": (sp.atan, 1),
    "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1),
    "cosh": (sp.cosh, 1),
    "tanh": (sp.tanh, 1),
    "exp": (sp.exp, 1),
    "log": (sp.log, 1),
    "sqrt": (sp.sqrt, 1),
    "abs": (sp.Abs, 1),
    "sign": (sp.sign, 1),
    "sat": (sat, 1),
}

CONSTANTS: Mapping[str, sp.Expr] = {"pi": sp.pi}

#: Names a spec may not declare: they already mean something in expressions.
#: ``t`` is kept for time (tracking references); the rest would shadow sympy's constants in printing.
RESERVED_NAMES = frozenset(FUNCTIONS) | frozenset(CONSTANTS) | {"t", "E", "oo", "zoo", "nan"}

_BINOPS = {
    ast.Add: "+",
    ast.Sub: "-",
    ast.Mult: "*",
    ast.Div: "/",
    ast.Pow: "**",
}

_REFUSED = {
    ast.Attribute: "attribute access (a.b) is not allowed",
    ast.Subscript: "indexing (a[i]) is not allowed",
    ast.Lambda: "lambda is not allowed",
    ast.ListComp: "comprehensions are not allowed",
    ast.SetComp: "comprehensions are not allowed",
    ast.DictComp: "comprehensions are not allowed",
    ast.GeneratorExp: "comprehensions are not allowed",
    ast.Compare: "comparisons are not allowed",
    ast.BoolOp: "'and'/'or' are not allowed",
    ast.IfExp: "conditional expressions are not allowed",
    ast.NamedExpr: "assignment (:=) is not allowed",
    ast.List: "lists are not allowed inside an expression",
    ast.Tuple: "tuples are not allowed inside an expression",
    ast.Dict: "dicts are not allowed inside an expression",
    ast.Set: "sets are not allowed inside an expression",
    ast.JoinedStr: "strings are not allowed inside an expression",
    ast.Starred: "starred arguments are not allowed",
    ast.Await: "await is not allowed",
    ast.Yield: "yield is not allowed",
}


_GROUP = {ast.Add: "sum", ast.Sub: "sum", ast.Mult: "product", ast.Div: "product"}


def _decimal_text(digits: str) -> sp.Rational | None:
    """A decimal literal's exact value from its digits, or None if the text is not one."""
    digits = digits.replace("_", "")
    if not digits or any(c not in "0123456789.eE+-" for c in digits):
        return None
    try:
        return sp.Rational(digits)
    except (ValueError, TypeError, SyntaxError):
        return None


def _original_column(text: str, offset: int) -> int:
    """A 1-based column of the parsed source (stripped, '^' -> '**') as a column of ``text``."""
    lead = len(text) - len(text.lstrip())
    parsed = 0
    for i, ch in enumerate(text[lead:], start=lead):
        parsed += 2 if ch == "^" else 1
        if parsed >= offset:
            return i + 1
    return len(text) + 1


def exact_number(value: int | float) -> sp.Rational:
    """An int or float as an exact rational, reading a float as the decimal it prints as.

    ``0.1`` becomes 1/10 (what the spec author wrote), not the binary double nearest to it. A float
    that carries its source digits (``spec.source.TomlFloat``, what TOML numbers are read as) is
    read from those digits, so ``0.1000000000000000055511151231257827`` stays what it says.
    """
    if isinstance(value, bool):
        raise TypeError("a boolean is not a number")
    if isinstance(value, int):
        return sp.Integer(value)
    if not math.isfinite(value):
        raise ValueError(f"{value!r} is not a finite number")
    digits = getattr(value, "digits", None)
    if isinstance(digits, str):
        exact = _decimal_text(digits)
        if exact is not None:
            return exact
    return sp.Rational(repr(value))


def parse_expression(
    text: str,
    names: Mapping[str, sp.Symbol],
    *,
    key: str | None = None,
    what: str = "declared names",
) -> sp.Expr:
    """Parse spec text into a sympy expression over ``names``; raise ``SpecError`` otherwise.

    ``names`` maps every name the expression may use to its symbol; ``what`` says in messages
    which names those are ("states, inputs and parameters").
    """
    if not isinstance(text, str):
        raise SpecError(f"expected an expression as a string, got {type(text).__name__} {text!r}", key=key)
    if len(text) > MAX_LENGTH:
        raise SpecError(f"expression is {len(text)} characters long; at most {MAX_LENGTH} are accepted", key=key)
    if not text.strip():
        raise SpecError("expression is empty", key=key, suggestion='Write "0" for zero.')
    if "\x00" in text:
        raise SpecError("expression contains a NUL character", key=key)
    bad = next((c for c in text if not (c.isascii() and (c.isprintable() or c in " \t\n\r"))), None)
    if bad is not None:
        raise SpecError(f"expression contains the character {bad!r} (U+{ord(bad):04X}); "
                        "expressions are plain ASCII", key=key,
                        suggestion="Write names in ASCII letters, and '*' / '-' for the operators.")
    # '^' becomes '**' before parsing, so it gets the power's precedence (Python's ^ is xor)
    source = text.replace("^", "**").strip()
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as exc:
        col = f" at column {_original_column(text, exc.offset)}" if exc.offset else ""
        raise SpecError(f"cannot parse {text!r}{col}: {exc.msg}", key=key) from None
    except (ValueError, RecursionError, MemoryError):
        raise SpecError(f"cannot parse {text!r}", key=key) from None
    builder = _Builder(text, source, names, key, what)
    try:
        expr = builder.build(tree.body, 0)
    except (RecursionError, MemoryError, OverflowError):
        raise SpecError(f"{text[:60]!r}... is too large or too deeply nested to build", key=key) from None
    if expr.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise SpecError(f"{text!r} is not finite (a division by zero, or log(0)?)", key=key)
    if expr.has(sp.I):
        raise SpecError(f"{text!r} is not real (it contains sqrt(-1))", key=key,
                        suggestion="States, inputs and parameters are real; check signs under sqrt and log.")
    return expr


def _segment(source: str, node: ast.AST) -> str | None:
    """The source text of ``node``. A one-line source (the usual case) is sliced directly:
    ``ast.get_source_segment`` splits the whole source into lines on every call, which made
    parsing a long expression quadratic in its length."""
    if "\n" in source or "\r" in source or getattr(node, "end_col_offset", None) is None:
        return ast.get_source_segment(source, node)
    return source[node.col_offset:node.end_col_offset]  # ASCII only: byte offsets are columns


class _Where:
    """A node's source text for a message, looked up only when a message is made."""

    def __init__(self, source: str, node: ast.AST) -> None:
        self.source, self.node = source, node

    def __str__(self) -> str:
        return _segment(self.source, self.node) or "a number"


class _Builder:
    """Walks a parsed tree, refusing anything outside the whitelist."""

    def __init__(self, text: str, source: str, names: Mapping[str, sp.Symbol], key: str | None,
                 what: str) -> None:
        self.text = text
        self.source = source  # what ast parsed (after '^' -> '**'): node offsets index into it
        self.names = names
        self.key = key
        self.what = what

    def fail(self, message: str, suggestion: str | None = None) -> SpecError:
        return SpecError(f"in {self.text!r}: {message}", key=self.key, suggestion=suggestion)

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        return self.bounded(self._build(node, depth), node)

    def bounded(self, value: sp.Expr, node: ast.AST) -> sp.Expr:
        """Refuse a number too large (or not real) before anything is built on it."""
        if not value.is_number:
            return value
        where = _Where(self.source, node)
        if value.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            raise self.fail(f"{where} is not finite (a division by zero, or log(0)?)")
        if value.is_Rational:
            if abs(value) > MAX_MAGNITUDE:
                raise self.fail(f"{where} is larger than 1e100 in size")
            return value
        try:
            # children are bounded already, so a few digits of this one are cheap to get
            approx = as_sympy(value).evalf(5, maxn=30)
        except Exception:
            raise self.fail(f"{where} cannot be evaluated") from None
        real, imag = approx.as_real_imag()

        def tiny(part: sp.Expr) -> bool:
            # evalf's precision-less zero (-0.e-48 for sin(1)**2 + cos(1)**2 - 1): an exact
            # zero it cannot pin down is small, not huge, so this guard has nothing to refuse
            return bool(part.is_Float) and abs(float(part)) < 1

        if not ((real.is_comparable or tiny(real)) and (imag.is_comparable or tiny(imag))):
            raise self.fail(f"{where} cannot be evaluated")
        if any(p.is_comparable and abs(p) > MAX_MAGNITUDE for p in (real, imag)):
            raise self.fail(f"{where} is larger than 1e100 in size")
        if imag != 0 or value.is_extended_real is False:
            raise self.fail(f"{where} is not a real number",
                            "A negative number to a fractional power, or asin/acos outside [-1, 1]?")
        return value

    def _build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.fail(f"nested more than {MAX_DEPTH} levels deep")
        if isinstance(node, ast.Constant):
            return self.constant(node.value, node)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp):
            operand = self.build(node.operand, depth + 1)
            if isinstance(node.op, ast.USub):
                return -operand
            if isinstance(node.op, ast.UAdd):
                return operand
            raise self.fail(f"operator {type(node.op).__name__} is not allowed; use + - * / ** only")
        if isinstance(node, ast.BinOp):
            return self.chain(node, depth)
        if isinstance(node, ast.Call):
            return self.call(node, depth)
        reason = _REFUSED.get(type(node), f"{type(node).__name__} is not allowed")
        raise self.fail(reason, "Expressions may use numbers, pi, declared names, + - * / ** and "
                        f"the functions {', '.join(FUNCTIONS)}.")

    def constant(self, value: object, node: ast.Constant | None = None) -> sp.Expr:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"the literal {value!r} is not a number")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(f"the number {value!r} is not finite")
        if isinstance(value, int) and value.bit_length() > 256:
            raise self.fail("an integer literal has more than 256 bits")
        if isinstance(value, float) and node is not None:
            # the digits as written: '0.1000000000000000055511151231257827' is not 1/10
            digits = _segment(self.source, node)
            if digits:
                exact = _decimal_text(digits)
                if exact is not None:
                    return exact
        return exact_number(value)

    def name(self, name: str) -> sp.Expr:
        if name in self.names:
            return self.names[name]
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in FUNCTIONS:
            raise self.fail(f"'{name}' is a function; call it as {name}(...)")
        candidates = list(self.names) + list(CONSTANTS)
        close = difflib.get_close_matches(name, candidates, n=1, cutoff=0.5)
        hint = f"Did you mean '{close[0]}'?" if close else f"Known names: {', '.join(sorted(self.names)) or 'none'}."
        raise self.fail(f"unknown name '{name}'; expected one of the {self.what}", hint)

    def chain(self, node: ast.BinOp, depth: int) -> sp.Expr:
        """A left-associated run of + and - (or of * and /) as one level of nesting.

        ``x1 + x2 + ... + x50`` parses as a 50-deep left spine; counting each '+' as a level would
        refuse an ordinary polynomial, and recursing on it would be as deep as it is long.
        """
        group = _GROUP.get(type(node.op))
        if group is None:
            return self.binop(node, self.build(node.left, depth + 1), depth)
        spine = []
        while isinstance(node, ast.BinOp) and _GROUP.get(type(node.op)) == group:
            spine.append(node)
            node = node.left
        value = self.build(node, depth + 1)
        for link in reversed(spine):
            value = self.binop(link, value, depth)
        return value

    def binop(self, node: ast.BinOp, left: sp.Expr, depth: int) -> sp.Expr:
        op = type(node.op)
        if op not in _BINOPS:
            raise self.fail(f"operator {type(node.op).__name__} is not allowed; use + - * / ** (or ^) only")
        right = self.build(node.right, depth + 1)
        if op is ast.Add:
            return left + right
        if op is ast.Sub:
            return left - right
        if op is ast.Mult:
            return left * right
        if op is ast.Div:
            if right == 0:
                raise self.fail("division by zero")
            return left / right
        return self.power(left, right)

    def power(self, base: sp.Expr, exponent: sp.Expr) -> sp.Expr:
        # The exponent must be a number the spec can bound (no names, even parameters: their
        # value is only known later); this keeps 9**9**9 an error instead of a hang.
        if not exponent.is_number:
            raise self.fail("an exponent must be a number (no names)")
        if not exponent.is_real:
            raise self.fail("an exponent must be a real number")
        if abs(exponent) > MAX_EXPONENT:
            raise self.fail(f"the exponent {exponent} is larger than {MAX_EXPONENT} in size")
        if base == 0 and exponent.is_negative:
            raise self.fail("zero to a negative power")
        if base.is_number and exponent.is_integer and abs(base) > 10**64:
            raise self.fail("a number too large to raise to a power")
        return base**exponent

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.fail("only the listed functions may be called, by name",
                            f"Functions: {', '.join(FUNCTIONS)}.")
        fname = node.func.id
        if fname not in FUNCTIONS:
            close = difflib.get_close_matches(fname, list(FUNCTIONS), n=1)
            hint = f"Did you mean '{close[0]}'?" if close else f"Functions: {', '.join(FUNCTIONS)}."
            raise self.fail(f"unknown function '{fname}'", hint)
        if node.keywords:
            raise self.fail(f"{fname}() takes no keyword arguments")
        func, arity = FUNCTIONS[fname]
        if len(node.args) != arity:
            raise self.fail(f"{fname}() takes {arity} argument{'s' if arity > 1 else ''}, got {len(node.args)}")
        args = [self.build(arg, depth + 1) for arg in node.args]
        return func(*args)
