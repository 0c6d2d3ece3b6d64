"""The two-link Pelican arm written out by hand in numpy (textbook formulas, not the code under
test): D(q), C(q, q'), the potential U(q), g(q) = dU/dq and Tomei's regressor Phi(q)."""

from __future__ import annotations

import math

import numpy as np

l1, lc1, lc2, m1, m2, I1, I2, g0 = 0.26, 0.0983, 0.0229, 6.5225, 2.0458, 0.1213, 0.0116, 9.81
THETA = np.array([m1 * lc1 + m2 * l1, m2 * lc2])  # g(q) = Phi(q) THETA
_A, _B = (m1 * lc1 + m2 * l1) * g0, m2 * lc2 * g0


def D(q):
    c2 = math.cos(q[1])
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    return np.array([[m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2, d12],
                     [d12, m2 * lc2**2 + I2]])


def C(q, dq):
    h = -m2 * l1 * lc2 * math.sin(q[1])
    return np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])


def U(q):
    return _A * (1 - math.cos(q[0])) + _B * (1 - math.cos(q[0] + q[1]))


def g(q):
    return np.array([_A * math.sin(q[0]) + _B * math.sin(q[0] + q[1]), _B * math.sin(q[0] + q[1])])


def Phi(q):
    return g0 * np.array([[math.sin(q[0]), math.sin(q[0] + q[1])], [0.0, math.sin(q[0] + q[1])]])
