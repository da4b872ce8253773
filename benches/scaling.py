"""Throughput and memory of metrics-only sweeps: the figures of docs/SCALING.md.

1. flights per second of 300 s metrics-only paper flights: one core (``workers=1``), both cores
   (``workers=None``) and a 2-worker Dask ``LocalCluster`` (worker processes, 1 thread each);
2. the overhead per task of the Dask path: many tasks of one very short flight each, against the
   same flights run locally;
3. peak RSS (``ru_maxrss``) of a whole ``vdrone.sweep`` of N metrics-only flights writing a
   Parquet table, each N in its own fresh process (``--rss N ...``).

Nothing here is asserted: wall-clock time depends on the machine and its load. Usage::

    python benches/scaling.py [--flights 8] [--duration 300] [--rss 1000 10000 --rss-duration 1]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import vdrone


def configs(n: int, duration: float) -> list[vdrone.Config]:
    out = []
    for i in range(n):
        c = vdrone.preset("paper")
        c["scenario.duration"] = duration
        c["seed"] = i
        out.append(c)
    return out


def configs_iter(n: int, duration: float) -> Iterator[vdrone.Config]:
    """The same configs as :func:`configs`, made one at a time (the caller holds none)."""
    for i in range(n):
        c = vdrone.preset("paper")
        c["scenario.duration"] = duration
        c["seed"] = i
        yield c


def timed(f: Any) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def rss_child(n: int, duration: float) -> None:
    """Run in a fresh process: one sweep of ``n`` flights into a temporary table; print peak RSS."""
    import resource

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        rows = 0
        for _ in vdrone.sweep(configs_iter(n, duration), parquet=Path(d) / "t", chunk_size=64):
            rows += 1
        wall = time.perf_counter() - t0
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(json.dumps({"flights": rows, "duration_s": duration, "wall_s": wall,
                      "peak_rss_mb": peak_kib / 1024}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", type=int, default=8)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--tasks", type=int, default=200, help="tasks for the overhead measurement")
    ap.add_argument("--rss", type=int, nargs="*", default=[])
    ap.add_argument("--rss-duration", type=float, default=1.0)
    ap.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        rss_child(a.child, a.rss_duration)
        return
    n, dur = a.flights, a.duration
    if n > 0:
        cfg = configs(n, dur)
        for label, workers in (("1 core (workers=1)", 1), ("2 cores (workers=None)", None)):
            w = timed(lambda: vdrone.simulate_many(cfg, workers, record="metrics"))  # noqa: B023
            print(f"{label}: {n} x {dur:g} s flights in {w:.2f} s = {n / w:.3f} flights/s")
        import importlib

        distributed: Any = importlib.import_module("distributed")

        with tempfile.TemporaryDirectory() as d, distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=None, local_directory=d,
        ) as cluster, distributed.Client(cluster) as client:
            ex = client.get_executor()
            vdrone.simulate_many(configs(2, 0.1), executor=ex, chunk_size=1)  # warm the workers
            w = timed(lambda: list(vdrone.sweep(cfg, executor=ex, chunk_size=1)))
            print(f"Dask LocalCluster, 2 workers x 1 thread, 1 flight per task: {n} x {dur:g} s "
                  f"flights in {w:.2f} s = {n / w:.3f} flights/s")
            short = configs(a.tasks, 0.01)
            local = timed(lambda: list(vdrone.sweep(short, chunk_size=1)))
            remote = timed(lambda: list(vdrone.sweep(short, executor=ex, chunk_size=1,
                                                     max_pending=8)))
            print(f"per-task overhead: {a.tasks} tasks of one 0.01 s flight: local "
                  f"{local:.2f} s, Dask {remote:.2f} s -> "
                  f"{(remote - local) / a.tasks * 1e3:.2f} ms per task (2 workers in parallel; "
                  f"{2 * (remote - local) / a.tasks * 1e3:.2f} ms of worker time per task)")
    for count in a.rss:
        out = subprocess.run(
            [sys.executable, __file__, "--child", str(count), "--rss-duration",
             str(a.rss_duration)], check=True, capture_output=True, text=True)
        r = json.loads(out.stdout)
        print(f"peak RSS, sweep of {r['flights']} metrics-only {r['duration_s']:g} s flights to "
              f"Parquet: {r['peak_rss_mb']:.0f} MB (wall {r['wall_s']:.1f} s)")


if __name__ == "__main__":
    main()
