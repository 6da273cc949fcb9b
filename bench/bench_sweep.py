"""Parallel efficiency of `cosim sweep` on a local Dask cluster; prints JSON.

Runs the same 8-case sweep on a 2-worker and a 1-worker LocalCluster (processes, one
thread each) in one run, alternating, ``--repeats`` times, and reports the median
sweep wall times and their ratio (target: >= 1.8). Cluster start-up is excluded from
the sweep times and reported on its own. ``cpu_share_per_worker`` is the cases' CPU
seconds / (workers x sweep wall time): near 1 means each worker had a core to itself;
well below 1 means the machine was busy with something else (the speed-up then
measures the machine, not the sweep). The control runs the same cases on plain
process pools of 2 and 1 (no dask), right after: the speed-up this machine gives at
that moment to any two processes.

Cases (``--case``):
- ``real``: the shipped trapezoid scenario (cosim.run.run_scenario) with the end time
  cut to ``--end-time`` s and the pipe diameter swept over 8 values;
- ``synthetic``: a fixed amount of pure-Python CPU work per case (``--work-s`` seconds
  on this machine, calibrated once before timing), for when the co-simulation is not
  available; ``auto`` picks ``real`` when cosim.run imports.

Usage: .venv/bin/python bench/bench_sweep.py [--case auto|real|synthetic] [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cosim.sweep import expand, local_client, parse_sweep, run_sweep  # noqa: E402

__all__ = ["main"]

D = "units.hydraulics.parameters.pipe_diameter"
DIAMETERS = [0.003, 0.0045, 0.006, 0.0075, 0.009, 0.0105, 0.012, 0.0135]


def _burn(n: int) -> float:
    acc = 0.0
    for i in range(n):
        acc += (i % 7) * 1e-9
    return acc


def synthetic_runner(data: dict, out_dir: Path) -> dict:
    """Fixed CPU work (data['work_iterations'] loop turns); a summary-shaped dict."""
    n = int(data["work_iterations"])
    acc = _burn(n)
    d = data["units"]["hydraulics"]["parameters"]["pipe_diameter"]
    return {"EF": 1.0 + 2e-5 / d**2 + acc * 0.0, "status": "ok"}


def _cases(kind: str, end_time: float, work_iterations: int):
    spec = parse_sweep(yaml.safe_dump({"scenarios": {"trapezoid": "trapezoid.yaml"}, "grid": {D: DIAMETERS}}))
    if kind == "real":
        from cosim.sweep.runner import prepare_cases, run_scenario_case

        source = REPO / "scenarios" / "trapezoid.yaml"
        base = yaml.safe_load(source.read_text())
        base["master"]["end_time_s"] = end_time
        cases = expand(spec, {"trapezoid": base}, sources={"trapezoid": source})
        return spec, prepare_cases(cases, where="bench"), run_scenario_case
    base = {"units": {"hydraulics": {"parameters": {"pipe_diameter": 0.006}}}, "work_iterations": work_iterations}
    return spec, expand(spec, {"trapezoid": base}), synthetic_runner


def _sweep_time(client, spec, cases, runner) -> tuple[float, list[float], list[str], float]:
    """Sweep wall time (s), per-case wall times, statuses, total CPU seconds of the cases."""
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        out = run_sweep(cases, Path(tmp) / "s", swept_paths=spec.swept_paths(), runner=runner, client=client,
                        progress=False)
        wall = time.perf_counter() - t0
        cpu = sum(json.loads((Path(tmp) / "s" / "cases" / r["case"] / "case.json").read_text())["cpu_time_s"] or 0.0
                  for r in out.rows)
    return wall, [float(r["wall_time_s"]) for r in out.rows], [r["status"] for r in out.rows], cpu


def _plain_pool_time(pool, cases, runner) -> float:
    """Wall time (s) of the same cases on a plain process pool (the machine's control)."""
    from cosim.sweep import run_case

    t0 = time.perf_counter()
    list(pool.map(run_case, [c.case_id for c in cases], [c.data for c in cases], [runner] * len(cases)))
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", choices=["auto", "real", "synthetic"], default="auto")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--end-time", type=float, default=6.0, help="real case: simulated seconds per case")
    ap.add_argument("--work-s", type=float, default=3.0, help="synthetic case: CPU seconds per case")
    ap.add_argument("--no-control", action="store_true",
                    help="skip the control: the same cases on plain process pools of 2 and 1 (no dask)")
    args = ap.parse_args()

    load_start = os.getloadavg()[0]
    kind = args.case
    if kind == "auto":
        try:
            import cosim.run  # noqa: F401

            kind = "real"
        except ImportError:
            kind = "synthetic"
    t0 = time.perf_counter()
    _burn(2_000_000)
    per_iter = (time.perf_counter() - t0) / 2_000_000
    iterations = int(args.work_s / per_iter)
    spec, cases, runner = _cases(kind, args.end_time, iterations)

    t0 = time.perf_counter()
    two = local_client(2)
    start_2 = time.perf_counter() - t0
    t0 = time.perf_counter()
    one = local_client(1)
    start_1 = time.perf_counter() - t0
    try:
        # warm-up: imports, numba JIT, FMU build cache in every worker process
        for c in (two, one):
            _sweep_time(c, spec, cases[:2], runner)
        t1, t2, case_times, statuses, util1, util2 = [], [], [], [], [], []
        for k in range(args.repeats):
            # alternate which goes first, so a drift in the machine's load biases neither
            if k % 2 == 0:
                w2, ct, st, cpu2 = _sweep_time(two, spec, cases, runner)
                w1, ct1, st1, cpu1 = _sweep_time(one, spec, cases, runner)
            else:
                w1, ct1, st1, cpu1 = _sweep_time(one, spec, cases, runner)
                w2, ct, st, cpu2 = _sweep_time(two, spec, cases, runner)
            t2.append(w2)
            t1.append(w1)
            util2.append(cpu2 / (2 * w2))
            util1.append(cpu1 / w1)
            case_times += ct1
            statuses += st + st1
    finally:
        for c in (two, one):
            cluster = c.cluster
            c.close()
            cluster.close()
    p1, p2 = [], []
    if not args.no_control:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(2, mp_context=ctx) as pool2, ProcessPoolExecutor(1, mp_context=ctx) as pool1:
            for pool in (pool2, pool1):
                _plain_pool_time(pool, cases[:2], runner)  # warm-up, as for the clusters
            for _ in range(args.repeats):
                p2.append(_plain_pool_time(pool2, cases, runner))
                p1.append(_plain_pool_time(pool1, cases, runner))
    m1, m2 = statistics.median(t1), statistics.median(t2)
    print(json.dumps({
        "bench": "sweep_parallel_efficiency",
        "case": kind,
        "case_detail": (f"trapezoid scenario, end_time_s={args.end_time}, pipe_diameter swept over 8 values"
                        if kind == "real" else f"pure-Python loop of {iterations} turns (~{args.work_s} s CPU)"),
        "cases": len(cases),
        "repeats": args.repeats,
        "case_wall_time_s_median": statistics.median(case_times),
        "sweep_1_worker_s": t1,
        "sweep_2_workers_s": t2,
        "sweep_1_worker_s_median": m1,
        "sweep_2_workers_s_median": m2,
        "speedup_2_vs_1": m1 / m2,
        "speedup_2_vs_1_best_of": min(t1) / min(t2),
        "cpu_share_per_worker_1_worker": util1,
        "cpu_share_per_worker_2_workers": util2,
        "target_speedup": 1.8,
        "meets_target": m1 / m2 >= 1.8,
        "cluster_start_s": {"2_workers": start_2, "1_worker": start_1},
        "control_plain_pool_1_s": p1,
        "control_plain_pool_2_s": p2,
        "control_speedup_2_vs_1": (statistics.median(p1) / statistics.median(p2)) if p1 else None,
        "all_ok": all(s == "ok" for s in statuses),
        "cpu_count": os.cpu_count(),
        "load_avg_1min_at_start": load_start,
        "load_avg_1min_at_end": os.getloadavg()[0],
        "python": platform.python_version(),
    }, indent=2))


if __name__ == "__main__":
    main()
