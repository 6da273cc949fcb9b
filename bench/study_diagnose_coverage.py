"""Coverage study: do the diagnosis' 95 % intervals hold the true parameter values?

Data sets come from the independent rig model (tests/cosim/diagnose/independent_rig.py:
scipy LSODA on its own states and laws, imports nothing of the diagnosis), one hidden
effect per data set cycling through the six effects and 'none', each with random
off-nominal friction and pre-charge, 5 runs x 12 s x 1 kHz, sensor noise as stated. Each
is diagnosed by the real command's function (cosim.diagnose.engine.diagnose); for the
named model, every fitted parameter's interval is checked against the generator's truth.

Prints JSON: how often the cause is named right; over the data sets named right, the
fraction of (data set, parameter) pairs whose interval holds the truth, for all
parameters and for those reported identifiable, with its binomial 95 % range; the
median relative width (interval width / true value) of identifiable parameters; the
fraction flagged unidentifiable; per-parameter coverage. Data sets and per-set results
are kept in --work (resumable: a set already diagnosed is not redone).

    .venv/bin/python bench/study_diagnose_coverage.py --sets 70 --work /tmp/coverage
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "cosim" / "diagnose"))

__all__ = ["main", "summarise"]


def _diagnose_one(folder: Path, truth: dict) -> dict:
    from cosim.diagnose.dataset import load_dataset
    from cosim.diagnose.engine import diagnose
    from cosim.diagnose.report import as_json

    t0 = time.perf_counter()
    c0 = time.process_time()
    d = as_json(diagnose(load_dataset(folder)))
    named = d["extended"]["parameters"] if d["cause"] != "none" else d["baseline"]["parameters"]
    checks = {}
    for name, p in named.items():
        if name not in truth:
            continue
        lo, hi = p["interval95"]
        lo = -math.inf if lo is None else lo
        hi = math.inf if hi is None else hi
        true = truth[name]
        checks[name] = {"true": true, "value": p["value"], "interval95": [lo, hi], "inside": bool(lo <= true <= hi),
                        "identifiable": p["identifiable"], "relative_width": (hi - lo) / abs(true) if true else None}
    cands = {c["name"]: {k: c[k] for k in ("heldout_error", "criterion", "heldout_z", "gain", "eligible", "stage1_criterion")}
             for c in d["candidates"]}
    return {"effect": truth["effect"], "cause": d["cause"], "parameters": checks, "candidates": cands,
            "baseline_heldout_error": d["baseline"]["heldout_error"], "model_runs": d["model_runs"],
            "wall_time_s": time.perf_counter() - t0, "cpu_time_s": time.process_time() - c0}


def _binomial_range(k: int, n: int) -> list[float]:
    """Wilson 95 % score interval of a proportion k/n."""
    if n == 0:
        return [0.0, 1.0]
    z = 1.96
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [c - h, c + h]


def summarise(results: list[dict]) -> dict:
    """Coverage, naming and width statistics over per-set results (see module docstring)."""
    right = [r for r in results if r["cause"] == r["effect"]]
    pairs = [(r, n, c) for r in right for n, c in r["parameters"].items()]
    ident = [(r, n, c) for r, n, c in pairs if c["identifiable"]]
    k_all = sum(c["inside"] for _, _, c in pairs)
    k_id = sum(c["inside"] for _, _, c in ident)
    per = {}
    for _, n, c in pairs:
        e = per.setdefault(n, {"n": 0, "inside": 0, "identifiable": 0, "widths": []})
        e["n"] += 1
        e["inside"] += c["inside"]
        e["identifiable"] += c["identifiable"]
        if c["identifiable"] and c["relative_width"] is not None:
            e["widths"].append(c["relative_width"])
    per_out = {n: {"coverage": e["inside"] / e["n"], "n": e["n"], "identifiable_fraction": e["identifiable"] / e["n"],
                   "median_relative_width": statistics.median(e["widths"]) if e["widths"] else None}
               for n, e in sorted(per.items())}
    widths = [c["relative_width"] for _, _, c in ident if c["relative_width"] is not None]
    by_effect = {}
    for r in results:
        e = by_effect.setdefault(r["effect"], {"sets": 0, "named_right": 0, "named": {}})
        e["sets"] += 1
        e["named_right"] += r["cause"] == r["effect"]
        e["named"][r["cause"]] = e["named"].get(r["cause"], 0) + 1
    return {
        "data_sets": len(results),
        "named_right": len(right),
        "naming_accuracy": len(right) / len(results) if results else None,
        "parameter_checks": len(pairs),
        "coverage_all": k_all / len(pairs) if pairs else None,
        "coverage_all_range95": _binomial_range(k_all, len(pairs)),
        "identifiable_checks": len(ident),
        "coverage_identifiable": k_id / len(ident) if ident else None,
        "coverage_identifiable_range95": _binomial_range(k_id, len(ident)),
        "unidentifiable_fraction": 1 - len(ident) / len(pairs) if pairs else None,
        "median_relative_width_identifiable": statistics.median(widths) if widths else None,
        "per_parameter": per_out,
        "by_effect": by_effect,
        "median_wall_time_s": statistics.median(r["wall_time_s"] for r in results) if results else None,
        "median_cpu_time_s": statistics.median(r["cpu_time_s"] for r in results) if results else None,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=70, help="number of data sets (cycling through the 7 effects)")
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--work", default="/tmp/cosim-coverage", help="folder for the data sets and per-set results")
    ap.add_argument("--duration", type=float, default=12.0, help="seconds per run")
    ap.add_argument("--summary-only", action="store_true", help="summarise the results in --work, diagnose nothing")
    args = ap.parse_args(argv)
    from independent_rig import EFFECTS, draw_truth, write_dataset

    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    res_file = work / "results.jsonl"
    done = {}
    if res_file.exists():
        for line in res_file.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[r["seed"]] = r
    results = []
    for i in range(args.sets):
        seed = args.first_seed + i
        effect = EFFECTS[i % len(EFFECTS)]
        if seed in done:
            results.append(done[seed])
            continue
        if args.summary_only:
            continue
        truth = draw_truth(seed, effect)
        folder = work / f"set{seed}_{effect}"
        if not (folder / "experiment.yaml").exists():
            write_dataset(folder, truth, seed=seed, duration_s=args.duration)
        r = _diagnose_one(folder, dict(truth))
        r["seed"] = seed
        with res_file.open("a") as fh:
            fh.write(json.dumps(r) + "\n")
        results.append(r)
        print(f"set {seed} {effect}: cause {r['cause']}, inside "
              f"{sum(c['inside'] for c in r['parameters'].values())}/{len(r['parameters'])}, {r['wall_time_s']:.0f} s",
              file=sys.stderr)
    out = {"study": "diagnose interval coverage on the independent rig model", "load_average_1min": os.getloadavg()[0]}
    out.update(summarise(results))
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
