"""Time the start-up of ``nlverify check`` on a trivial spec against importing sympy and flint.

A one-claim LTI spec (is A Hurwitz?) does almost no work, so its wall-clock time is start-up:
the interpreter, the imports and the CLI. sympy and python-flint are what every check needs, so
``python -c "import sympy, flint"`` is the floor; the target is a ratio of at most 1.5.
Each command runs in a fresh process, the two interleaved; the best of --repeat runs is kept (the
least disturbed by other jobs on the machine). Both run with their bytecode cached, as after an
install (a warm-up run fills a temporary PYTHONPYCACHEPREFIX): an editable checkout under
PYTHONDONTWRITEBYTECODE would otherwise recompile nlverify's sources on every run, and sympy's not.
Run: python benchmarks/bench_startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SPEC = """\
[design]
name = "t"
[plant]
kind = "lti"
A = [[0, 1], [-2, -3]]
B = [[0], [1]]
[[claims]]
id = "h"
kind = "hurwitz"
matrix = "A"
"""


def nlverify_command() -> list[str]:
    """The installed console script next to this interpreter, else the same entry point via -c."""
    script = Path(sys.executable).with_name("nlverify")
    if script.exists():
        return [str(script)]
    found = shutil.which("nlverify")
    return [found] if found else [sys.executable, "-c", "from nlverify.cli import run; run()"]


def run_once(argv: list[str], cwd: Path, env: dict[str, str]) -> float:
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()}")
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per command; the best is kept")
    args = parser.parse_args()
    floor_argv = [sys.executable, "-c", "import sympy, flint"]
    check_argv = [*nlverify_command(), "check", "t.toml"]
    floor = check = float("inf")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "t.toml").write_text(SPEC, encoding="utf-8")
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = str(folder / "pycache")
        for argv in (floor_argv, check_argv):  # warm-up: writes the bytecode
            run_once(argv, folder, env)
        for _ in range(args.repeat):  # interleaved, so a burst of load on the machine hits both
            floor = min(floor, run_once(floor_argv, folder, env))
            check = min(check, run_once(check_argv, folder, env))
    rows = [("python -c \"import sympy, flint\"", floor), ("nlverify check t.toml", check)]
    print(f"{'command':<34} {'best of ' + str(args.repeat):>10}")
    for label, seconds in rows:
        print(f"{label:<34} {seconds:>8.2f} s")
    print(f"ratio {check / floor:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
