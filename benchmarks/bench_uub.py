"""Proposition 8's ultimate bound: the staged ellipsoid about the rest point against the annulus box
cover, and both against a float simulation of the loop (not part of the tests).

Run:  PYTHONPATH=. python benchmarks/bench_uub.py

For the shipped pendulum (u without u*, friction 0.1 q', |T| <= 0.5, |x(0)| <= 1) it prints eta, the
|e| reach, t1 and CPU seconds of ``prove_uub`` with the ellipsoid path (the default) and with the box
cover alone (the ellipsoid path switched off), and the simulated truth: the rest points for the
constant loads T = -0.5, 0, 0.5 (the friction vanishes at rest).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from scipy.optimize import brentq

from nlverify.budget import Budget
from nlverify.pipeline import load_spec
from nlverify.theory.regions import uub
from nlverify.theory.regions.results import UUBProof

ROOT = Path(__file__).resolve().parents[1]


def _run(model, label: str) -> None:
    cpu = time.process_time()
    proof = uub.prove_uub(model, 1.0, True, Budget(60000, 600_000_000))
    cpu = time.process_time() - cpu
    if not proof.holds:
        print(f"{label:<28} inconclusive in {cpu:.1f} s")
        return
    ev = proof.evidence
    e_box = ev["ultimate_box"].split("], ")[0] + ("]" if "[" in ev["ultimate_box"] else "")
    print(f"{label:<28} eta {proof.eta:8.4g}   {e_box:<34} t1 <= {ev['t1_bound']:.4g} s   {cpu:.1f} s CPU")


def main() -> None:
    spec = load_spec(ROOT / "specs" / "pendulum-pd-observer.toml")
    _run(spec.model, "ellipsoid (staged)")
    saved = uub.prove_uub_ellipsoid
    uub.prove_uub_ellipsoid = lambda *a, **k: UUBProof(None, ())
    try:
        _run(spec.model, "annulus box cover only")
    finally:
        uub.prove_uub_ellipsoid = saved
    rest = [brentq(lambda e: 30 * e + 9.81 * math.sin(0.785 + e) + T, -1, 1) for T in (-0.5, 0.0, 0.5)]
    print(f"{'simulated truth':<28} eta {max(math.sqrt(2) * abs(e) for e in rest):8.4g}   "
          f"e in [{min(rest):.4g}, {max(rest):.4g}] (rest points, T = -0.5, 0, 0.5)")


if __name__ == "__main__":
    main()
