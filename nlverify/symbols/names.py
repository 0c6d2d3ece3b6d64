"""The one way a spec name becomes a symbol, the time symbol, and engine values as sympy."""

from __future__ import annotations

import sympy as sp

__all__ = ["symbol", "TIME", "as_sympy"]


def symbol(name: str) -> sp.Symbol:
    """The one way a spec name becomes a symbol: real-valued, so simplification may use it."""
    return sp.Symbol(name, real=True)


#: The time symbol: references y_d(t) and tracking set-points q_d(t) are expressions of it; ``t`` is
#: reserved in specs for exactly this. A closed loop whose field contains it is time-varying.
TIME = sp.Symbol("t", real=True)


def as_sympy(value: object) -> sp.Basic:
    """An engine value (a sympy object, int, Fraction, numpy number) as sympy; text is refused.

    Spec text reaches sympy only through the safe parser (``nlverify.symbols.parse``). This strict
    conversion keeps that visible at every call site: a string raises instead of being parsed.
    """
    return sp.sympify(value, strict=True)
