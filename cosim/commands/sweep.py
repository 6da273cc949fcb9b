"""`cosim sweep SWEEP.yaml [--out DIR] [--scheduler ADDRESS] [--workers N] [--resume]`.

Expands the sweep file (cosim.sweep.spec), validates every case as a scenario, runs
the cases on dask.distributed (a LocalCluster of one process per core by default, or
the existing cluster at --scheduler) and writes DIR/sweep.csv (a row per case as it
finishes), DIR/cases/<case>/ (time series and summary; each case's plots with
--case-plots) and DIR/plots/. Exit 0 when every case is ok, 1 when
some failed (their rows say why), 2 for a bad sweep file or arguments.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from cosim.commands.options import load_runner, parse_sets, writable_folder
from cosim.errors import BadInput

__all__ = ["register", "run"]

DEFAULT_RUNNER = "cosim.sweep.runner:run_scenario_case"
PLOTTING_RUNNER = "cosim.sweep.runner:run_scenario_case_with_plots"


def register(subparsers: Any) -> None:
    """Add the `sweep` sub-command."""
    p = subparsers.add_parser("sweep", help="run a parameter sweep (locally or on a Dask cluster)",
                              description=__doc__.splitlines()[0])
    p.add_argument("sweep", type=Path, help="sweep file (YAML), see scenarios/sweeps/")
    p.add_argument("--out", type=Path, default=None, help="result folder (default: runs/sweeps/<sweep file stem>)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="existing Dask scheduler, e.g. tcp://host:8786 (its workers are used as they are)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--resume", action="store_true", help="skip the cases already done in --out")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE", dest="overrides",
                   help="set a dotted scenario path for every case (YAML value), e.g. master.end_time_s=5; repeatable")
    p.add_argument("--runner", default=DEFAULT_RUNNER, metavar="MODULE:FUNCTION",
                   help="case runner (data, out_dir) -> summary dict; default: the co-simulation")
    p.add_argument("--case-plots", action="store_true",
                   help="also write each case's PNG plots into its folder (about 2 s a case; off: the sweep's own "
                        "plots and every case's time series are written either way)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the sweep named by ``args``; return the exit code."""
    from cosim.sweep.execute import run_sweep
    from cosim.sweep.plan import sweep_cases, sweep_record
    from cosim.sweep.plots import plot_sweep

    if args.workers is not None and args.workers < 1:
        raise BadInput(f"--workers {args.workers}: need at least 1")
    if args.scheduler and args.workers is not None:
        print("cosim sweep: --workers ignored with --scheduler (the cluster is used as it is)", file=sys.stderr)
    default = args.runner == DEFAULT_RUNNER
    if args.case_plots and not default:
        raise BadInput("--case-plots: only with the default runner (a --runner writes what it writes)")
    runner = load_runner(PLOTTING_RUNNER if args.case_plots else args.runner)
    spec, cases = sweep_cases(args.sweep, parse_sets(args.overrides), default_runner=default)

    out = writable_folder(args.out or Path("runs") / "sweeps" / args.sweep.stem)
    print(f"cosim sweep: {len(cases)} case(s) -> {out}", file=sys.stderr)
    # what produced these results, written once the folder is checked (never on a refused --resume)
    record = sweep_record(args.sweep)
    try:
        outcome = run_sweep(cases, out, swept_paths=spec.swept_paths(), runner=runner, scheduler=args.scheduler,
                            workers=args.workers, resume=args.resume, progress=not args.no_progress, record=record)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: every row written so far is complete and flushed
        from cosim.sweep.results import read_results

        done = sum(r["status"] == "ok" for r in read_results(out))
        print(f"cosim sweep: interrupted; {done} case(s) done in {Path(out) / 'sweep.csv'}; "
              "continue with --resume", file=sys.stderr)
        return 130
    try:
        plot_sweep(out, spec.swept_paths())
    except Exception as exc:  # noqa: BLE001 - a plot must not turn finished results into a failure
        print(f"cosim sweep: plots not written: {type(exc).__name__}: {exc}", file=sys.stderr)
    if outcome.skipped:
        print(f"cosim sweep: {len(outcome.skipped)} case(s) already done, skipped", file=sys.stderr)
    failed = outcome.failed
    for r in failed:
        print(f"cosim sweep: {r['case']}: {r['status']}", file=sys.stderr)
    print(f"cosim sweep: {len(outcome.rows) - len(failed)} ok, {len(failed)} failed, "
          f"{outcome.wall_time_s:.1f} s; results in {Path(out) / 'sweep.csv'}", file=sys.stderr)
    return 1 if failed else 0
