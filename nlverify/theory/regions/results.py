"""What the regional and UUB proofs return (the smooth-LAS proof has its own ``SmoothProof``).

``certificates`` holds the proven Lyapunov functions as typed ``proof.Certificate``s, V written over
the closed loop's own states (not the article's ξ), for the stages after the proof (the simulation
cross-check): {V <= level} decreasing for LAS, {V <= c2} invariant for UUB.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from nlverify.proof import Certificate, Step

__all__ = ["RegionalProof", "UUBProof"]


@dataclass(frozen=True)
class RegionalProof:
    """LAS on a region: holds (None: not proven), the steps, the proven level c of {V <= c}, boxes
    examined, spec-syntax evidence, and the certificate."""

    holds: bool | None
    steps: tuple[Step, ...]
    level: sp.Rational | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)
    certificates: tuple[Certificate, ...] = ()


@dataclass(frozen=True)
class UUBProof:
    """UUB: holds (None: not proven), the steps, the ultimate level c1 and the invariant c2, the
    bound eta, the initial radius, the proven decay rate, boxes examined, evidence, certificates."""

    holds: bool | None
    steps: tuple[Step, ...]
    c1: sp.Rational | None = None
    c2: sp.Rational | None = None
    eta: float | None = None
    initial_radius: float | None = None
    decay: float | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)
    certificates: tuple[Certificate, ...] = ()
