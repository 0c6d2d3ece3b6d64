"""What the regional and UUB proofs return (the smooth-LAS proof has its own ``SmoothProof``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from nlverify.proof import Step

__all__ = ["RegionalProof", "UUBProof"]


@dataclass(frozen=True)
class RegionalProof:
    holds: bool | None
    steps: tuple[Step, ...]
    level: sp.Rational | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)


@dataclass(frozen=True)
class UUBProof:
    holds: bool | None
    steps: tuple[Step, ...]
    c1: sp.Rational | None = None
    c2: sp.Rational | None = None
    eta: float | None = None
    initial_radius: float | None = None
    decay: float | None = None
    boxes: int = 0
    evidence: dict = field(default_factory=dict)
