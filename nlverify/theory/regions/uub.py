"""Uniform ultimate boundedness with an explicit η (Proposition 8 as stated; seed Eq. (74)).

The staged ellipsoids about the rest point are tried first (a fixed number of candidate P's, matrix
bounds, no boxes); the annulus box cover about 0, within the work budget, only when they fail.
"""

from __future__ import annotations

from nlverify.budget import Budget
from nlverify.model.system import Model
from nlverify.proof import Step
from nlverify.theory.regions.annulus import prove_uub_annulus
from nlverify.theory.regions.refused import Refused
from nlverify.theory.regions.results import UUBProof
from nlverify.theory.regions.staged_ellipsoid import prove_uub_ellipsoid
from nlverify.theory.regions.uub_system import uub_system

__all__ = ["prove_uub"]


def prove_uub(model: Model, initial_radius: float, drop_compensation: bool, budget: Budget) -> UUBProof:
    """Uniform ultimate boundedness with an explicit η, for initial conditions ‖x(0)‖ ≤ initial_radius.

    ``drop_compensation``: analyse the law without u* (its −B u* is then a constant input)."""
    try:
        sys_ = uub_system(model, drop_compensation)
    except Refused as exc:
        return UUBProof(None, (Step("the loop with bounded inputs", None, str(exc)),))
    ellipsoid = prove_uub_ellipsoid(sys_, initial_radius)
    if ellipsoid.holds:
        return ellipsoid
    return prove_uub_annulus(sys_, initial_radius, budget, ellipsoid)
