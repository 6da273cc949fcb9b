"""Benchmark: `cosim diagnose` on a 5-run, 12 s, 1 kHz data set, on one core.

Writes a synthetic data set (cosim.diagnose.synthetic, hidden effect chosen by --seed),
runs the whole diagnosis --repeat times (pinned to one CPU, BLAS/numba single-threaded;
numba's on-disk cache is warmed by a first untimed call on a tiny data set) and prints
JSON: median wall and CPU time (CPU time is what a shared, loaded machine cannot
inflate), model-run count (one model run = one simulation of every run of
the data set), the cause found, the hidden truth, and whether the 120 s target is met.
Optionally also times the measured data set (--dataset).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

__all__ = ["main"]


def _time_once(path):
    from cosim.diagnose.dataset import load_dataset
    from cosim.diagnose.engine import diagnose

    t0 = time.perf_counter()
    c0 = time.process_time()
    ds = load_dataset(path)
    r = diagnose(ds)
    r.cpu_time_s = time.process_time() - c0
    return time.perf_counter() - t0, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="synthetic data set seed (picks the hidden effect)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dataset", default=None, help="also time this measured data set folder")
    args = ap.parse_args(argv)
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        pinned = True
    except (AttributeError, OSError):
        pinned = False

    from cosim.diagnose.synthetic import write_dataset

    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"
        write_dataset(warm, seed=args.seed, runs=((2.0, 0.01), (4.0, 0.005)), duration_s=1.0)
        _time_once(warm)  # numba compile / cache load, not timed
        data = Path(tmp) / "bench"
        truth, _ = write_dataset(data, seed=args.seed)
        times, cpus, res = [], [], None
        for _ in range(args.repeat):
            dt, res = _time_once(data)
            times.append(dt)
            cpus.append(res.cpu_time_s)
    out = {
        "benchmark": "diagnose",
        "dataset": "synthetic 5 runs x 12 s x 1 kHz",
        "seed": args.seed,
        "hidden_effect": truth,
        "cause_found": res.cause,
        "wall_time_s_median": statistics.median(times),
        "wall_times_s": times,
        "cpu_time_s_median": statistics.median(cpus),
        "model_runs": res.model_runs,
        "run_simulations": res.runs_simulated,
        "paper_ga_model_runs": 40000,
        "target_s": 120.0,
        "meets_target": statistics.median(times) < 120.0,
        "pinned_to_one_cpu": pinned,
        "load_average_1min": os.getloadavg()[0],
    }
    if args.dataset:
        dt, r = _time_once(args.dataset)
        out["measured_dataset"] = {"path": args.dataset, "wall_time_s": dt, "cpu_time_s": r.cpu_time_s,
                                   "model_runs": r.model_runs, "cause_found": r.cause}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
