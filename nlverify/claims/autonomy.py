"""The one refusal every autonomous engine makes of a time-varying (tracking) closed loop.

Equilibria, linearizations, Lyapunov and energy certificates, gain conditions of the
propositions, LTI tests and passivity of the loop all argue about an autonomous X' = F(X) with
an equilibrium X0. A loop that tracks q_d(t) (Eqs. (1)-(5)) is X' = F(t, X) and has none: an
autonomous argument run on it (t treated as a constant, or X_d(t) as a point) would prove
nothing, so those engines return this ``Finding`` (inconclusive, with the reason) instead.
This module registers no claim kind.
"""

from __future__ import annotations

from nlverify.claims.registry import Finding
from nlverify.model.system import Model

__all__ = ["refuse_time_varying"]


def refuse_time_varying(model: Model, question: str) -> Finding | None:
    """An inconclusive Finding when the closed loop depends on t; None when it is autonomous.

    ``question`` names what the engine would have decided ("local exponential stability").
    """
    loop = model.closed_loop
    if loop is None or not loop.time_varying:
        return None
    return Finding(
        None, f"{question}: not decided, the closed loop is time-varying (it tracks q_d(t))",
        {"closed_loop": "time-varying: it tracks a reference q_d(t) and has no equilibrium"},
        "an autonomous argument about an equilibrium proves nothing here; claim kind = \"tracking_error\" "
        "(exact error dynamics) and a simulation with expect = \"tracks\", or give a constant q_d")
