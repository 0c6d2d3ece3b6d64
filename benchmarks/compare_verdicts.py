"""Compare two ``nlverify check --format json`` documents: every claim's status and summary.

Run: python benchmarks/compare_verdicts.py before.json after.json [--evidence]

A speed-up must not move a verdict. This lists every design or claim that appears in only one
document, and every claim whose status or summary differs ("seconds" is ignored: it is a
timing). With --evidence it also lists the evidence keys whose values differ, for reading only:
evidence may legitimately change form (a tidier fraction, another integrator's last digits).
Exit code 1 when a status differs or a claim is missing, 0 otherwise.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def _claims(document: dict) -> dict[tuple[str, str], dict]:
    out = {}
    for design in document["designs"]:
        key = design.get("file") or design.get("name")
        out[(key, "")] = {"status": design.get("status"), "summary": design.get("error", "")}
        for claim in design.get("claims", []):
            out[(key, claim["id"])] = claim
    return out


def _changed_evidence(a: dict, b: dict) -> list[str]:
    ea, eb = a.get("evidence", {}), b.get("evidence", {})
    return sorted(k for k in set(ea) | set(eb) if ea.get(k) != eb.get(k))


def main(argv: list[str]) -> int:
    paths = [a for a in argv if not a.startswith("--")]
    if len(paths) != 2:
        print(__doc__)
        return 2
    before, after = (_claims(json.loads(Path(p).read_text(encoding="utf-8"))) for p in paths)
    status_changes = summary_changes = 0
    for key in sorted(set(before) | set(after)):
        where = f"{key[0]}:{key[1]}" if key[1] else key[0]
        if key not in before or key not in after:
            print(f"only in {'after' if key in after else 'before'}: {where}")
            status_changes += 1
            continue
        a, b = before[key], after[key]
        if a["status"] != b["status"]:
            print(f"STATUS {where}: {a['status']} -> {b['status']}")
            status_changes += 1
        if a.get("summary") != b.get("summary"):
            print(f"summary {where}:\n  - {a.get('summary')}\n  + {b.get('summary')}")
            summary_changes += 1
        if "--evidence" in argv and key[1]:
            keys = _changed_evidence(a, b)
            if keys:
                print(f"evidence {where}: {', '.join(keys)}")
    print(f"{len(after)} entries compared: {status_changes} status changes, {summary_changes} summary changes")
    return 1 if status_changes else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
