"""SOS benchmark of the sin/cos recast (nlverify/certify/trig.py): build / solve / exact-check
timings for a chain of k spring-coupled PD pendula (k angles: n = 2k states, 4k lifted variables)
at V degree 2, and the single pendulum at degree 2, 4 and 6 (kp > g/l and kp < g/l).

    PYTHONPATH=. /work/venv/bin/python benchmarks/bench_sos_trig.py [--max-k 3] [--budget 60]

theta_i'' = -a sin(theta_i) - kp theta_i - kd theta_i' + k (theta_{i-1} - 2 theta_i + theta_{i+1}).
A size whose previous (smaller) run exceeded ``--budget`` seconds is skipped and reported so.
"""

from __future__ import annotations

import argparse
import time
from fractions import Fraction

import sympy as sp

from nlverify.certify.conditions import Setup
from nlverify.certify.search import search
from nlverify.certify.trig import trig_loop

A, KD, K = sp.Rational(981, 100), sp.Integer(4), sp.Integer(2)


def pendula(k: int, kp):
    th = sp.symbols(f"th1:{k + 1}", real=True)
    w = sp.symbols(f"w1:{k + 1}", real=True)
    states, f = [], []
    for i in range(k):
        left = th[i - 1] if i > 0 else 0
        right = th[i + 1] if i + 1 < k else 0
        states += [th[i], w[i]]
        f += [w[i], -A * sp.sin(th[i]) - kp * th[i] - KD * w[i] + K * (left - 2 * th[i] + right)]
    return trig_loop(states, f, [Fraction(0)] * len(states))


def run(label: str, loop, degree: int) -> float:
    t0 = time.perf_counter()
    out = search(loop, Setup("GAS", "sos", degree))
    total = time.perf_counter() - t0
    tm = out.timings
    print(f"| {label:34s} | {loop.n:2d} | {degree} | {tm.get('build', 0):7.3f} | {tm.get('solve', 0):7.3f} | "
          f"{tm.get('exact', 0):7.3f} | {total:7.2f} | {'proven' if out.found else 'not proven'} |", flush=True)
    return total


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-k", type=int, default=3)
    ap.add_argument("--budget", type=float, default=60.0)
    args = ap.parse_args()
    print("| problem | lifted vars | deg | build s | solve s | exact s | total s | result |")
    print("|---|---|---|---|---|---|---|---|")
    for kp, name in ((sp.Integer(20), "kp = 20 > g/l"), (sp.Integer(5), "kp = 5 < g/l")):
        for degree in (2, 4, 6):
            if run(f"pendulum {name}", pendula(1, kp), degree) > args.budget:
                print(f"| pendulum {name}: degree > {degree} skipped (budget) |||||||")
                break
    for k in range(2, args.max_k + 1):
        if run(f"{k} coupled pendula, kp = 20", pendula(k, sp.Integer(20)), 2) > args.budget:
            print(f"| coupled pendula: k > {k} skipped (budget) |||||||")
            break


if __name__ == "__main__":
    main()
