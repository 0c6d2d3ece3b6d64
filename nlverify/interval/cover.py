"""The one box cover: settle a box by splitting it until every piece is settled.

A proof over a region ("-V' > 0 on every point of this box") is turned into many small questions:
``classify`` looks at one box and settles it, asks for it to be split, refutes the claim with a
witness, or gives up on it at the resolution limit. The cover stops at the first refutation or
unresolved box, and when its work budget (boxes, interval operations) is used up; it never reads
a clock, so the same spec gets the same outcome on every machine.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from typing import Union

from nlverify.budget import Budget
from nlverify.interval.boxes import Box, split_widest

__all__ = ["Outcome", "Settle", "Refuted", "CoverResult", "cover"]


class Outcome(Enum):
    """How a cover ended; the value is the user-facing explanation."""

    PROVEN = "every box of the cover was settled"
    REFUTED = "a box was found on which the claim is proven false"
    EXHAUSTED = "the work budget ran out before every box was settled"
    UNRESOLVED = "a box at the resolution limit could not be settled"


class Settle(Enum):
    """What ``classify`` says of one box."""

    DONE = "settled"
    SPLIT = "split it"
    STUCK = "cannot settle it and it is too small to split"


@dataclass(frozen=True)
class Refuted:
    """``classify``'s answer when the box holds a proven counterexample (``witness``)."""

    witness: object
    detail: str = ""


@dataclass(frozen=True)
class CoverResult:
    outcome: Outcome
    boxes: int
    #: the refuting witness, or the box that could not be settled, or the budget message
    witness: object = None
    detail: str = ""

    @property
    def proven(self) -> bool:
        return self.outcome is Outcome.PROVEN


Classify = Callable[[Box], Union[Settle, Refuted]]


def cover(root: Box, classify: Classify, budget: Budget, *, max_boxes: int | None = None,
          split: Callable[[Box], tuple[Box, ...]] = split_widest) -> CoverResult:
    """Settle ``root`` by depth-first splitting; every box examined is charged to ``budget``.

    ``max_boxes`` caps this cover alone (a cheap first attempt inside a larger proof); the shared
    ``budget`` caps the whole proof.
    """
    stack, count = [root], 0
    while stack:
        spent = budget.exhausted()
        if spent is None and max_boxes is not None and count >= max_boxes:
            spent = f"this stage's cap of {max_boxes} boxes was reached"
        if spent is not None:
            return CoverResult(Outcome.EXHAUSTED, count, detail=spent)
        box = stack.pop()
        count += 1
        budget.spend_box()
        verdict = classify(box)
        if verdict is Settle.DONE:
            continue
        if verdict is Settle.SPLIT:
            stack.extend(split(box))
            continue
        if verdict is Settle.STUCK:
            return CoverResult(Outcome.UNRESOLVED, count, box)
        if isinstance(verdict, Refuted):
            return CoverResult(Outcome.REFUTED, count, verdict.witness, verdict.detail)
        raise TypeError(f"classify returned {verdict!r}; expected a Settle member or Refuted")
    return CoverResult(Outcome.PROVEN, count)
