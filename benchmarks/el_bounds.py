"""Sound EL bounds: value, best sampled value, gap, boxes and time per bound (not part of the tests).

Run: PYTHONPATH=. python benchmarks/el_bounds.py specs/pelican-pid.toml [more specs ...]
"""

import sys
import time

from nlverify.pipeline import load_spec
from nlverify.theory.euler_lagrange.bounds import el_bounds


def main(paths):
    print(f"{'spec':34} {'bound':5} {'value':>12} {'sampled':>12} {'gap':>10} {'boxes':>6} {'s':>6}")
    for path in paths:
        model = load_spec(path).model
        for name in ("d_m", "d_M", "k_c", "k_g", "k_v"):
            start = time.perf_counter()
            b = el_bounds(model.plant.structure, model.numeric, (name,))[name]
            took = time.perf_counter() - start
            fmt = (lambda v: f"{v:12.6g}" if v is not None else f"{'-':>12}")
            gap = f"{b.gap:10.3g}" if b.gap is not None else f"{'-':>10}"
            print(f"{path[-34:]:34} {name:5} {fmt(b.value)} {fmt(b.best_sample)} {gap} {b.boxes:6d} {took:6.2f}")


if __name__ == "__main__":
    main(sys.argv[1:] or ["specs/pelican-pid.toml"])
