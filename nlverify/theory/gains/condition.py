"""The result types of the gain conditions: one ``Condition``, and a proposition's ``GainReport``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["Condition", "GainReport"]


@dataclass(frozen=True)
class Condition:
    """One condition: ``role`` is 'proposition' (as stated in the article), 'explicit' (a bound
    computed here where the article says "sufficiently small/large") or 'hypothesis'."""

    name: str
    holds: bool | None
    detail: str
    role: str = "proposition"
    margin: float | None = None
    evidence: Mapping = field(default_factory=dict)

    def as_evidence(self) -> dict:
        out = {"holds": self.holds, "role": self.role, "detail": self.detail, "margin": self.margin}
        out.update(self.evidence)
        return out


@dataclass(frozen=True)
class GainReport:
    """A proposition, its conclusion, and its conditions evaluated on one design."""

    proposition: str
    conclusion: str
    conditions: tuple[Condition, ...]
