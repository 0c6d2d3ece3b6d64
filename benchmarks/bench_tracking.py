"""tracking_error: time to prove the exact error dynamics E' = A E, for 1-, 2- and 3-link arms.

Not part of the tests. Run: PYTHONPATH=. python benchmarks/bench_tracking.py
Each row loads a computed-torque spec tracking sinusoids (the 3-link plant is the one of
benchmarks/three-link-pi2d.toml) and times the identity (theory/tracking.error_dynamics), the
decay rate, and the whole claim (including the D(q) > 0 bound).
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path

from nlverify.pipeline import check_claim
from nlverify.pipeline import load_spec
from nlverify.theory.tracking.error_dynamics import decay_rate, error_dynamics, error_symbols

HERE = Path(__file__).resolve().parent
CLAIM = '\n[[claims]]\nid = "track"\nkind = "tracking_error"\n'


def _pendulum() -> str:
    return ('[design]\nname = "p"\n[plant]\nkind = "euler_lagrange"\ncoordinates = ["q"]\n'
            'inertia = [["2"]]\npotential = "9.81*(1 - cos(q))"\ndissipation = [["0.1"]]\n'
            '[controller]\nkind = "computed_torque"\nkp = [16]\nkd = [8]\nq_d = ["sin(t)"]\n' + CLAIM)


def _from(spec: Path, q_d: list[str], kp: str, kd: str) -> str:
    text = spec.read_text()
    text = text[:text.index("[controller]")]
    text = text[:text.index("[[claims]]")] if "[[claims]]" in text else text
    return (text + f'[controller]\nkind = "computed_torque"\nkp = {kp}\nkd = {kd}\n'
            f'q_d = [{", ".join(chr(34) + q + chr(34) for q in q_d)}]\n' + CLAIM)


CASES = [
    ("1-link pendulum", _pendulum),
    ("2-link Pelican", lambda: _from(HERE.parent / "specs/two-link-computed-torque-tracking.toml",
                                     ["pi/4 + (pi/8)*sin(t)", "(pi/6)*cos(2*t)"], "[100, 64]", "[20, 20]")),
    ("3-link arm", lambda: _from(HERE / "three-link-pi2d.toml",
                                 ["0.5*sin(t)", "0.3*cos(2*t)", "0.1*sin(3*t)"], "[100, 100, 100]", "[20, 20, 20]")),
]


def main() -> int:
    print(f"{'case':18} {'n':>2} {'identity s':>10} {'rate s':>7} {'claim s':>8}  status  rate", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name, build in CASES:
            path = Path(tmp) / (re.sub(r"\W+", "-", name) + ".toml")
            path.write_text(build())
            spec = load_spec(path)
            loop, model = spec.model.closed_loop, spec.model
            start = time.perf_counter()
            dyn = error_dynamics(loop, model.numeric, error_symbols(loop, set()))
            t_id = time.perf_counter() - start
            start = time.perf_counter()
            alpha = decay_rate(dyn.A)[0] if dyn.A is not None else None
            t_rate = time.perf_counter() - start
            start = time.perf_counter()
            result = check_claim(spec, spec.claims[0])
            t_claim = time.perf_counter() - start
            print(f"{name:18} {len(loop.states) // 2:2d} {t_id:10.2f} {t_rate:7.2f} {t_claim:8.2f}  "
                  f"{result.status.label:6}  {alpha}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
