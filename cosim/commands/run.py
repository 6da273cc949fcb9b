"""`cosim run SCENARIO [--out DIR]`: one co-simulation run with a progress bar.

Writes DIR/timeseries.parquet (pandas opens it), DIR/summary.json (EF, the four crest
factors, peak bounce acceleration, breakdowns, simulated/wall time, real-time factor,
track, master settings) and PNG plots. Default DIR: runs/<scenario name>. A DIR that
exists and is not empty is never overwritten: a new subfolder is made (and named).
Exit codes: 0 ok, 2 bad input, 1 run failed (partial results kept in DIR).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.commands.options import parse_sets, writable_folder
from cosim.errors import RunFailed

__all__ = ["register", "apply_sets"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `run` sub-command."""
    p = subparsers.add_parser("run", help="run one scenario (YAML)", description=__doc__.splitlines()[0])
    p.add_argument("scenario", type=Path, help="scenario YAML file, e.g. scenarios/trapezoid.yaml")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: runs/<scenario name>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value by dotted path (VALUE is YAML), e.g. master.end_time_s=5; repeatable")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from cosim.startup import CollectorPaused

    collector = CollectorPaused()  # until the master loop starts (cosim.startup)
    try:
        return _run_paused(args, collector)
    finally:
        collector.resume()


def _run_paused(args: argparse.Namespace, collector) -> int:
    from cosim.interrupts import StepBoundary
    from cosim.run import choose_out_dir, run_scenario
    from cosim.scenario import load_scenario

    scenario = apply_sets(load_scenario(args.scenario), args.set)
    default = Path("runs") / scenario.display_name
    out, note = choose_out_dir(writable_folder(args.out or default), default=default)
    if note:
        print(f"cosim run: {note}", file=sys.stderr)
    summary = run_scenario(scenario, out, progress=not args.no_progress, plots=not args.no_plots,
                           observers=[StepBoundary(), collector])  # Ctrl-C / SIGTERM stop between two steps
    print(_report(summary, out))
    for w in summary.warnings:
        print(f"cosim run: warning: {w}", file=sys.stderr)
    if summary.status == "interrupted":
        print(f"cosim run: interrupted; partial results in {out}", file=sys.stderr)
        return 130
    if not summary.ok:
        raise RunFailed(f"{summary.status} at t = {summary.simulated_time_s:.6g} s after {summary.steps} steps: "
                        f"{summary.message}\n  partial results kept in {out}")
    return 0


def apply_sets(scenario, sets: list[str]):
    """The scenario with each 'dotted.key=YAML value' of --set applied (revalidated)."""
    over = parse_sets(sets)
    return scenario.with_overrides(over) if over else scenario


def _report(s, out: Path) -> str:
    def f(x: float) -> str:
        return "n/a" if x != x else f"{x:.4g}"

    lines = [
        f"{s.scenario}: {s.status}, {s.simulated_time_s:.4g} s simulated in {s.wall_time_s:.3g} s "
        f"(real-time factor {f(s.real_time_factor)}), track {s.track}",
        f"  EF {f(s.EF)} (CF_BA {f(s.CF_BA)}, CF_BD {f(s.CF_BD)}, CF_AA {f(s.CF_AA)}, CF_PA {f(s.CF_PA)}), "
        f"peak bounce acceleration {f(s.peak_bounce_acc)} m/s2",
        f"  breakdowns: {len(s.breakdown_episodes)} episode(s), {len(s.breakdowns)} stop contact(s)" + "".join(
            f"\n    cylinder {b['cylinder']} {b['stop']} stop from {b['start_s']:.4g} s"
            f" ({b['contacts']} contact(s), {b['time_at_stop_s']:.3g} s at the stop)"
            for b in s.breakdown_episodes[:12]),
        f"  outputs in {out}",
    ]
    return "\n".join(lines)
