"""Step-size study on a shipped scenario (the issue's accuracy target), printed as JSON.

Runs cosim.step_study.run_study (the engine of `cosim steps`) over --macro-steps for each
algorithm and extrapolation against --reference, then reports per combination the largest
macro step whose error (normalised RMS of bounce and pitch acceleration) stays within
--target-error at that step and all smaller ones, the wall time per macro step there,
and the ratio of the best combination's step to jacobi/constant's (the issue asks for
>= 10 at equal error). Each case is run once (a study, not a timing benchmark: wall
times are single runs). Usage:

    .venv/bin/python bench/bench_steps.py [--scenario FILE] [--end-time 6] [--target-error 0.05]
        [--fmu-step 2.5e-4] [--set PATH=VALUE ...]

Default: the FMU as shipped (one FMU step per macro step; ``--fmu-step 2.5e-4`` steps it on
the chassis' 0.25 ms physics grid, inputs interpolated per sub-step, to measure the
coupling error alone); reference gauss-seidel/constant at 62.5 us (the chassis' physics
step shortened to it), whose EF converges; ``adaptive`` rows run with the macro step as
their largest step (their mean step is reported); the target error is jacobi/constant's
at its smallest step unless given.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "trapezoid.yaml")
    ap.add_argument("--end-time", type=float, default=6.0)
    ap.add_argument("--macro-steps", default="2.5e-4,5e-4,1e-3,2.5e-3,5e-3,1e-2")
    ap.add_argument("--algorithms", default="jacobi,gauss-seidel,linear-implicit,adaptive")
    ap.add_argument("--extrapolations", default="constant,linear")
    # gauss-seidel/constant converges in EF (bench_settings: 89.84 at 0.25 ms, 89.91 at 0.03125 ms on the
    # 20 s trapezoid); gauss-seidel/linear overshoots at the stop contacts
    ap.add_argument("--reference", default="gauss-seidel/constant@6.25e-5")
    ap.add_argument("--target-error", type=float, default=None,
                    help="default: jacobi/constant's error at the smallest macro step")
    ap.add_argument("--fmu-step", type=float, default=0.0,
                    help="hydraulics step_s for every run (s); 0 (default) = the scenario's own, as shipped (one FMU "
                    "step per macro step)")
    ap.add_argument("--set", action="append", default=[], metavar="PATH=VALUE",
                    help="scenario override (YAML value); repeatable")
    args = ap.parse_args()

    from cosim.commands.steps import parse_floats, parse_reference
    from cosim.scenario import load_scenario
    from cosim.step_study import largest_step_within, run_study

    steps = parse_floats(args.macro_steps, "--macro-steps")
    exts = args.extrapolations.split(",")
    import yaml

    over = {"master.end_time_s": args.end_time}
    if args.fmu_step > 0:
        over["units.hydraulics.step_s"] = args.fmu_step
    for kv in args.set:
        k, _, v = kv.partition("=")
        over[k] = yaml.safe_load(v)
    sc = load_scenario(args.scenario).with_overrides(over)
    import os

    load0 = os.getloadavg()[0]
    ref = parse_reference(args.reference, exts[0])
    res = run_study(sc, macro_steps=steps, algorithms=args.algorithms.split(","), extrapolations=exts,
                    reference=(ref[0], ref[1], ref[2] or min(steps)))
    if args.target_error is None:
        base_rows = [r for r in res.rows if (r["algorithm"], r["extrapolation"]) == ("jacobi", "constant")
                     and r["macro_step_s"] == min(steps)]
        args.target_error = base_rows[0]["error"] if base_rows and math.isfinite(base_rows[0]["error"]) else 0.05
    best = largest_step_within(res.rows, args.target_error)
    per = {}
    for (alg, ex), h in best.items():
        row = next((r for r in res.rows if (r["algorithm"], r["extrapolation"], r["macro_step_s"]) == (alg, ex, h)), None)
        per[f"{alg}/{ex}"] = {"largest_step_s": None if math.isnan(h) else h,
                              "mean_step_s": row["mean_step_s"] if row else None,
                              "wall_time_per_step_us": row["wall_time_per_step_us"] if row else None,
                              "wall_time_s": row["wall_time_s"] if row else None,
                              "error_there": row["error"] if row else None}
    base = best.get(("jacobi", "constant"), math.nan)
    finite = [h for h in best.values() if math.isfinite(h)]
    ratio = (max(finite) / base) if finite and math.isfinite(base) else None
    # the cheapest combination within the target, and its wall time against jacobi/constant's there
    within = [(v["wall_time_s"], k) for k, v in per.items() if v["wall_time_s"] is not None]
    cheapest = min(within)[1] if within else None
    jc = per.get("jacobi/constant", {}).get("wall_time_s")

    def clean(x):
        return None if isinstance(x, float) and not math.isfinite(x) else x

    print(json.dumps({
        "scenario": args.scenario.name, "end_time_s": args.end_time, "overrides": over,
        "load_average_1min": [load0, os.getloadavg()[0]],
        "reference": res.reference_case, "grid_step_s": res.grid_step_s,
        "target_error": args.target_error, "largest_step_within_target": per,
        "best_over_jacobi_constant_step_ratio": ratio,
        "cheapest_within_target": cheapest,
        "cheapest_over_jacobi_constant_wall_time_ratio": (per[cheapest]["wall_time_s"] / jc) if cheapest and jc else None,
        "rows": [{k: clean(r[k]) for k in ("algorithm", "extrapolation", "macro_step_s", "error", "ef",
                                           "energy_residual_J", "wall_time_s", "steps", "mean_step_s",
                                           "rejected_steps", "status")} for r in res.rows],
    }, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
