"""Ensemble simulation: 200 runs of a 4-state loop over 20 s, together vs one at a time.

Run: PYTHONPATH=. python benchmarks/simulation_ensemble.py
The flexible joint of Eq. (27) (k/I = k/J = 10, mgl/I = 10) under a stabilizing linear feedback;
a high-gain variant makes the loop stiff, which the ensemble sends to BDF with the sparse analytic
Jacobian. "one at a time" integrates each run by itself with the same generated right-hand side (10 runs
timed and scaled, to keep the benchmark short on a shared machine).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from nlverify.simulate import compile_field, integrate
from nlverify.pipeline import load_spec

SPEC = """
[design]
name = "fj-bench"

[parameters]
gain = {gain}

[plant]
kind = "control_affine"
states = ["x1", "x2", "x3", "x4"]
inputs = ["u"]
f = ["x2", "-10*sin(x1) - 10*(x1 - x3)", "x4", "10*(x1 - x3)"]
g = [["0"], ["0"], ["0"], ["1"]]

[controller]
kind = "static"
u = ["-gain*(3*x3 + 1.2*x4) - 4*x2"]

[[claims]]
id = "sim"
kind = "simulation"
expect = "converges"
t_final = 20.0
initial = [[0.1, 0, 0, 0]]
"""


def bench(gain: float, runs: int = 200) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fj.toml"
        path.write_text(SPEC.format(gain=gain))
        model = load_spec(path).model
    field = compile_field(model)
    rng = np.random.default_rng(1)
    x0 = rng.uniform(-1, 1, (runs, 4))
    P = np.zeros((0, runs))
    start = time.perf_counter()
    ens = integrate(field, x0, P, np.zeros(4), 20.0)
    together = time.perf_counter() - start
    sample = 10  # one at a time is slow: time 10 runs and scale to all of them
    start = time.perf_counter()
    for k in range(sample):
        solve_ivp(lambda t, y: field.rhs(t, y[:, None], np.zeros((0, 1)))[:, 0], (0, 20.0), x0[k],
                  method=ens.method, rtol=1e-7, atol=1e-9,
                  t_eval=ens.t)
    alone = (time.perf_counter() - start) * runs / sample
    print(f"gain {gain:>7g}: stiffness {field.stiffness(20.0):9.3g}, method {ens.method:5s}: "
          f"ensemble {together:6.2f} s ({ens.rhs_calls} rhs calls), one at a time about {alone:6.1f} s (10 timed, scaled to {runs})")


if __name__ == "__main__":
    for gain in (10.0, 10000.0) if len(sys.argv) < 2 else map(float, sys.argv[1:]):
        bench(gain)
