"""Interval (arb) evaluation speed: evaluations per second, boxes and seconds of the smooth-LAS proofs
and of the EL bounds (not part of the tests).

Run:  PYTHONPATH=. python benchmarks/bench_intervals.py [--before OLD_TREE] [--quick]

``--before OLD_TREE`` runs the same measurements a second time with ``PYTHONPATH=OLD_TREE`` (an
unpacked older nlverify, e.g. ``mkdir /tmp/old && git archive 007f346 | tar -x -C /tmp/old``) and
prints the two side by side. Only APIs both versions have are used (``ArbEvaluator(expr, vars)(values)``,
``prove_smooth_las(model, region)``, ``el_bounds``), so the numbers compare like with like.
Rates are for one evaluation on a small box near the equilibrium. Seconds are CPU seconds of this
process (``time.process_time``): on a shared 2-core machine the wall clock moves by a factor 2-3
with the load, CPU time much less.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from fractions import Fraction
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PELICAN_Q0 = ("pelican-pd-gravity, q_d = 0, ball 0.1", "q_d = [0, 0]", "{ ball = 0.1 }")
PELICAN = ("pelican-pd-gravity (shipped q_d), ball 0.3", None, "{ ball = 0.3 }")


def _pelican_spec(tmp: Path, q_d: str | None, region: str) -> Path:
    text = (ROOT / "specs" / "pelican-pd-gravity.toml").read_text().split("[[claims]]")[0]
    if q_d is not None:
        text = text.replace("q_d = [0.785, 1.571]", q_d)
    text += f'[[claims]]\nid = "roa"\nkind = "lyapunov"\nproperty = "LAS"\nmethod = "quadratic"\nregion = {region}\n'
    path = tmp / f"pelican-{abs(hash((q_d, region)))}.toml"
    path.write_text(text)
    return path


def _rate(fn, seconds: float = 1.0) -> float:
    count, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        fn()
        count += 1
    return count / (time.process_time() - start)


def _loop_exprs(model):
    """-V' expanded (what the tree-walking version evaluated) and as the product -2 e'P F(e)."""
    import sympy as sp

    from nlverify.theory.regions import smooth_las as smooth

    states, _, F = smooth._loop(model)
    out = smooth._setup(model)
    P = out[-4]
    e = sp.Matrix(states)
    raw = -2 * (e.T * P * F)[0]
    return states, sp.expand(raw), raw


def measure(quick: bool) -> dict:
    """Everything, with whatever nlverify is on the path; a dict of named numbers."""
    import sympy as sp
    from flint import arb

    from nlverify.certify.conditions import Region
    from nlverify.theory.regions.smooth_las import prove_smooth_las
    from nlverify.pipeline import load_spec
    from nlverify.interval import balls
    from nlverify.theory.euler_lagrange.bounds import el_bounds

    res: dict = {}
    tmp = Path(tempfile.mkdtemp())
    cases = [("pendulum-pd, ball 0.5", ROOT / "specs" / "pendulum-pd.toml", Region(ball=Fraction(1, 2)))]
    for name, q_d, region in (PELICAN_Q0, PELICAN):
        r = Fraction(region.split("=")[1].strip(" }"))
        cases.append((name, _pelican_spec(tmp, q_d, region), Region(ball=r)))
    for name, path, region in cases:
        model = load_spec(path).model
        try:
            states, expanded, raw = _loop_exprs(model)
        except Exception as exc:  # the older version refuses the shipped q_d (irrational Jacobian)
            states, expanded, raw = None, None, None
            res[f"{name}|note"] = f"setup: {exc}"
        if states is not None:
            box = {s: arb(0.01 * (i + 1)).union(arb(0.02 * (i + 1))) for i, s in enumerate(states)}
            ev = balls.ArbEvaluator(expanded, states)
            res[f"{name}|-V' evals/s (expanded)"] = _rate(lambda: ev(box), 0.5)
            ev_raw = balls.ArbEvaluator(raw, states)
            res[f"{name}|-V' evals/s (product form)"] = _rate(lambda: ev_raw(box), 0.5)
            if not quick or len(states) <= 2:
                H = sp.hessian(expanded, states)
                entries = [balls.ArbEvaluator(H[i, j], states) for i in range(len(states)) for j in range(i, len(states))]
                res[f"{name}|Hessian evals/s (entry by entry)"] = _rate(lambda: [h(box) for h in entries], 0.5)
            if hasattr(balls, "TaylorArbEvaluator"):
                start = time.process_time()
                tay = balls.TaylorArbEvaluator(raw, states, order=2)
                res[f"{name}|Hessian compile s (compiled AD)"] = time.process_time() - start
                inputs = [box[s] for s in states]
                res[f"{name}|Hessian evals/s (compiled AD)"] = _rate(lambda: tay.at(inputs), 0.5)
        start = time.process_time()
        proof = prove_smooth_las(model, region)
        res[f"{name}|LAS seconds"] = time.process_time() - start
        res[f"{name}|LAS holds"] = proof.holds
        method = proof.evidence.get("method", "")
        res[f"{name}|LAS boxes"] = int(method.split(" over ")[1].split()[0]) if " over " in method else None
        if proof.holds is not True:
            res[f"{name}|LAS reason"] = proof.reason[:90]
    if not quick:
        model = load_spec(ROOT / "specs" / "pelican-pid.toml").model
        for bound in ("d_m", "d_M", "k_c", "k_g", "k_v"):
            start = time.process_time()
            b = el_bounds(model.plant.structure, model.numeric, (bound,))[bound]
            res[f"EL bound {bound} (pelican-pid)|seconds"] = time.process_time() - start
            res[f"EL bound {bound} (pelican-pid)|boxes"] = b.boxes
            res[f"EL bound {bound} (pelican-pid)|value"] = b.value
    return res


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


def main(argv: list[str]) -> None:
    quick = "--quick" in argv
    if "--child" in argv:
        print(json.dumps(measure(quick)))
        return
    before = None
    if "--before" in argv:
        tree = argv[argv.index("--before") + 1]
        env = dict(os.environ, PYTHONPATH=tree)
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child"] + (["--quick"] if quick else []),
                             env=env, cwd=tree, capture_output=True, text=True, check=True)
        before = json.loads(out.stdout.strip().splitlines()[-1])
    after = measure(quick)
    keys = list(after) + [k for k in (before or {}) if k not in after]
    width = max(len(k) for k in keys) + 2
    print(f"{'case | quantity':{width}} {'before':>12} {'after':>12}")
    for k in keys:
        print(f"{k:{width}} {_fmt((before or {}).get(k)):>12} {_fmt(after.get(k)):>12}")


if __name__ == "__main__":
    main(sys.argv[1:])
