"""sympy → presentation MathML (for HTML) and LaTeX (for Markdown's ``$$``), and spec text → both.

Browsers lay out MathML natively, so a report needs no CDN and no JavaScript. Spec text found in
evidence is turned into math only by the safe parser (``symbols.parse.parse_expression`` over the
model's names); text that does not parse stays text. Nothing here evaluates anything.

Names print the way a control engineer writes them: ``x1`` → x₁ (sympy's sub/superscript rule),
``theta`` → θ, and the suffixes ``_hat``, ``_tilde``, ``_bar``, ``_dot``, ``_ddot`` become accents
(``x1_hat`` → x̂₁).
"""

from __future__ import annotations

import html
import re
from collections.abc import Mapping, Sequence
from functools import lru_cache

import sympy as sp
from sympy.printing.latex import LatexPrinter
from sympy.printing.mathml import MathMLPresentationPrinter

from nlverify.symbols.names import as_sympy
from nlverify.errors import SpecError
from nlverify.symbols.parse import parse_expression

__all__ = ["expr_mathml", "expr_latex", "symbol_mathml", "symbol_latex", "math_element",
           "parse_math", "matrix_mathml", "matrix_latex", "equation_mathml", "equation_latex"]

_ACCENTS = {"_hat": ("^", r"\hat"), "_tilde": ("~", r"\tilde"), "_bar": ("¯", r"\bar"),
            "_ddot": ("¨", r"\ddot"), "_dot": ("˙", r"\dot")}


def _split_accent(name: str) -> tuple[str, tuple[str, str] | None]:
    for suffix, accent in _ACCENTS.items():
        if name.endswith(suffix) and len(name) > len(suffix):
            return name[: -len(suffix)], accent
    return name, None


class _MathML(MathMLPresentationPrinter):
    def _print_Symbol(self, sym, style="plain"):
        base, accent = _split_accent(sym.name)
        if accent is None:
            return super()._print_Symbol(sym, style)
        mover = self.dom.createElement("mover")
        mover.setAttribute("accent", "true")
        mover.appendChild(super()._print_Symbol(sp.Symbol(base), style))
        mo = self.dom.createElement("mo")
        mo.appendChild(self.dom.createTextNode(accent[0]))
        mover.appendChild(mo)
        return mover

    _print_Dummy = _print_Symbol

    def _print_Function(self, e):
        # sin(θ) as a function application: U+2061 between name and argument, and a thin space
        # before the name (what LaTeX's \sin gives), so "g sin(θ)" does not read "gsin(θ)"
        mrow = super()._print_Function(e)
        name, args = mrow.childNodes[0], mrow.childNodes[1]
        apply = self.dom.createElement("mo")
        apply.appendChild(self.dom.createTextNode("\u2061"))
        mrow.insertBefore(apply, args)
        space = self.dom.createElement("mspace")
        space.setAttribute("width", "0.1667em")
        mrow.insertBefore(space, name)
        return mrow


class _Latex(LatexPrinter):
    def _print_Symbol(self, expr, style="plain"):
        base, accent = _split_accent(expr.name)
        if accent is None:
            return super()._print_Symbol(expr, style)
        return f"{accent[1]}{{{super()._print_Symbol(sp.Symbol(base), style)}}}"

    def _print_sat(self, expr, exp=None):
        inner = self._print(expr.args[0])
        out = rf"\operatorname{{sat}}\left({inner}\right)"
        return out if exp is None else rf"{out}^{{{exp}}}"


_MATHML = _MathML({"order": "none"})
_LATEX = _Latex({"order": "none"})


def math_element(inner: str, *, block: bool = False) -> str:
    """Wrap presentation MathML content in a ``<math>`` element (display block or inline)."""
    display = ' display="block"' if block else ""
    return f'<math xmlns="http://www.w3.org/1998/Math/MathML"{display}>{inner}</math>'


def expr_mathml(expr: sp.Basic) -> str:
    """The presentation MathML content (no ``<math>`` wrapper) of a sympy expression."""
    return _expr_mathml(as_sympy(expr))


# The printers are cached per expression: designs on one plant print the same equations, and
# sympy's printers take milliseconds an expression. (sympy's == is structural: 1.0 is not 1.)
@lru_cache(maxsize=4096)
def _expr_mathml(expr: sp.Basic) -> str:
    # sympy writes the hyphen; typeset math uses the minus sign U+2212
    out = _MATHML.doprint(expr).replace("<mo>-</mo>", "<mo>−</mo>")
    out = _NEGATIVE_NUMBER.sub(r"<mrow><mo>−</mo><mn>\1</mn></mrow>", out)
    out = _tight_parens(out)
    # named entities (&InvisibleTimes;) as characters: the fragment stays well-formed XML too
    return _NAMED_ENTITY.sub(_unentity, out)


