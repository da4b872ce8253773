#!/usr/bin/env python3
"""Compare gungraun's instruction counts with the committed baselines.

Reads `cargo bench -p vd-benches --bench instructions` output on stdin, writes the measured counts
to target/instructions.json, and fails (exit 1) if any benchmark regressed by more than the
tolerance in benches/instructions.json (or is missing). Instruction counts are deterministic for a
given toolchain, so this is a regression guard, not a timing test.
"""

import json
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
BASELINE = ROOT / "benches" / "instructions.json"
MEASURED = ROOT / "target" / "instructions.json"


def parse(text: str) -> dict[str, int]:
    counts: dict[str, int] = {}
    name = None
    for line in text.splitlines():
        m = re.match(r"^\S+::\S+::(\w+)\s", line)
        if m:
            name = m.group(1)
            continue
        m = re.match(r"^\s+Instructions:\s+([0-9]+)\|", line)
        if m and name:
            counts[name] = int(m.group(1))
            name = None
    return counts


def main() -> int:
    measured = parse(sys.stdin.read())
    MEASURED.parent.mkdir(exist_ok=True)
    MEASURED.write_text(json.dumps(measured, indent=2) + "\n")
    baseline = json.loads(BASELINE.read_text())
    tolerance = baseline["tolerance"]
    failed = False
    for name, base in baseline["instructions"].items():
        got = measured.get(name)
        if got is None:
            print(f"instructions: {name}: not measured", file=sys.stderr)
            failed = True
            continue
        change = (got - base) / base
        status = "ok"
        if change > tolerance:
            status = f"REGRESSED (> {tolerance:.0%})"
            failed = True
        print(f"instructions: {name:24} {got:6d} (baseline {base:6d}, {change:+.1%}) {status}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
