"""Command line.

* ``python -m vdrone paper --out DIR [--duration S]`` runs the paper comparison (baseline, NDO,
  VDO on the ``paper`` preset), prints the table of ``vd-sim compare`` (the same Rust report: the
  paper's Table II and VDO's improvements), writes it as Markdown (``table.md``), the JSON
  document of ``vd-sim compare --json`` (``table.json``) and the figures (PNG) into ``DIR``.
* ``python -m vdrone study --out docs/ [--quick] [--monte-carlo N] [--endurance-draws N]``
  regenerates the study (``RESULTS.md``, ``results.json``, ``figures/``): every controller on
  both presets, aggressiveness, observer gain, paired Monte Carlo, endurance, the realistic
  ablation, the upstream replays, faults and the feed-forward loop (see :mod:`vdrone.study`).
* ``python -m vdrone replay LOG [--vehicle FILE] [--out DIR] [--mcap] [--compare S]`` reads a
  PX4 (ULog, sdlog2) or ArduPilot (DataFlash) log, runs the VDO and the NDO over its hover, fits
  the battery and writes a Markdown report with PNGs (see :mod:`vdrone.realflight`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._optional import require


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    parser = argparse.ArgumentParser(prog="python -m vdrone", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("paper", help="run the paper comparison, write table and figures")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--config", default=None,
                   help="preset name or TOML file (default: the paper preset)")
    p.add_argument("--duration", type=float, default=None, help="flight duration (s)")
    p.add_argument("--controllers", default="baseline,ndo,vdo",
                   help="comma-separated controllers (default: baseline,ndo,vdo)")
    p.add_argument("--workers", type=int, default=None, help="worker threads (default: cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    st = sub.add_parser("study", help="regenerate the study (RESULTS.md, results.json, figures)")
    st.add_argument("--out", required=True, type=Path, help="output directory (e.g. docs/)")
    st.add_argument("--quick", action="store_true", help="short flights (smoke test)")
    st.add_argument("--monte-carlo", type=int, default=None,
                    help="Monte Carlo flights per controller (default 200)")
    st.add_argument("--endurance-draws", type=int, default=None,
                    help="draws of the endurance experiment, flown to the cut-off (default 4)")
    st.add_argument("--workers", type=int, default=None, help="worker threads (default: cores)")
    st.add_argument("--no-progress", action="store_true", help="no progress bars")
    rp = sub.add_parser("replay", help="real flight log: observers, battery fit, report")
    rp.add_argument("log", type=Path, nargs="+",
                    help="PX4 .ulg / .px4log or ArduPilot .bin / .log logs (several: one report "
                    "with a table over all)")
    rp.add_argument("--vehicle", default=None,
                    help="vehicle TOML (a vdrone config; mass and rotor model): lift loss in N")
    rp.add_argument("--out", type=Path, default=Path("."), help="output directory (default .)")
    rp.add_argument("--report", default="report.md", help="report file name (default report.md)")
    rp.add_argument("--figures", default="figures",
                    help="figure directory relative to --out (default figures)")
    rp.add_argument("--mcap", action="store_true", help="also write the flight as MCAP")
    rp.add_argument("--compare", type=float, default=None, metavar="SECONDS",
                    help="fly the paper comparison with the fitted pack for SECONDS")
    rp.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.command == "replay":
        return _replay(args, argv)
    if args.command == "study":
        return _study(args)

    import vdrone
    from vdrone import plot
    from vdrone._files import NewFiles, check_dir

    out: Path = args.out
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    try:
        # every file of the report is checked before flying: nothing there may exist
        check_dir(out, "--out")
        files = NewFiles()
        names = ["table.md", "table.json", *(
            n for n in plot.PAPER_FIGURES
            if not (n.startswith("fig1") and "baseline" not in controllers)
            and not (n.startswith("fig5") and "vdo" not in controllers))]
        for name in names:
            files.check(out / name, "--out")
        cmp = vdrone.compare(
            args.config,
            controllers=controllers,
            duration=args.duration,
            workers=args.workers,
            progress=not args.no_progress,
        )
    except (ValueError, TypeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    table, document = cmp.report(_label(args.config))
    try:
        with files:  # all the files or none
            files.write_text(out / "table.md", cmp.to_markdown(), "--out")
            files.write_text(out / "table.json", document, "--out")
            figures = plot.paper_figures(cmp, out, files)
            files.commit()
    except (ValueError, OSError) as e:
        print(table, end="")
        print(f"error: report not written: {e}", file=sys.stderr)
        return 1
    print(table, end="")
    print(f"wrote {out / 'table.md'}, {out / 'table.json'} and {len(figures)} figures in {out}")
    return 0


def _label(config: str | None) -> str:
    """The config's name in the table header, as ``vd-sim`` shows it: the preset name or the
    TOML file's stem (characters other than letters, digits, ``-`` and ``_`` as ``_``)."""
    if config is None:
        return "paper"
    name = Path(config).stem if config.endswith(".toml") or Path(config).is_file() else config
    return "".join(c if c.isascii() and (c.isalnum() or c in "-_") else "_" for c in name)


def _study(args: argparse.Namespace) -> int:
    from vdrone import study

    settings = study.Settings.quick() if args.quick else study.Settings()
    if args.monte_carlo is not None:
        if args.monte_carlo < 1:
            print(f"error: --monte-carlo = {args.monte_carlo} (expected >= 1)", file=sys.stderr)
            return 2
        settings.monte_carlo = args.monte_carlo
        settings.monte_carlo_realistic = min(settings.monte_carlo_realistic, args.monte_carlo)
    if args.endurance_draws is not None:
        if args.endurance_draws < 1:
            print(f"error: --endurance-draws = {args.endurance_draws} (expected >= 1)",
                  file=sys.stderr)
            return 2
        settings.endurance_draws = args.endurance_draws
    settings.workers = args.workers
    settings.progress = not args.no_progress
    try:
        results = study.run(args.out, settings)
    except (ValueError, TypeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {args.out / 'RESULTS.md'}, {args.out / 'results.json'} and figures in "
          f"{args.out / 'figures'} ({results['meta']['wall_time_s']:.0f} s wall, "
          f"{results['meta']['cpu_time_s']:.0f} s CPU)")
    return 0


def _replay(args: argparse.Namespace, argv: list[str] | None) -> int:
    import shlex

    from vdrone import realflight

    steps = 5 * len(args.log) + 1 + (args.compare is not None) + args.mcap * len(args.log)
    bar = None
    if not args.no_progress:
        require("tqdm", "progress", "a progress bar")
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, desc="replay", unit="step")

    def progress(what: str) -> None:
        if bar is not None:
            bar.set_postfix_str(what)
            bar.update(1 if bar.n < steps else 0)

    words = sys.argv[1:] if argv is None else argv
    try:
        realflight.write_report(
            args.log, args.out, vehicle=args.vehicle, report_name=args.report,
            figures=args.figures, mcap=args.mcap, compare_duration=args.compare,
            progress=progress, progress_bar=bar is not None,
            command="python -m vdrone " + " ".join(shlex.quote(w) for w in words))
    except (ValueError, TypeError, OSError, ImportError) as e:
        if bar is not None:
            bar.close()
        print(f"error: {e}", file=sys.stderr)
        return 2
    if bar is not None:
        bar.close()
    print(f"wrote {args.out / args.report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
