"""Exact rationals (python-flint ``fmpq``) from engine values, and floats rounded to rationals."""

from __future__ import annotations

from fractions import Fraction

from flint import fmpq

__all__ = ["q", "round_rational"]


def q(value) -> fmpq:
    """An exact rational from an int, Fraction, fmpq or a decimal/fraction string."""
    if isinstance(value, fmpq):
        return value
    if isinstance(value, int):
        return fmpq(value)
    if isinstance(value, Fraction):
        return fmpq(value.numerator, value.denominator)
    if isinstance(value, str):
        f = Fraction(value)
        return fmpq(f.numerator, f.denominator)
    raise TypeError(f"not an exact rational: {value!r}")


def round_rational(x: float, denominator: int) -> fmpq:
    """x to a nearby rational with denominator at most ``denominator`` (continued fractions)."""
    f = Fraction(float(x)).limit_denominator(denominator)
    return fmpq(f.numerator, f.denominator)
