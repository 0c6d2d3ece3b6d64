"""SOS benchmark: build / solve / exact-check timings for demo-2, Van der Pol ROA and the chain
x_i' = -x_i + 0.3 (x_{i+1}^3 - x_{i-1}^3), n = 2..10, at V degree 2 and 4 (full SOS with and without
correlative sparsity, SDSOS, DSOS).

    PYTHONPATH=. /work/venv/bin/python benchmarks/bench_sos.py [--max-n 10] [--budget 60]
        [--min-n 2] [--degrees 2,4] [--cones sos+csp,sos,sdsos,dsos] [--symmetry on|off|both] [--no-peer]
    PYTHONPATH=. /work/venv/bin/python benchmarks/bench_sos.py --side-by-side 5,6,7 [--repeat 3]

The sign-symmetry reduction (``certify.symmetry``) is on by default, as in ``nlverify check``;
``--symmetry both`` times every row with and without it (cone column "+sym").

``sumofsquares`` (picos + cvxopt; ``pip install '.[bench]'``) is timed side by side on the global
problems (``benchmarks/peer_sumofsquares.py``: build + solve seconds and its status); its column
reads "n/a" where it is not installed or the problem has no counterpart there (ROA, relaxations).
A size whose previous (smaller) run exceeded ``--budget`` seconds is skipped and reported so.

``--side-by-side`` compares the degree-4 chain (dense SOS, sign symmetry) with the strongest
baseline, ``benchmarks/peer_handwritten.py``: the same program written by hand in cvxpy and solved
once by Clarabel, float answer only. nlverify's total is its whole search (build + every solve +
the exact proof); the hand-written total is construction + cvxpy compile + one solve. Both are
run ``--repeat`` times, interleaved and alternating which goes first (the machine is shared); the
table gives the fastest run of each with its split, and the median totals.
"""

from __future__ import annotations

import argparse
import statistics
import time

import sympy as sp

from nlverify.certify.conditions import Region, Setup
from nlverify.certify.loop import loop_from_field
from nlverify.certify.search import search

from peer_handwritten import solve_handwritten
from peer_sumofsquares import AVAILABLE as PEER, solve_peer


def chain_field(n: int):
    xs = sp.symbols(f"x1:{n + 1}", real=True)
    f = []
    for i in range(n):
        nxt = xs[i + 1] ** 3 if i + 1 < n else 0
        prv = xs[i - 1] ** 3 if i > 0 else 0
        f.append(-xs[i] + sp.Rational(3, 10) * (nxt - prv))
    return xs, f, 1


def demo2_field():
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    return ([x1, x2, x3], [-x1**3 - x1 * x3**2, -x2 - x1**2 * x2,
                           -x3 + 3 * x1**2 * x3 - 3 * x3 / (x3**2 + 1)], x3**2 + 1)


def chain(n: int):
    xs, f, _ = chain_field(n)
    return loop_from_field(xs, f)


def demo2():
    xs, f, _ = demo2_field()
    return loop_from_field(xs, f)


_peer_over_budget: set = set()


def peer(key, field, degree: int, budget: float) -> str:
    """The peer's build + solve time on the same global problem, or why there is none."""
    if not PEER:
        return "n/a (not installed)"
    if key in _peer_over_budget:
        return "skipped (budget)"
    xs, f, den = field
    build, solve, status = solve_peer(xs, f, degree, den)
    if build + solve > budget:
        _peer_over_budget.add(key)
    return f"{build + solve:.2f} s ({status})"


def vdp():
    x1, x2 = sp.symbols("x1 x2", real=True)
    return loop_from_field([x1, x2], [-x2, x1 + (x1**2 - 1) * x2])


REPEAT = 1


def run(name, loop, setup, peer_text="n/a"):
    """One row: the fastest of REPEAT searches (the machine is shared; the minimum is the least noisy)."""
    tag = setup.relaxation + ("+csp" if setup.sparsity != "none" else "") + ("+sym" if setup.symmetry else "")
    best = None
    for _ in range(REPEAT):
        t = time.perf_counter()
        out = search(loop, setup)
        total = time.perf_counter() - t
        if best is None or total < best[0]:
            best = (total, out)
        if total > 5:  # long rows are measured once
            break
    total, out = best
    tm = out.timings
    ok = "proven" if out.found else "not proven"
    print(f"| {name:28} | {tag:9} | {tm.get('build', 0):7.3f} | {tm.get('solve', 0):7.3f} | "
          f"{tm.get('exact', 0):7.3f} | {total:7.3f} | {ok:10} | {peer_text} |", flush=True)
    return total


