"""Work budgets: deterministic counts of work that stop a search, never the clock.

A CI gate must give the same verdict on an idle laptop and on a runner at load 17, so nothing that
can change a verdict may read a clock. Searches stop on counts instead: boxes examined, candidates
tried, solver calls, and the arithmetic operations that compiled interval programs execute (the
one cost that grows with the size of a closed loop: a box of a 12-state arm costs a hundred times a
box of a pendulum). The counts depend only on the spec, so the answer does too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Budget", "charge_operations", "operations_run"]

_operations = 0


def charge_operations(count: int) -> None:
    """Record ``count`` interval operations as executed (called by every compiled ball program)."""
    global _operations
    _operations += count


def operations_run() -> int:
    """Interval operations executed by this process so far: an odometer that budgets read."""
    return _operations


@dataclass
class Budget:
    """Limits on the work one proof attempt may do: boxes examined, interval operations executed.

    ``exhausted()`` names the limit reached (for the claim's reason), or None. The operation count
    starts when the budget is made, so one budget may be shared by the stages of one proof.
    """

    max_boxes: int
    max_operations: int
    boxes: int = 0
    _start: int = field(default_factory=operations_run, repr=False)

    @property
    def operations(self) -> int:
        return operations_run() - self._start

    def spend_box(self) -> None:
        self.boxes += 1

    def exhausted(self) -> str | None:
        if self.boxes >= self.max_boxes:
            return f"the work budget of {self.max_boxes} boxes (max_boxes) was used up"
        if self.operations >= self.max_operations:
            return (f"the work budget of {self.max_operations:,} interval operations (max_operations) was used up "
                    f"after {self.boxes} boxes")
        return None
