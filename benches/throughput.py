"""Wall-clock throughput of whole flights: the figures of docs/PERFORMANCE.md that criterion does
not give directly. Measures, on the 300 s paper flight (plant 1 kHz RK4, controller 500/100 Hz):

1. the Rust runner, one thread, no log (the flight's own ``wall_time``, from ``vd-sim run``);
2. the same flight with its MCAP log at 100 Hz (whole ``vd-sim run --mcap`` process);
3. the parallel speed-up of ``vdrone.simulate_many`` with 2 workers over 1 (same 8 flights);
4. the overhead of ``vdrone.simulate`` over the Rust runner *for the same call*: the Python call's
   wall time against the ``wall_time`` the Rust runner measured inside it.

Nothing here is asserted: wall-clock time depends on the machine and its load. Run it on a quiet
machine after ``cargo build --release -p vd-sim`` and ``pip install .``::

    python benches/throughput.py [--repeats 7] [--vd-sim target/release/vd-sim]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FLIGHT_S = 300.0


def _median_min(xs: list[float]) -> tuple[float, float]:
    return statistics.median(xs), min(xs)


def rust_runner(vd_sim: Path, repeats: int) -> tuple[list[float], list[float]]:
    """Runner wall time without a log, and whole-process wall time with the MCAP log."""
    no_log, with_mcap = [], []
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "flight.mcap"
        for _ in range(repeats):
            out = subprocess.run(
                [str(vd_sim), "run", "--controller", "vdo", "--json"],
                check=True, capture_output=True, text=True,
            ).stdout
            no_log.append(json.loads(out)["runs"][0]["wall_time_s"])
            t0 = time.perf_counter()
            subprocess.run(
                [str(vd_sim), "run", "--controller", "vdo", "--json", "--mcap", str(log)],
                check=True, capture_output=True,
            )
            with_mcap.append(time.perf_counter() - t0)
            log.unlink()
    return no_log, with_mcap


def parallel_speedup(repeats: int) -> tuple[float, float]:
    """Median wall time of 8 flights with 1 and with 2 workers."""
    import vdrone

    configs = [vdrone.preset("paper") for _ in range(8)]
    one, two = [], []
    for _ in range(max(1, repeats // 2)):
        t0 = time.perf_counter()
        vdrone.simulate_many(configs, workers=1)
        one.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        vdrone.simulate_many(configs, workers=2)
        two.append(time.perf_counter() - t0)
    return statistics.median(one), statistics.median(two)


def python_overhead(repeats: int) -> list[float]:
    """(Python call wall time) / (Rust runner wall time inside it) − 1, per call."""
    import vdrone

    ratios = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f = vdrone.simulate(controller="vdo")
        total = time.perf_counter() - t0
        ratios.append(total / f.wall_time - 1.0)
    return ratios


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--vd-sim", type=Path, default=Path("target/release/vd-sim"))
    args = ap.parse_args()
    if args.repeats < 1:
        ap.error(f"--repeats must be at least 1, got {args.repeats}")
    if not args.vd_sim.is_file():
        ap.error(f"--vd-sim: no such file {args.vd_sim} (cargo build --release -p vd-sim)")

    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    no_log, with_mcap = rust_runner(args.vd_sim, args.repeats)
    med, lo = _median_min(no_log)
    print(f"paper flight, no log      : median {med:.3f} s, min {lo:.3f} s "
          f"-> {FLIGHT_S / med:,.0f}x real time (best {FLIGHT_S / lo:,.0f}x)")
    med, lo = _median_min(with_mcap)
    print(f"paper flight, MCAP 100 Hz : median {med:.3f} s, min {lo:.3f} s (whole process) "
          f"-> {FLIGHT_S / med:,.0f}x real time (best {FLIGHT_S / lo:,.0f}x)")
    one, two = parallel_speedup(args.repeats)
    print(f"simulate_many, 8 flights  : 1 worker {one:.3f} s, 2 workers {two:.3f} s "
          f"-> speed-up {one / two:.2f}x")
    ratios = python_overhead(args.repeats)
    med, lo = _median_min(ratios)
    print(f"vdrone.simulate overhead  : median {100 * med:.1f} %, min {100 * lo:.1f} % "
          "over the Rust runner's wall time in the same call")
    return 0


if __name__ == "__main__":
    sys.exit(main())