def side_by_side(ns, repeat: int) -> None:
    """nlverify's degree-4 chain search against the hand-written cvxpy + Clarabel program: the
    fastest run of each (its split), the median total of each, and both ratios."""
    print("| chain n, degree 4 | nlverify build / solve / exact s | SDP solves (iterations) | "
          "hand-written build / solve s | best total s: nlverify / hand-written | ratio | "
          "median total s | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    setup = Setup("GAS", "sos", 4)
    for n in ns:
        loop = chain(n)
        ours, hand = [], []
        for k in range(repeat):  # interleaved, alternating who goes first: load changes hit both
            for who in ((0, 1) if k % 2 == 0 else (1, 0)):
                t = time.perf_counter()
                if who == 0:
                    out = search(loop, setup)
                    ours.append((time.perf_counter() - t, out))
                else:
                    r = solve_handwritten(n)
                    r["total"] = time.perf_counter() - t
                    hand.append(r)
        total, out = min(ours, key=lambda x: x[0])
        best_hand = min(hand, key=lambda r: r["total"])
        med_ours = statistics.median(x[0] for x in ours)
        med_hand = statistics.median(r["total"] for r in hand)
        tm = out.timings
        ok = "proven" if out.found else "NOT proven"
        print(f"| {n} ({ok}) | {tm.get('build', 0):.3f} / {tm.get('solve', 0):.3f} / {tm.get('exact', 0):.3f} | "
              f"{out.solves} ({out.iterations}) | {best_hand['build']:.3f} / {best_hand['solve']:.3f} "
              f"({best_hand['status']}, {best_hand['iterations']} it.) | {total:.3f} / {best_hand['total']:.3f} | "
              f"{total / best_hand['total']:.2f}x | {med_ours:.3f} / {med_hand:.3f} | {med_ours / med_hand:.2f}x |",
              flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-n", type=int, default=10)
    ap.add_argument("--min-n", type=int, default=2)
    ap.add_argument("--budget", type=float, default=60.0)
    ap.add_argument("--degrees", default="2,4")
    ap.add_argument("--cones", default="sos+csp,sos,sdsos,dsos")
    ap.add_argument("--symmetry", choices=("on", "off", "both"), default="on")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--no-small", action="store_true", help="skip demo-2 and Van der Pol")
    ap.add_argument("--repeat", type=int, default=3, help="rows under 5 s: the fastest of this many runs")
    ap.add_argument("--side-by-side", default=None, metavar="N,N,...",
                    help="only the chain against the hand-written cvxpy + Clarabel program, at these n")
    args = ap.parse_args()
    global REPEAT
    REPEAT = max(1, args.repeat)
    search(chain(2), Setup("GAS", "sos", 2))  # warm-up: imports and first-call costs are not timed
    if args.side_by_side:
        solve_handwritten(2)  # the same warm-up for cvxpy
        side_by_side([int(n) for n in args.side_by_side.split(",")], REPEAT)
        return
    syms = {"on": (True,), "off": (False,), "both": (True, False)}[args.symmetry]
    cones = [(c.split("+")[0], "correlative" if c.endswith("+csp") else "none") for c in args.cones.split(",")]
    global PEER
    if args.no_peer:
        PEER = False
    print("| problem | cone (+csp: correlative sparsity, +sym: sign symmetry) | build s | solve s | exact s "
          "| total s | result | sumofsquares |")
    print("|---|---|---|---|---|---|---|---|")
    if not args.no_small:
        for sym in syms:
            run("demo-2 GAS deg 2", demo2(), Setup("GAS", "sos", 2, symmetry=sym),
                peer("demo2", demo2_field(), 2, args.budget) if sym == syms[0] else "(above)")
        for sym in syms:
            run("van der Pol ROA (quadratic)", vdp(), Setup("LAS", "quadratic", 2, region=Region(estimate=True),
                                                            symmetry=sym))
    for degree in map(int, args.degrees.split(",")):
        for relax, sparsity in cones:
            if degree == 2 and relax != "sos":
                continue
            for sym in syms:
                for n in range(args.min_n, args.max_n + 1):
                    setup = Setup("GAS", "sos", degree, relax, sparsity=sparsity, symmetry=sym)
                    peer_text = "n/a"
                    if relax == "sos" and sparsity == "none":
                        peer_text = (peer(("chain", degree), chain_field(n), degree, args.budget)
                                     if sym == syms[0] else "(above)")
                    total = run(f"chain n={n} deg {degree}", chain(n), setup, peer_text)
                    if total > args.budget and n < args.max_n:
                        print(f"| chain deg {degree} {relax} {sparsity} sym={sym}: n > {n} skipped "
                              f"(n = {n} took {total:.0f} s) |||||||")
                        break


if __name__ == "__main__":
    main()
