#!/usr/bin/env python3
"""Compare instruction counts with the committed baselines in benches/instructions.json.

Two kinds of counts, both from callgrind and deterministic for a given toolchain (a regression
guard, not a timing test):

* the control ticks: reads `cargo bench -p vd-benches --bench instructions` (gungraun) output on
  stdin;
* with `--flights VD_SIM`: whole short flights, the whole `VD_SIM run ...` process (every thread)
  under `valgrind --tool=callgrind`, for each command line of the baseline's `flights` section
  (`args`; `{dir}` is a fresh temporary directory, into which the optional `files` — a map of file
  name to text, e.g. a small `--config` TOML — are written first).

Writes the measured counts to target/instructions.json (or target/flight_instructions.json) and
fails (exit 1) if any count rose by more than the baseline's tolerance (or is missing).
"""

import argparse
import json
import pathlib
import re
import subprocess
import sys
import tempfile
from collections.abc import Iterator

ROOT = pathlib.Path(__file__).resolve().parent.parent
BASELINE = ROOT / "benches" / "instructions.json"
MEASURED = ROOT / "target" / "instructions.json"
MEASURED_FLIGHTS = ROOT / "target" / "flight_instructions.json"


def parse(text: str) -> dict[str, int]:
    """The `Instructions:` count of every gungraun benchmark in `text`, by benchmark name."""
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


def parse_callgrind_total(stderr: str) -> int:
    """The total instruction count (`Collected : N`, every thread) of a callgrind run."""
    m = re.search(r"^==\d+== Collected : ([0-9]+)$", stderr, re.MULTILINE)
    if m is None:
        raise ValueError("no `Collected :` line in valgrind's output")
    return int(m.group(1))


def measure_flight(
    vd_sim: pathlib.Path, args: list[str], work: pathlib.Path, files: dict[str, str] | None = None
) -> int:
    """Instructions of `vd_sim *args` under callgrind; `{dir}` in an argument becomes `work`, into
    which each of `files` (name -> text) is written first."""
    for name, text in (files or {}).items():
        (work / name).write_text(text)
    argv = [a.replace("{dir}", str(work)) for a in args]
    proc = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(vd_sim), *argv],
        cwd=work,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"`vd-sim {' '.join(argv)}` failed: {proc.stderr[-2000:]}")
    return parse_callgrind_total(proc.stderr)


def measured_entries(
    kind: str, expected: dict[str, int], measured: dict[str, int], missing: list[str]
) -> Iterator[tuple[str, int, int]]:
    """`(name, expected, measured)` of each entry of `expected` that was measured, in order; one
    that was not is printed (`kind: name: not measured`, stderr) and appended to `missing`."""
    for name, want in expected.items():
        got = measured.get(name)
        if got is None:
            print(f"{kind}: {name}: not measured", file=sys.stderr)
            missing.append(name)
            continue
        yield name, want, got


def compare(baseline: dict[str, int], measured: dict[str, int], tolerance: float) -> bool:
    """Prints one line per baseline entry; `True` if every one is measured and within tolerance."""
    ok = True
    missing: list[str] = []
    for name, base, got in measured_entries("instructions", baseline, measured, missing):
        change = (got - base) / base
        status = "ok"
        if change > tolerance:
            status = f"REGRESSED (> {tolerance:.0%})"
            ok = False
        print(f"instructions: {name:24} {got:11d} (baseline {base:11d}, {change:+.1%}) {status}")
    return ok and not missing


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--flights",
        type=pathlib.Path,
        metavar="VD_SIM",
        help="measure the whole-flight counts with this vd-sim binary (release build)",
    )
    opts = ap.parse_args()
    config = json.loads(BASELINE.read_text())
    tolerance = float(config["tolerance"])
    if opts.flights is None:
        measured = parse(sys.stdin.read())
        baseline: dict[str, int] = config["instructions"]
        out = MEASURED
    else:
        flights: dict[str, dict[str, object]] = config["flights"]
        measured = {}
        baseline = {}
        for name, entry in flights.items():
            args = entry["args"]
            count = entry["instructions"]
            if not (isinstance(args, list) and all(isinstance(a, str) for a in args)):
                raise ValueError(f"flights.{name}.args: expected a list of strings, got {args!r}")
            if not isinstance(count, int):
                raise ValueError(f"flights.{name}.instructions: expected an integer, got {count!r}")
            files = entry.get("files", {})
            if not (
                isinstance(files, dict)
                and all(
                    isinstance(k, str) and isinstance(v, str) and pathlib.Path(k).name == k
                    for k, v in files.items()
                )
            ):
                raise ValueError(
                    f"flights.{name}.files: expected a map of plain file names to text, "
                    f"got {files!r}"
                )
            with tempfile.TemporaryDirectory(prefix="vd-flight-") as work:
                measured[name] = measure_flight(
                    opts.flights.resolve(), args, pathlib.Path(work), files
                )
            baseline[name] = count
        out = MEASURED_FLIGHTS
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(measured, indent=2) + "\n")
    return 0 if compare(baseline, measured, tolerance) else 1


if __name__ == "__main__":
    sys.exit(main())
