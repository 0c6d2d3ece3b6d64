"""`make run` in CPU seconds: the whole run, and the designs that cost the most.

Run: python benchmarks/bench_make_run.py [--specs specs/] [--top 10] [--no-total]

Not a test (nothing here asserts a time). Two measurements, one after the other:

1. ``nlverify check SPECS --report <temporary folder>`` in a child process, exactly what
   ``make run`` runs: its user + sys CPU time (start-up and imports included) and wall time.
2. In this process, each design on its own: ``verify_file`` with the report's model document, then
   ``write_reports`` for that design alone (figures, HTML, Markdown), timed with
   ``time.process_time``. The top designs by CPU seconds are listed with their check / report
   split and their slowest claims (each claim's check timed in CPU seconds too: the JSON's
   ``seconds`` are wall time, which a loaded machine inflates).

CPU time on a shared machine still varies with its load (caches, frequency): compare runs made
back to back.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def whole_run(specs: Path) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of ``nlverify check specs --report tmp`` in a child process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as out:
        done = subprocess.run([sys.executable, "-m", "nlverify", "check", str(specs), "--report", out],
                              cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=False)
    wall = time.perf_counter() - start
    if done.returncode not in (0, 1):  # 1: some claim does not pass, still a full run
        print(done.stderr, file=sys.stderr)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def per_design(specs: Path) -> list[dict]:
    """Each design checked and reported on its own, in CPU seconds."""
    import nlverify.pipeline as pipeline
    from nlverify.report.document import describe_model
    from nlverify.report.index import write_reports
    from nlverify.results import Report

    claim_cpu: dict[str, float] = {}
    check_claim = pipeline.check_claim

    def timed_check(spec, claim, **options):  # the pipeline's own check, with its CPU time noted
        start = time.process_time()
        try:
            return check_claim(spec, claim, **options)
        finally:
            claim_cpu[claim.id] = time.process_time() - start

    pipeline.check_claim = timed_check
    rows = []
    try:
        with tempfile.TemporaryDirectory() as out:
            for path in pipeline.collect_spec_files([specs]):
                claim_cpu.clear()
                start = time.process_time()
                design = pipeline.verify_file(path, describe=describe_model)
                checked = time.process_time()
                write_reports(Report(version="bench", designs=(design,)), Path(out), "bench")
                done = time.process_time()
                claims = sorted(((claim_cpu.get(c.id, 0.0), c.id, c.kind) for c in design.claims), reverse=True)
                rows.append({"file": str(path), "check": checked - start, "report": done - checked,
                             "claims": claims[:3]})
    finally:
        pipeline.check_claim = check_claim
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--specs", type=Path, default=ROOT / "specs")
    parser.add_argument("--top", type=int, default=10)
    parser.add_argument("--no-total", action="store_true", help="skip the whole run in a child process")
    args = parser.parse_args()

    if not args.no_total:
        cpu, wall = whole_run(args.specs)
        print(f"nlverify check {args.specs.name}/ --report DIR: {cpu:.1f} s CPU (user + sys), {wall:.1f} s wall")

    start = time.process_time()
    import nlverify.pipeline  # noqa: F401  (imported once, outside the designs' times)
    import nlverify.report.index  # noqa: F401
    imports = time.process_time() - start
    rows = per_design(args.specs)
    total = sum(r["check"] + r["report"] for r in rows)
    print(f"in one process: imports {imports:.1f} s, {len(rows)} designs {total:.1f} s CPU "
          f"(check {sum(r['check'] for r in rows):.1f} s, report {sum(r['report'] for r in rows):.1f} s)")
    print(f"\ntop {args.top} designs by CPU seconds:")
    print(f"{'CPU s':>7} {'check':>6} {'report':>6}  design  (slowest claims, CPU s)")
    for r in sorted(rows, key=lambda r: -(r["check"] + r["report"]))[:args.top]:
        slow = ", ".join(f"{cid} ({kind}) {s:.2f}" for s, cid, kind in r["claims"])
        print(f"{r['check'] + r['report']:7.2f} {r['check']:6.2f} {r['report']:6.2f}  {Path(r['file']).stem}  ({slow})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
