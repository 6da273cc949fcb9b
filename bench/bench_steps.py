"""Step-size study on a shipped scenario (the issue's accuracy target), printed as JSON.

Runs cosim.step_study.run_study (the engine of `cosim steps`) over --macro-steps for each
algorithm and extrapolation against --reference, then reports per combination the largest
macro step whose error (normalised RMS of bounce and pitch acceleration) stays within
--target-error at that step and all smaller ones, the wall time per macro step there,
and the ratio of the best combination's step to jacobi/constant's (the issue asks for
>= 10 at equal error). Each case is run once (a study, not a timing benchmark: wall
times are single runs). Usage:

    .venv/bin/python bench/bench_steps.py [--scenario FILE] [--end-time 6] [--target-error 0.05]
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
    ap.add_argument("--macro-steps", default="2.5e-4,5e-4,1e-3,2e-3")
    ap.add_argument("--algorithms", default="jacobi,gauss-seidel,iterative")
    ap.add_argument("--extrapolations", default="constant,linear")
    ap.add_argument("--reference", default="gauss-seidel/linear@2.5e-4")
    ap.add_argument("--target-error", type=float, default=0.05)
    args = ap.parse_args()

    from cosim.commands.steps import parse_floats, parse_reference
    from cosim.scenario import load_scenario
    from cosim.step_study import largest_step_within, run_study

    steps = parse_floats(args.macro_steps, "--macro-steps")
    exts = args.extrapolations.split(",")
    sc = load_scenario(args.scenario).with_overrides({"master.end_time_s": args.end_time})
    ref = parse_reference(args.reference, exts[0])
    res = run_study(sc, macro_steps=steps, algorithms=args.algorithms.split(","), extrapolations=exts,
                    reference=(ref[0], ref[1], ref[2] or min(steps)))
    best = largest_step_within(res.rows, args.target_error)
    per = {}
    for (alg, ex), h in best.items():
        row = next((r for r in res.rows if (r["algorithm"], r["extrapolation"], r["macro_step_s"]) == (alg, ex, h)), None)
        per[f"{alg}/{ex}"] = {"largest_step_s": None if math.isnan(h) else h,
                              "wall_time_per_step_us": row["wall_time_per_step_us"] if row else None,
                              "error_there": row["error"] if row else None}
    base = best.get(("jacobi", "constant"), math.nan)
    finite = [h for h in best.values() if math.isfinite(h)]
    ratio = (max(finite) / base) if finite and math.isfinite(base) else None

    def clean(x):
        return None if isinstance(x, float) and not math.isfinite(x) else x

    print(json.dumps({
        "scenario": args.scenario.name, "end_time_s": args.end_time, "reference": res.reference_case,
        "target_error": args.target_error, "largest_step_within_target": per,
        "best_over_jacobi_constant_step_ratio": ratio,
        "rows": [{k: clean(r[k]) for k in ("algorithm", "extrapolation", "macro_step_s", "error", "ef",
                                           "energy_residual_J", "wall_time_s", "status")} for r in res.rows],
    }, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
