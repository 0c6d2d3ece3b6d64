"""Shared fixtures of the test suite."""

from __future__ import annotations

import pytest


@pytest.fixture
def constant_bits(monkeypatch):
    """The largest precision (bits) any evaluation asks of pi or ln 2, recorded while the test runs.

    A work measure instead of a stopwatch: evaluating sin(exp(exp(20))) needs pi to about 7e8 bits
    for its argument reduction (a hang), and so does every path that lets sympy evaluate a huge
    constant. A test asserts that no such request was made, whatever the machine's speed.
    """
    from mpmath.libmp import libelefun

    asked = {"bits": 0}

    def recording(original):
        def wrapper(prec, *args, **kwargs):
            asked["bits"] = max(asked["bits"], int(prec))
            return original(prec, *args, **kwargs)
        return wrapper

    monkeypatch.setattr(libelefun, "pi_fixed", recording(libelefun.pi_fixed))
    monkeypatch.setattr(libelefun, "ln2_fixed", recording(libelefun.ln2_fixed))
    return asked
