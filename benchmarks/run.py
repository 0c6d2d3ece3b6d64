"""Run every benchmark in this folder, one after another, and print their tables.

Not part of the test suite. Each script also runs on its own (see its --help); this runner
passes each a modest budget so the whole set finishes in a few minutes on a 2-core machine.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

SUITE = [
    ("feedback linearization", ["bench_feedback_linearization.py", "--max-n", "6"]),
    ("linear systems", ["bench_lti.py"]),
    ("Euler-Lagrange bounds", ["el_bounds.py"]),
    ("interval arithmetic", ["bench_intervals.py"]),
    ("simulation ensembles", ["simulation_ensemble.py"]),
    ("sum-of-squares certificates", ["bench_sos.py", "--budget", "30"]),
    ("sum-of-squares, sin/cos recast", ["bench_sos_trig.py", "--budget", "30"]),
    ("tracking error dynamics", ["bench_tracking.py"]),
    ("start-up of a trivial check", ["bench_startup.py"]),
    ("make run, per design", ["bench_make_run.py"]),
]


def main() -> int:
    failed = 0
    for title, argv in SUITE:
        print(f"\n=== {title} ({' '.join(argv)}) ===", flush=True)
        start = time.perf_counter()
        code = subprocess.call([sys.executable, str(HERE / argv[0]), *argv[1:]], cwd=HERE.parent)
        print(f"--- {title}: exit {code}, {time.perf_counter() - start:.1f} s", flush=True)
        failed += code != 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
