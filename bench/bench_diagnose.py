"""Benchmark: `cosim diagnose` on a 5-run, 12 s, 1 kHz data set.

Writes a data set with the independent rig model (tests/cosim/diagnose/independent_rig.py,
hidden effect chosen by --seed), runs the whole diagnosis --repeat times (--jobs 1:
pinned to one CPU; BLAS single-threaded either way; numba's on-disk cache is warmed by a
first untimed call on a tiny data set) and prints JSON: median wall and CPU time of
this process (CPU time is what a shared, loaded machine inflates least; with --jobs 2 the
workers' CPU is not in it), model-run count (one model run = one simulation of every
run of the data set), the cause found, the hidden truth, whether the 60 s target is met,
and the 1-minute load average before and after. Optionally also times a measured data
set (--dataset).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

__all__ = ["main"]


ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 60.0


def _time_once(path, jobs=1):
    from cosim.diagnose.dataset import load_dataset
    from cosim.diagnose.engine import diagnose

    t0 = time.perf_counter()
    c0 = time.process_time()
    ds = load_dataset(path)
    r = diagnose(ds, jobs=jobs)
    r.cpu_time_s = time.process_time() - c0
    return time.perf_counter() - t0, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="synthetic data set seed (picks the hidden effect)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dataset", default=None, help="also time this measured data set folder")
    ap.add_argument("--jobs", type=int, default=1, help="processes for the candidate fits (1: pinned to one CPU)")
    args = ap.parse_args(argv)
    pinned = False
    if args.jobs <= 1:
        try:
            os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
            pinned = True
        except (AttributeError, OSError):
            pass
    sys.path.insert(0, str(ROOT / "tests" / "cosim" / "diagnose"))
    from independent_rig import EFFECTS, draw_truth, write_dataset

    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        write_dataset(warm, draw_truth(args.seed, "none"), seed=args.seed, runs=((2.0, 0.01), (4.0, 0.005)), duration_s=1.0)
        _time_once(warm, args.jobs)  # numba compile / cache load, not timed
        data = Path(tmp) / "bench"
        truth = EFFECTS[args.seed % len(EFFECTS)]
        write_dataset(data, draw_truth(args.seed, truth), seed=args.seed)
        times, cpus, res = [], [], None
        for _ in range(args.repeat):
            dt, res = _time_once(data, args.jobs)
            times.append(dt)
            cpus.append(res.cpu_time_s)
    out = {
        "benchmark": "diagnose",
        "dataset": "independent rig model, 5 runs x 12 s x 1 kHz",
        "jobs": args.jobs,
        "seed": args.seed,
        "hidden_effect": truth,
        "cause_found": res.cause,
        "wall_time_s_median": statistics.median(times),
        "wall_times_s": times,
        "cpu_time_s_median": statistics.median(cpus),
        "model_runs": res.model_runs,
        "run_simulations": res.runs_simulated,
        "paper_ga_model_runs": 40000,
        "target_s": TARGET_S,
        "meets_target": statistics.median(times) <= TARGET_S,
        "pinned_to_one_cpu": pinned,
        "load_average_1min_before": load_before,
        "load_average_1min_after": os.getloadavg()[0],
    }
    if args.dataset:
        dt, r = _time_once(args.dataset, args.jobs)
        out["measured_dataset"] = {"path": args.dataset, "wall_time_s": dt, "cpu_time_s": r.cpu_time_s,
                                   "model_runs": r.model_runs, "cause_found": r.cause}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