_PAREN = re.compile(r"<mo>([()])</mo>")


def _tight_parens(mathml: str) -> str:
    """Parentheses around one-line content do not stretch: sin(θ), not sin ( θ ).

    Chromium pads a stretchy fence even when there is nothing to stretch over; a pair that
    encloses a fraction or a table keeps stretching.
    """
    tokens = _PAREN.split(mathml)  # text, paren, text, paren, ...
    opens: list[int] = []
    tight: set[int] = set()
    for i in range(1, len(tokens), 2):
        if tokens[i] == "(":
            opens.append(i)
        elif opens:
            start = opens.pop()
            inner = "".join(tokens[start + 1:i])
            if "<mfrac" not in inner and "<mtable" not in inner and "<msqrt" not in inner:
                tight.update((start, i))
    out = []
    for i, token in enumerate(tokens):
        if i % 2 == 0:
            out.append(token)
        elif i in tight:
            out.append(f'<mo stretchy="false">{token}</mo>')
        else:
            out.append(f"<mo>{token}</mo>")
    return "".join(out)


_NEGATIVE_NUMBER = re.compile(r"<mn>-([^<]+)</mn>")
_NAMED_ENTITY = re.compile(r"&([A-Za-z][A-Za-z0-9]*);")
_XML_ENTITIES = {"lt", "gt", "amp", "quot", "apos"}


def _unentity(match: re.Match) -> str:
    if match.group(1) in _XML_ENTITIES:
        return match.group(0)
    char = html.unescape(match.group(0))
    return match.group(0) if char == match.group(0) else html.escape(char, quote=False)


def expr_latex(expr: sp.Basic) -> str:
    return _expr_latex(as_sympy(expr))


@lru_cache(maxsize=4096)
def _expr_latex(expr: sp.Basic) -> str:
    return _LATEX.doprint(expr)


_SUBSCRIPTED = re.compile(r"^<msub>(<mi>[^<]*</mi>)(.*)</msub>$", re.S)


def symbol_mathml(name: str, *, dot: bool = False) -> str:
    """A name, optionally with the time-derivative dot (over the letter, not its subscript)."""
    inner = expr_mathml(sp.Symbol(name))
    if not dot:
        return inner
    sub = _SUBSCRIPTED.match(inner)
    if sub:
        return f'<msub><mover accent="true">{sub.group(1)}<mo>˙</mo></mover>{sub.group(2)}</msub>'
    return f'<mover accent="true">{inner}<mo>˙</mo></mover>'


def symbol_latex(name: str, *, dot: bool = False) -> str:
    inner = expr_latex(sp.Symbol(name))
    if not dot:
        return inner
    if "_{" in inner and not inner.startswith("\\"):
        base, _, sub = inner.partition("_{")
        return rf"\dot{{{base}}}_{{{sub}"
    return rf"\dot{{{inner}}}"


def equation_mathml(lhs: str, rhs: str) -> str:
    """``lhs = rhs`` from two MathML contents."""
    return f"<mrow>{lhs}<mo>=</mo>{rhs}</mrow>"


def equation_latex(lhs: str, rhs: str) -> str:
    return f"{lhs} = {rhs}"


def matrix_mathml(rows: Sequence[Sequence[sp.Basic]]) -> str:
    """A bracketed matrix (a column vector when each row has one entry)."""
    body = "".join("<mtr>" + "".join(f"<mtd>{expr_mathml(e)}</mtd>" for e in row) + "</mtr>" for row in rows)
    return f'<mrow><mo fence="true" stretchy="true">[</mo><mtable>{body}</mtable>' \
           f'<mo fence="true" stretchy="true">]</mo></mrow>'


def matrix_latex(rows: Sequence[Sequence[sp.Basic]]) -> str:
    body = r" \\ ".join(" & ".join(expr_latex(e) for e in row) for row in rows)
    return rf"\begin{{bmatrix}} {body} \end{{bmatrix}}"


def parse_math(text: str, names: Mapping[str, sp.Symbol]) -> sp.Expr | None:
    """Spec text → sympy via the safe parser, or None when it is not an expression over ``names``."""
    if not isinstance(text, str) or not text.strip() or len(text) > 2000:
        return None
    return _parse_math(text, frozenset(names.items()))


@lru_cache(maxsize=8192)
def _parse_math(text: str, names: frozenset) -> sp.Expr | None:
    # cached: the HTML and the Markdown report read the same evidence strings
    try:
        return parse_expression(text, dict(names))
    except SpecError:
        return None
    except (RecursionError, ValueError, TypeError):  # a pathological string is shown as text
        return None


def text_fallback(text: str) -> str:
    """Escaped text, for a string that is not math."""
    return html.escape(text)
