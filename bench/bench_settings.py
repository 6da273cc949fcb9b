"""How coarse the steps can be: EF, crest factors and breakdowns of a scenario across settings.

Each setting is ``algorithm[option=value,...]/extrapolation@macro_step[:chassis_step[:fmu_step]]``
(s; the options are the algorithm's spec fields, e.g. ``adaptive[tolerance=0.02,max_step_s=5e-3]``,
whose macro step is the base tick; the chassis step defaults to the scenario's
physics_step_s, capped at the macro step; the FMU step to one FMU step per macro step). Every setting runs the whole scenario through
cosim.run.run_scenario (no output files) and is compared with the first setting, the
reference (give the finest converged one first; or, with --richardson, the first-order
extrapolation of the first two, the same coupling at h and 2 h):

- ``EF``, ``CF_BA``, ``CF_BD``, ``CF_AA``, ``CF_PA`` and their relative deviations;
- breakdowns: the episodes (cylinder, stop, start) and ``time_at_stop_s`` summed, with
  the deviation of that sum; ``episodes_match`` says whether the same cylinders hit the
  same stops (start times within 0.1 s);
- ``worst_deviation``: the largest relative deviation among EF, the four CFs and the
  time at the stops; ``within`` whether it is <= --tolerance (default 0.02);
- wall time of the master (``wall_time_s``, a single run each: a study, not a timing), the
  communication steps taken (``steps``) and, for the adaptive algorithm, the rejected ones.

Prints JSON (--reference-from reuses the reference run of an earlier output). Usage:

    .venv/bin/python bench/bench_settings.py [--scenario FILE] [--end-time T]
        --settings gauss-seidel/constant@6.25e-5:6.25e-5 gauss-seidel/constant@5e-4:2.5e-4 ...
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

__all__ = ["main", "parse_setting"]

METRICS = ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA")


def parse_setting(text: str) -> dict:
    """'alg[key=value,...]/extrap@macro[:chassis[:fmu]]' -> dict (steps in s, None where not
    given; the bracket holds the algorithm's options, values as YAML)."""
    import yaml

    try:
        coupling, _, steps = text.partition("@")
        alg, _, extrap = coupling.rpartition("/")
        options: dict = {}
        if "[" in alg:
            alg, _, opts = alg.partition("[")
            if not opts.endswith("]"):
                raise ValueError
            for kv in opts[:-1].split(","):
                k, eq, v = kv.partition("=")
                if not eq or not k.strip():
                    raise ValueError
                options[k.strip()] = yaml.safe_load(v)
        parts = [float(x) if x else None for x in steps.split(":")]
        macro = parts[0]
        chassis = parts[1] if len(parts) > 1 else None
        fmu = parts[2] if len(parts) > 2 else None
        if not alg or not extrap or macro is None or len(parts) > 3:
            raise ValueError
    except (ValueError, yaml.YAMLError):
        raise SystemExit(f"--settings {text!r}: write algorithm[option=value,...]/extrapolation@macro[:chassis[:fmu]], "
                         "e.g. gauss-seidel/constant@5e-4:2.5e-4 or adaptive[tolerance=0.02]/linear@2.5e-4") from None
    return {"label": text, "algorithm": alg, "options": options, "extrapolation": extrap, "macro_step_s": macro,
            "chassis_step_s": chassis, "fmu_step_s": fmu}


def _overrides(sc, s: dict) -> dict:
    over = {"master.algorithm": {"type": s["algorithm"], **s["options"]}, "master.extrapolation": s["extrapolation"],
            "master.macro_step_s": s["macro_step_s"]}
    chassis = s["chassis_step_s"]
    if chassis is None:
        chassis = min(sc.units.chassis.parameters.physics_step_s, s["macro_step_s"])
    over["units.chassis.parameters.physics_step_s"] = chassis
    s["chassis_step_s"] = chassis
    if s["fmu_step_s"] is not None:
        over["units.hydraulics.step_s"] = s["fmu_step_s"]
    return over


def _run(sc, s: dict) -> dict:
    from cosim.run import run_scenario

    t0 = time.perf_counter()
    summ = run_scenario(sc.with_overrides(_overrides(sc, s)), None, plots=False)
    out = {k: s[k] for k in ("label", "algorithm", "options", "extrapolation", "macro_step_s", "chassis_step_s",
                             "fmu_step_s")}
    out.update({k: getattr(summ, k) for k in METRICS})
    out["status"] = summ.status
    out["episodes"] = [(e["cylinder"], e["stop"], round(e["start_s"], 4)) for e in summ.breakdown_episodes]
    out["time_at_stop_s"] = sum(e["time_at_stop_s"] for e in summ.breakdown_episodes)
    out["stop_contacts"] = len(summ.breakdowns)
    out["wall_time_s"] = summ.wall_time_s
    out["total_s"] = time.perf_counter() - t0
    out["steps"] = summ.steps
    state = summ.master.get("algorithm_state") or {}
    out["rejected_steps"] = state.get("rejected")
    out["ride_sample_s"] = summ.ride_sample_s
    return out


def _compare(run: dict, ref: dict, tol: float) -> None:
    devs = {}
    for k in METRICS + ("time_at_stop_s",):
        a, b = run[k], ref[k]
        if b is None or a is None or not (math.isfinite(a) and math.isfinite(b)):
            devs[k] = math.nan
        elif b == 0:
            devs[k] = 0.0 if a == 0 else math.inf
        else:
            devs[k] = (a - b) / abs(b)
    run["deviation"] = devs
    finite = [abs(v) for v in devs.values() if not math.isnan(v)]
    run["worst_deviation"] = max(finite) if finite else math.nan
    same = len(run["episodes"]) == len(ref["episodes"]) and all(
        e[0] == r[0] and e[1] == r[1] and abs(e[2] - r[2]) <= 0.1 for e, r in zip(run["episodes"], ref["episodes"]))
    run["episodes_match"] = same
    run["within"] = run["status"] == "ok" and same and run["worst_deviation"] <= tol


def _richardson(fine: dict, coarse: dict) -> dict:
    """First-order Richardson extrapolation 2 m(h) - m(2h) of the metrics of two runs."""
    if not math.isclose(coarse["macro_step_s"], 2 * fine["macro_step_s"]):
        raise SystemExit("--richardson: the second setting must have twice the first one's macro step")
    ref = dict(fine)
    ref["label"] = f"richardson({fine['label']}, {coarse['label']})"
    for k in METRICS + ("time_at_stop_s",):
        ref[k] = 2 * fine[k] - coarse[k]
    return ref


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "trapezoid.yaml")
    ap.add_argument("--end-time", type=float, default=None)
    ap.add_argument("--tolerance", type=float, default=0.02)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for every run (VALUE is YAML), e.g. units.chassis.track=chain")
    ap.add_argument("--settings", nargs="+", required=True)
    ap.add_argument("--richardson", action="store_true",
                    help="the reference is the Richardson extrapolation of the first two runs (the same coupling at "
                    "h and 2 h, first-order: m = 2 m(h) - m(2h)) for EF, the CFs and the time at the stops; its "
                    "episodes are the first run's")
    ap.add_argument("--reference-from", type=Path, default=None,
                    help="a previous output of this script: its reference run is reused (same scenario, end time "
                    "and model overrides; master.* overrides may differ)")
    args = ap.parse_args(argv)

    from cosim.run import builtin_fmu_path
    from cosim.scenario import load_scenario

    builtin_fmu_path()
    from cosim.commands.run import apply_sets

    sc = apply_sets(load_scenario(args.scenario), args.set)
    if args.end_time is not None:
        sc = sc.with_overrides({"master.end_time_s": args.end_time})
    settings = [parse_setting(t) for t in args.settings]
    load0 = os.getloadavg()[0]
    runs = []
    if args.reference_from is not None:
        prev = json.loads(args.reference_from.read_text())
        keep = 2 if args.richardson else 1
        model = sorted(kv for kv in args.set if not kv.startswith("master."))  # coupling settings may differ
        if (prev["end_time_s"] != sc.master.end_time_s or Path(prev["scenario"]).name != args.scenario.name
                or sorted(kv for kv in prev.get("sets", []) if not kv.startswith("master.")) != model):
            raise SystemExit(f"--reference-from {args.reference_from}: another scenario or end time")
        runs.extend(prev["runs"][:keep])
    for s in settings:
        runs.append(_run(sc, s))
        print(json.dumps({k: runs[-1][k] for k in ("label", "EF", "status", "wall_time_s", "steps")}), file=sys.stderr)
    ref = _richardson(runs[0], runs[1]) if args.richardson else runs[0]
    for r in runs:
        _compare(r, ref, args.tolerance)
    print(json.dumps({"scenario": str(args.scenario), "end_time_s": sc.master.end_time_s, "sets": args.set,
                      "reference": ref["label"], "reference_values": {k: ref[k] for k in METRICS + ("time_at_stop_s",)},
                      "tolerance": args.tolerance, "load_average_1min": [load0, os.getloadavg()[0]], "runs": runs},
                     indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
