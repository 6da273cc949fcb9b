"""Cost of one `cosim run` around the master: load + check, unit building, the run, outputs.

Runs a shipped scenario (default scenarios/trapezoid.yaml, end time cut to --end-time)
--repeat times in this process and prints JSON with medians (s): load_s (YAML ->
validated Scenario), run_total_s (run_scenario without plots), master_s (the master's
own wall time: stepping, exchange, observers), setup_and_outputs_s (run_total_s -
master_s: FMU check, unit building, reference checks, summary), plots_s (the five PNGs),
and the real-time factor of the master loop. Usage:

    .venv/bin/python bench/bench_run.py [--scenario FILE] [--end-time 5] [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "trapezoid.yaml")
    ap.add_argument("--end-time", type=float, default=5.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    from cosim.plots import plot_run
    from cosim.run import TIMESERIES_FILE, builtin_fmu_path, run_scenario
    from cosim.scenario import load_scenario

    builtin_fmu_path()  # a first build is not part of a run's cost
    load, total, master, plots, rtf = [], [], [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        sc = load_scenario(args.scenario).with_overrides({"master.end_time_s": args.end_time})
        load.append(time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            s = run_scenario(sc, Path(d), plots=False)
            total.append(time.perf_counter() - t0)
            master.append(s.wall_time_s)
            rtf.append(s.real_time_factor)
            t0 = time.perf_counter()
            plot_run(Path(d) / TIMESERIES_FILE, Path(d))
            plots.append(time.perf_counter() - t0)
        if s.status != "ok":
            print(json.dumps({"error": f"run {s.status}: {s.message}"}))
            return 1
    med = statistics.median
    print(json.dumps({
        "scenario": str(args.scenario.relative_to(ROOT) if args.scenario.is_relative_to(ROOT) else args.scenario),
        "end_time_s": args.end_time,
        "macro_step_s": sc.master.macro_step_s,
        "algorithm": sc.master.algorithm.type,
        "repeat": args.repeat,
        "load_s": med(load),
        "run_total_s": med(total),
        "master_s": med(master),
        "setup_and_outputs_s": med(t - m for t, m in zip(total, master)),
        "plots_s": med(plots),
        "real_time_factor_master": med(rtf),
        "master_us_per_macro_step": 1e6 * med(master) / round(args.end_time / sc.master.macro_step_s),
    }, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
