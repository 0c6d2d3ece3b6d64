"""Time the exact LTI decisions (PBH, Kalman, Routh-Hurwitz, separation) as the state grows.

Plants: a chain of n/2 damped masses coupled by springs, the force on the first mass; C measures
the first position. Matrices are rational, so every decision is exact.
Run: PYTHONPATH=. python benchmarks/bench_lti.py [max_n]
"""

import sys
import time

import sympy as sp

from nlverify.interval.hurwitz import routh_hurwitz
from nlverify.theory.lti.decisions import kalman_controllable, pbh_stabilizable, separation


def chain(masses: int):
    n = 2 * masses
    A = sp.zeros(n, n)
    for i in range(masses):
        p, v = 2 * i, 2 * i + 1
        A[p, v] = 1
        A[v, p] = -2 if 0 < i < masses - 1 else -1
        A[v, v] = -sp.Rational(1, 10)
        if i > 0:
            A[v, p - 2] = 1
        if i < masses - 1:
            A[v, p + 2] = 1
    B = sp.zeros(n, 1)
    B[1] = 1
    return A, B


def main(max_n: int = 16) -> None:
    print(f"{'n':>3} {'PBH s':>8} {'Kalman s':>9} {'Hurwitz(A-BK) s':>16} {'separation s':>13}")
    for masses in range(2, max_n // 2 + 1, 2):
        A, B = chain(masses)
        n = A.rows
        C = sp.zeros(1, n)
        C[0, 0] = 1
        K = sp.Matrix(1, n, lambda i, j: sp.Rational(j + 1, 3))
        L = sp.Matrix(n, 1, lambda i, j: sp.Rational(i + 2, 5))
        t0 = time.perf_counter(); pbh_stabilizable(A, B); t1 = time.perf_counter()
        kalman_controllable(A, B); t2 = time.perf_counter()
        routh_hurwitz(A - B * K); t3 = time.perf_counter()
        separation(A, B, C, K, L); t4 = time.perf_counter()
        print(f"{n:>3} {t1 - t0:>8.3f} {t2 - t1:>9.3f} {t3 - t2:>16.3f} {t4 - t3:>13.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 16)
