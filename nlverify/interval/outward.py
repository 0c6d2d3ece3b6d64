"""Outward rounding: floats nudged past the true value, so a float bound never crosses it.

Two ulps each way: one for the rounding of the arithmetic that produced the float, one of margin.
"""

from __future__ import annotations

import math

from flint import arb

__all__ = ["round_down", "round_up", "ball_lower", "ball_upper"]


def round_down(x: float) -> float:
    """A float at most x (two ulps below)."""
    return math.nextafter(math.nextafter(x, -math.inf), -math.inf)


def round_up(x: float) -> float:
    """A float at least x (two ulps above)."""
    return math.nextafter(math.nextafter(x, math.inf), math.inf)


def ball_lower(x: arb) -> float:
    """A float below every point of the ball."""
    return round_down(float(x.lower()))


def ball_upper(x: arb) -> float:
    """A float above every point of the ball."""
    return round_up(float(x.upper()))
