"""Timing of the feedback-linearization check: Example 1 and a chain of N coupled flexible joints.

Not part of the test suite. Run from the repository root:

    PYTHONPATH=. python benchmarks/bench_feedback_linearization.py [--max-n 6] [--profile N]

The chain: N links, each driven through a flexible joint by its own motor (Example 1 repeated),
neighbouring links coupled by a nonlinear spring c*sin(q_i - q_(i+1)). State dimension 4N, N
inputs; outputs the link angles (vector relative degree (4, ..., 4), decoupling matrix diagonal
k/(I J)). Timed: the conditions alone (G_0..G_(4N-1) ranks and involutivity), the full check
(conditions + z, alpha, beta + Brunovsky proof) with the link angles as outputs, the full check
constructing the outputs itself, and the decoupling matrix (input_output_linearizable).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import sys
import time
from pathlib import Path

import sympy as sp
from sympy.core.cache import clear_cache

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from nlverify.symbols.names import symbol
from nlverify.theory.feedback_linearization.lie import _lie_derivative  # noqa: E402
from nlverify.theory.feedback_linearization.conditions import (  # noqa: E402
    AffineSystem,
    feedback_linearization,
    io_linearization,
)

ROOT = Path(__file__).resolve().parent.parent
I, J, m, g0, l, k, c = (symbol(s) for s in ("I", "J", "m", "g0", "l", "k", "c"))
VALUES = {I: 1, J: 1, m: 1, g0: sp.Rational(981, 100), l: 1, k: 100, c: 10}


def chain(N: int) -> tuple[AffineSystem, list[sp.Expr]]:
    """N coupled flexible joints: x = (q_i, dq_i, th_i, dth_i) per joint i."""
    q = [symbol(f"q{i}") for i in range(1, N + 1)]
    dq = [symbol(f"dq{i}") for i in range(1, N + 1)]
    th = [symbol(f"th{i}") for i in range(1, N + 1)]
    dth = [symbol(f"dth{i}") for i in range(1, N + 1)]
    states, f = [], []
    G = sp.zeros(4 * N, N)
    for i in range(N):
        coupling = sp.Integer(0)
        if i > 0:
            coupling += c * sp.sin(q[i] - q[i - 1])
        if i < N - 1:
            coupling += c * sp.sin(q[i] - q[i + 1])
        states += [q[i], dq[i], th[i], dth[i]]
        f += [dq[i], -(m * g0 * l / I) * sp.sin(q[i]) - (k / I) * (q[i] - th[i]) - coupling / I,
              dth[i], (k / J) * (q[i] - th[i])]
        G[4 * i + 3, i] = 1 / J
    system = AffineSystem(tuple(states), sp.ImmutableMatrix(f), sp.ImmutableMatrix(G),
                          tuple(0 for _ in states), VALUES)
    return system, q


def timed(fn):
    _lie_derivative.cache_clear()  # each timing starts cold: no Lie derivative reused across rows,
    clear_cache()                  # and no sympy-cached expand/cancel result either
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def example_1() -> None:
    from nlverify.pipeline import verify_spec
    from nlverify.pipeline import load_spec

    spec = load_spec(ROOT / "specs" / "flexible-joint.toml")
    claim = [c_ for c_ in spec.claims if c_.kind == "feedback_linearizable"]
    from nlverify.pipeline import check_claim

    t, result = timed(lambda: check_claim(spec, claim[0]))
    print(f"Example 1 (specs/flexible-joint.toml), feedback_linearizable claim incl. evidence: "
          f"{t:.3f} s -> {result.status.label}")
    t, _ = timed(lambda: verify_spec(spec))
    print(f"Example 1, all three claims of the spec: {t:.3f} s")


def run_chain(max_n: int) -> None:
    print()
    print(f"{'N':>2} {'states':>6} {'inputs':>6} {'conditions':>11} {'full, y=q':>10} "
          f"{'full, built':>11} {'decoupling':>10}  result")
    for N in range(1, max_n + 1):
        system, q = chain(N)
        t_cond, r0 = timed(lambda: feedback_linearization(system, construct=False))
        t_full, r1 = timed(lambda: feedback_linearization(system, q))
        t_built, r2 = timed(lambda: feedback_linearization(system))
        t_io, io_ = timed(lambda: io_linearization(system, q))
        ok = (r0.holds, r1.brunovsky, r2.brunovsky, io_.holds, io_.vector == (4,) * N)
        print(f"{N:>2} {4 * N:>6} {N:>6} {t_cond:>10.3f}s {t_full:>9.3f}s {t_built:>10.3f}s {t_io:>9.3f}s  "
              f"{'ok' if all(ok) else ok}")


def profile(N: int) -> None:
    system, q = chain(N)
    prof = cProfile.Profile()
    prof.enable()
    feedback_linearization(system, q)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(25)
    print(f"\nprofile of the full check, N = {N} (cumulative, top 25):")
    print(buf.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-n", type=int, default=6)
    parser.add_argument("--profile", type=int, default=0, help="profile the full check at this N")
    args = parser.parse_args()
    example_1()
    run_chain(args.max_n)
    if args.profile:
        profile(args.profile)


if __name__ == "__main__":
    main()
