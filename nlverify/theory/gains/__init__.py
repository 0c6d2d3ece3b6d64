"""Gain conditions of the article's robot controllers (Props. 4-8, computed torque, Tomei's adaptive PD) and their explicit thresholds.

- ``conditions``: the table, which conditions each controller kind's proposition has
- ``checks``: how one condition is decided (exact matrix facts, one-sided comparisons with bounds)
- ``stability_ray``: the linearization along a ray of gains, bracketed
- ``explicit``: ε < ε*, Ki < σ* Ki, γ > γ* from the Lyapunov functions of ``theory.energy``
- ``condition``: the result types
"""
