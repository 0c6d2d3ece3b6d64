"""Regional certificates of the output-feedback loops (pd_observer, pi2d): CPU seconds per phase of
``theory.regions.prove_regional`` and of the whole proof (not part of the tests).

Run:  PYTHONPATH=. python benchmarks/bench_regions.py [--before OLD_TREE]

``--before OLD_TREE`` also times the whole ``prove_regional`` of an unpacked older nlverify
(``mkdir /tmp/old && git archive c3f79f2 | tar -x -C /tmp/old``) in a subprocess, on the same
loops and regions (with a 20 s budget, the claim's default). Seconds are CPU seconds of the process
(``time.process_time``): on the shared 2-core machine the wall clock moves with the load.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = [
    ("pelican-pi2d", "box", (0.2, 0.2, 4, 12, 16, 12, 1.5, 1.5)),
    ("pelican-pi2d", "ball", (0.05,)),
    ("pelican-pi2d", "ball", (8.0,)),
    ("pelican-pd-observer", "ball", (0.1,)),
    ("pendulum-pi2d", "ball", (1.0,)),
]


def whole(name: str, kind: str, size) -> dict:
    import inspect

    from nlverify.interval.boxes import Region
    from nlverify.pipeline import load_spec

    try:
        from nlverify.theory.regions import prove_regional
    except ImportError:  # an older tree (--before), before the regions package was split by job
        from nlverify.theory.regions.energy_regions import prove_regional

    spec = load_spec(ROOT / "specs" / f"{name}.toml")
    t = time.process_time()
    if "budget" in inspect.signature(prove_regional).parameters:  # work budgets (this tree)
        from nlverify.budget import Budget

        proof = prove_regional(spec.model, Region(kind, tuple(size)), Budget(20000, 200_000_000))
    else:  # an older tree (--before): its time budget
        proof = prove_regional(spec.model, Region(kind, tuple(size)), seconds=20)
    return {"holds": proof.holds, "cpu_s": round(time.process_time() - t, 2), "boxes": proof.boxes,
            "method": proof.evidence.get("method", "")}


def phases(name: str, kind: str, size) -> dict:
    """The quadratic-part path step by step (the same calls as prove_regional)."""
    import numpy as np
    import sympy as sp

    from nlverify.interval.boxes import Region
    from nlverify.pipeline import load_spec
    from nlverify.theory.regions.coordinates import article_coordinates, jacobian_at_zero, transformed_field
    from nlverify.theory.regions.quadratic_part import FieldHessians, QuadraticPart, quadratic_part_weights
    from nlverify.theory.regions.quadratic_v import hurwitz_or_refuse, level_inside, quadratic_v

    out: dict = {}
    spec = load_spec(ROOT / "specs" / f"{name}.toml")
    region = Region(kind, tuple(size))

    def tic(label, t0):
        out[label] = round(time.process_time() - t0, 3)

    t = time.process_time()
    coords = article_coordinates(spec.model)
    F = transformed_field(spec.model, coords)
    A = jacobian_at_zero(F, coords.xi)
    why = hurwitz_or_refuse(A)
    tic("field, Jacobian, Hurwitz", t)
    t = time.process_time()
    H = FieldHessians(coords.xi, F)
    H0 = H.at_zero()
    tic("compile field Hessians", t)
    t = time.process_time()
    w, est = quadratic_part_weights(np.array(A.evalf(30), dtype=float), H0, region)
    tic("weight screen (floats)", t)
    t = time.process_time()
    Q = quadratic_v(A, coords.xi, w, why)
    c = level_inside(region, Q.P, Q.mu_min)
    tic("rational P, LDL', level", t)
    t = time.process_time()
    qp = QuadraticPart(H, sp.Matrix(Q.P), A)
    tic("W, sqrt(P_jj) balls", t)
    t = time.process_time()
    res = qp.prove(c)
    tic("proof (Hessians on the hull, |H|, LDL')", t)
    out["holds (first weights)"] = res.holds
    out["level / hint"] = f"{float(c):.3g} / {res.level_max:.3g}"
    return out


def main() -> None:
    before = sys.argv[sys.argv.index("--before") + 1] if "--before" in sys.argv else None
    for name, kind, size in CASES:
        print(f"{name}, {kind} {list(size)}")
        print("  now:   ", whole(name, kind, size))
        print("  phases:", phases(name, kind, size))
        if before:
            code = (f"import json, sys; sys.path.append({str(ROOT)!r}); "
                    "from benchmarks.bench_regions import whole; "
                    f"print(json.dumps(whole({name!r}, {kind!r}, {list(size)!r})))")
            run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 env={"PYTHONPATH": before}, cwd=before, timeout=600)
            print("  before:", json.loads(run.stdout.strip().splitlines()[-1]) if run.returncode == 0 else run.stderr[-300:])


if __name__ == "__main__":
    main()
