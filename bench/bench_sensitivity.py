"""Cost of a sensitivity study's case, and the study's wall time estimated from it.

Times one case of each (barrier, track) through the study's own case runner
(cosim.sensitivity.runner.run_sensitivity_case: the co-simulation, series kept in
memory, metrics) in this process, --repeat times, and prints JSON: per case the median
wall time (s), the simulated time and the real-time factor, the 1-min load average
beside each; then, from the study's plan (`cosim sensitivity STUDY --dry-run`: unique
cases per track of the stages whose design is known, upper bounds of the others), the
study's estimated wall time on --cores cores at today's speed and at each --speedup
(both tracks sped up by that factor). Usage:

    .venv/bin/python bench/bench_sensitivity.py [--study scenarios/sensitivity/unstated.yaml]
        [--end-time 20] [--repeat 1] [--tracks band chain] [--barriers trapezoid] [--speedup 10] [--cores 2]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _case(barrier: str, track: str, end_time: float) -> dict:
    from cosim.sweep import Case
    from cosim.sweep.runner import prepare_cases

    src = ROOT / "scenarios" / f"{barrier}.yaml"
    data = yaml.safe_load(src.read_text())
    data["master"]["end_time_s"] = end_time
    data["units"]["chassis"]["track"] = track
    return prepare_cases([Case(barrier, {}, data, src, barrier)], where=str(src))[0].data


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", type=Path, default=ROOT / "scenarios" / "sensitivity" / "unstated.yaml")
    ap.add_argument("--end-time", type=float, default=20.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--tracks", nargs="+", default=["band", "chain"])
    ap.add_argument("--barriers", nargs="+", default=["trapezoid"])
    ap.add_argument("--speedup", type=float, nargs="+", default=[10.0])
    ap.add_argument("--cores", type=int, default=2)
    args = ap.parse_args()

    from cosim.run import builtin_fmu_path
    from cosim.sensitivity import Study, load_spec, plan
    from cosim.sensitivity.runner import run_sensitivity_case
    from cosim.sweep.runner import prepare_cases, scenario_known_keys

    builtin_fmu_path()  # a first build is not part of a case's cost
    cases = {}
    for barrier in args.barriers:
        for track in args.tracks:
            data = _case(barrier, track, args.end_time)
            walls, loads = [], []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                s = run_sensitivity_case(data, Path("."))
                walls.append(time.perf_counter() - t0)
                loads.append(os.getloadavg()[0])
                if s.get("status") != "ok":
                    print(f"{barrier}/{track}: {s.get('status')}: {s.get('message')}", file=sys.stderr)
            w = statistics.median(walls)
            cases[f"{barrier}/{track}"] = {"wall_s": w, "walls_s": walls, "simulated_s": args.end_time,
                                           "real_time_factor": args.end_time / w, "load_1min": loads}
    study = Study(load_spec(args.study), args.study, runner_name="cosim.sensitivity.runner:run_sensitivity_case",
                  known_keys=scenario_known_keys, prepare=prepare_cases)
    per_track = {t: statistics.median(v["wall_s"] for k, v in cases.items() if k.endswith("/" + t))
                 for t in args.tracks}
    stages = []
    for row in plan(study, unique=True):
        counts = row.get("by_track") or row.get("by_track_at_most") or {}  # unique, or the upper bound
        core_s = sum(n * per_track.get(t, per_track.get("band", 0.0)) for t, n in counts.items())
        stages.append({**row, "core_s_today": core_s,
                       "wall_s_today": core_s / args.cores,
                       **{f"wall_s_at_{x:g}x": core_s / x / args.cores for x in args.speedup}})
    total = sum(s["core_s_today"] for s in stages)
    print(json.dumps({"study": str(args.study), "end_time_s": args.end_time, "cases": cases,
                      "stages": stages, "cores": args.cores,
                      "total_wall_s_today": total / args.cores,
                      **{f"total_wall_s_at_{x:g}x": total / x / args.cores for x in args.speedup}}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
