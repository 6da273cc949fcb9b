"""Benchmark of the co-simulation master's own cost per macro step; prints JSON.

Master runs are timed by their loop alone (RunResult.loop_time_s), so the setup (FMU
instantiation, transition matrices) is not in the per-step cost. Three measurements, each repeated ``--rounds`` times interleaved (so machine load hits
all of them alike) and reported as medians, in microseconds per macro step (wall time):

1. scripted: two LinearUnits (tests' two-mass system), jacobi + constant. ``units_step``
   is a bare loop calling the units' ``step``; ``master_overhead`` = master - units_step.
2. fmu: two FMUs through cosim.units.fmu (default: the sample pythonfmu mass and
   spring-damper; ``--fmu-a/--fmu-b`` replace them, e.g. the hydraulic FMU). Besides
   the full master run: ``do_step`` (bare loop of the units' doStep), ``exchange``
   (bare loop of the compiled getters/setters the master uses, i.e. the FMU get/set
   calls themselves), so ``master_overhead`` = master - do_step (everything outside the
   units' own stepping) and ``bookkeeping`` = master - do_step - exchange (the master's
   Python). Ratios are to do_step per FMU and per step.
3. ecospy (the C++ ecos engine from PyPI) on the same two FMUs, same parameters,
   connections and step: wall time per step and the largest difference of the
   connected outputs from ours at checkpoints (both jacobi with constant extrapolation
   semantics: each FMU gets the other's outputs from the previous communication point).

Usage: python bench/bench_master.py [--steps N] [--rounds R] [--macro-step H]
       [--fmu-a PATH --fmu-b PATH --connections JSON --parameters JSON]
connections: list of ["a.out", "b.in"] pairs with unit names "a" and "b";
parameters: {"a": {...}, "b": {...}}.
"""
from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.connections import connect  # noqa: E402
from cosim.master import Master, System  # noqa: E402

__all__ = ["main"]

DEFAULT_CONNECTIONS = [["b.force", "a.force"], ["a.velocity", "b.velocity"]]
DEFAULT_COMPARE = ["a.position", "a.velocity", "b.extension"]
DEFAULT_PARAMETERS = {
    "a": {"mass": 2.0, "x0": 0.1},
    "b": {"stiffness": 50.0, "damping": 0.8, "extension0": 0.1},
}


def _timed(fn) -> tuple[float, float]:
    """(wall s, process CPU s) of fn()."""
    gc.collect()
    gc.disable()
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        return time.perf_counter() - t0, time.process_time() - c0
    finally:
        gc.enable()


def _marginal(make_master, steps: int, h: float) -> float:
    """Wall time of ``steps`` macro steps, the master's loop alone (RunResult.loop_time_s:
    no setup, instantiation or first-call compilation inside the FMUs' setup)."""
    gc.collect()
    gc.disable()
    try:
        r = make_master().run(steps * h)
    finally:
        gc.enable()
    if not r.ok:
        raise RuntimeError(f"benchmark run failed: {r.message}")
    return r.loop_time_s, r.loop_cpu_s


def bench_scripted(steps: int, h: float) -> dict:
    from cosim.units.scripted import TwoMassParameters, two_mass_split

    p = TwoMassParameters()

    def system():
        a, b = two_mass_split(p)
        conns = connect("mass2.force", "mass1.force") + connect("mass1.velocity", "mass2.port_velocity")
        return System(units=[a, b], connections=conns), a, b

    def master_run():
        return _marginal(lambda: Master(system()[0], macro_step=h), steps, h)

    def units_only():
        _, a, b = system()
        for u in (a, b):
            u.setup(0.0)
            u.initialize()
        a.step(0.0, h)  # fill the transition cache as the master's first step does
        b.step(0.0, h)

        def loop():
            sa, sb = a.step, b.step
            for n in range(steps):
                t = n * h
                sa(t, h)
                sb(t, h)

        return _timed(loop)

    def exchange_only():
        s, a, b = system()
        for u in (a, b):
            u.setup(0.0)
            u.initialize()
        ga = a.make_getter(["velocity"])  # the connected outputs, as the master reads them
        gb = b.make_getter(["force"])
        sa, sb = a.make_setter(["force"]), b.make_setter(["port_velocity"])

        def loop():
            va, vb = [0.0], [0.0]
            for _ in range(steps):
                sa(va)
                sb(vb)
                ga()
                gb()

        return _timed(loop)

    return {"master": master_run, "units_step": units_only, "exchange": exchange_only}


def _fmu_system(paths, connections, parameters):
    from cosim.units.fmu import FMUUnit

    a = FMUUnit(paths[0], name="a", parameters=parameters.get("a", {}))
    b = FMUUnit(paths[1], name="b", parameters=parameters.get("b", {}))
    conns = [c for s, t in connections for c in connect(s, t)]
    return System(units=[a, b], connections=conns), a, b


def bench_fmu(paths, connections, parameters, steps: int, h: float) -> dict:
    def master_run(extrapolation="constant", record=False):
        feed = ["b"] if extrapolation != "constant" else []
        tmpdir = tempfile.TemporaryDirectory(prefix="bench_rec_") if record else None

        def make():
            obs = []
            if record:
                from cosim.observers import Recorder

                obs = [Recorder(Path(tmpdir.name) / "ts.parquet", flush_every=1000)]
            return Master(_fmu_system(paths, connections, parameters)[0], macro_step=h, extrapolation=extrapolation,
                          feedthrough=feed, observers=obs)

        dt = _marginal(make, steps, h)
        if tmpdir is not None:
            tmpdir.cleanup()
        return dt

    def prepared():
        s, a, b = _fmu_system(paths, connections, parameters)
        for u in (a, b):
            u.setup(0.0)
        for u in (a, b):
            u.initialize()
        return s, a, b

    def do_step_only():
        s, a, b = prepared()

        def loop():
            sa, sb = a.step, b.step
            for n in range(steps):
                t = n * h
                sa(t, h)
                sb(t, h)

        dt = _timed(loop)
        a.terminate()
        b.terminate()
        return dt

    def exchange_only():
        s, a, b = prepared()
        ins = {"a": [], "b": []}
        outs = {"a": set(), "b": set()}
        for c in s.connections:
            ins[c.target_unit].append(c.target_var)
            outs[c.source_unit].add(c.source_var)
        units = {"a": a, "b": b}
        ordered = {k: [n for n, v in units[k].variables().items() if v.causality == "output" and n in outs[k]] for k in units}
        getters = [units[k].make_getter(ordered[k]) for k in ("a", "b")]
        setters = [(units[k].make_setter(ins[k]), [0.0] * len(ins[k])) for k in ("a", "b") if ins[k]]

        def loop():
            ga, gb = getters
            for _ in range(steps):
                for st, vals in setters:
                    st(vals)
                ga()
                gb()

        dt = _timed(loop)
        a.terminate()
        b.terminate()
        return dt

    return {
        "master": master_run,
        "master_linear_feedthrough": lambda: master_run("linear"),
        "master_recorder": lambda: master_run(record=True),
        "do_step": do_step_only,
        "exchange": exchange_only,
    }


def ecospy_available() -> tuple[bool, str]:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "vendor"))
    try:
        from ecos_preload import preload_tbb  # libtbb.so.12 from the `tbb` wheel

        preload_tbb()
        import ecospy  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure (missing libtbb12) is reported, not raised
        return False, f"{type(exc).__name__}: {exc}"
    return True, ""


def _ecos_sim(paths, connections, parameters, h):
    from ecospy import EcosSimulation, EcosSimulationStructure

    ss = EcosSimulationStructure()
    ss.add_model("a", str(paths[0]))
    ss.add_model("b", str(paths[1]))
    for s, t in connections:
        ss.make_real_connection(s.replace(".", "::", 1), t.replace(".", "::", 1))
    flat = {f"{u}::{k}": float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
            for u, d in parameters.items() for k, v in d.items()}
    ss.add_parameter_set("init", flat)
    sim = EcosSimulation(structure=ss, step_size=h)
    sim.init(parameter_set="init")
    return sim, ss


def bench_ecospy(paths, connections, parameters, steps: int, h: float) -> dict:
    def run():
        sim, ss = _ecos_sim(paths, connections, parameters, h)
        dt = _timed(lambda: sim.step(steps))
        sim.terminate()
        sim.free()
        ss.free()
        return dt

    return {"ecospy": run}


def compare_results(paths, connections, parameters, steps: int, h: float, compare=None, checkpoints: int = 10) -> dict:
    """Largest |ours - ecospy| over ``compare`` (default: connected outputs) at ``checkpoints`` times.

    A connected output with direct feedthrough (the spring-damper's force depends on the
    velocity input) differs by design at a checkpoint: ecos reads it after the next
    inputs were set, we right after doStep; states (positions, velocities, extensions)
    are the like-for-like comparison."""
    names = list(compare) if compare else sorted({s for s, _ in connections})
    every = max(1, steps // checkpoints)
    sim, ss = _ecos_sim(paths, connections, parameters, h)
    theirs = []
    for _ in range(checkpoints):
        sim.step(every)
        theirs.append([sim.get_real(n.replace(".", "::", 1)) for n in names])
    sim.terminate()
    sim.free()
    ss.free()

    class Pick:
        def __init__(self):
            self.rows = []
            self.idx = []

        def needs(self, available):
            return names

        def start(self, info):
            self.idx = [info.columns.index(n) for n in names]

        def observe(self, n, t, row):
            if n > 0 and n % every == 0:
                self.rows.append([row[i] for i in self.idx])

        def finish(self, result):
            pass

    s, _, _ = _fmu_system(paths, connections, parameters)
    pick = Pick()
    Master(s, macro_step=h, observers=[pick]).run(every * checkpoints * h)
    diffs = [abs(x - y) for r1, r2 in zip(pick.rows, theirs) for x, y in zip(r1, r2)]
    scale = max(abs(y) for r in theirs for y in r) or 1.0
    return {
        "compared": names,
        "checkpoints": len(theirs),
        "max_abs_diff": max(diffs) if diffs else None,
        "max_abs_value": scale,
        "final_ours": pick.rows[-1] if pick.rows else None,
        "final_ecospy": theirs[-1],
    }


def _medians(tasks: dict, rounds: int, steps: int):
    """Per task: median wall, min wall, median CPU (us per step) and the raw wall samples."""
    wall: dict[str, list[float]] = {k: [] for k in tasks}
    cpu: dict[str, list[float]] = {k: [] for k in tasks}
    for _ in range(rounds):
        for k, fn in tasks.items():
            w, c = fn()
            wall[k].append(w / steps * 1e6)
            cpu[k].append(c / steps * 1e6)
    return (
        {k: statistics.median(v) for k, v in wall.items()},
        {k: min(v) for k, v in wall.items()},
        {k: statistics.median(v) for k, v in cpu.items()},
        {k: [round(x, 3) for x in v] for k, v in wall.items()},
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--macro-step", type=float, default=1e-3)
    ap.add_argument("--fmu-a", type=Path, default=None)
    ap.add_argument("--fmu-b", type=Path, default=None)
    ap.add_argument("--connections", type=str, default=None, help="JSON list of [source, target]")
    ap.add_argument("--parameters", type=str, default=None, help="JSON {unit: {name: value}}")
    ap.add_argument("--compare", type=str, default=None, help="JSON list of 'unit.output' to compare with ecospy")
    args = ap.parse_args(argv)
    steps, h, rounds = args.steps, args.macro_step, args.rounds

    tmp = tempfile.TemporaryDirectory(prefix="bench_master_")
    if args.fmu_a is None or args.fmu_b is None:
        from cosim.units.fmu_samples import build_sample_fmus

        built = build_sample_fmus(tmp.name)
        paths = (args.fmu_a or built["mass"], args.fmu_b or built["spring"])
    else:
        paths = (args.fmu_a, args.fmu_b)
    connections = json.loads(args.connections) if args.connections else DEFAULT_CONNECTIONS
    parameters = json.loads(args.parameters) if args.parameters else DEFAULT_PARAMETERS
    if args.compare:
        compare = json.loads(args.compare)
    elif args.fmu_a is None and args.fmu_b is None:
        compare = DEFAULT_COMPARE
    else:
        compare = None

    tasks: dict = {}
    tasks.update({f"scripted.{k}": v for k, v in bench_scripted(steps, h).items()})
    tasks.update({f"fmu.{k}": v for k, v in bench_fmu(paths, connections, parameters, steps, h).items()})
    eco_ok, eco_why = ecospy_available()
    if eco_ok:
        tasks.update(bench_ecospy(paths, connections, parameters, steps, h))
    med, best, cpu, raw = _medians(tasks, rounds, steps)

    sc_over = med["scripted.master"] - med["scripted.units_step"]
    sc_book = sc_over - med["scripted.exchange"]
    fmu_over = med["fmu.master"] - med["fmu.do_step"]
    book = fmu_over - med["fmu.exchange"]
    per_fmu_step = med["fmu.do_step"] / 2
    out = {
        "what": "master cost per macro step, us (median wall time of interleaved rounds; 'cpu': median process CPU time)",
        "steps": steps,
        "rounds": rounds,
        "macro_step_s": h,
        "fmus": [str(p) for p in paths],
        "scripted": {
            "master_us": med["scripted.master"],
            "units_step_us": med["scripted.units_step"],
            "exchange_us": med["scripted.exchange"],
            "master_overhead_us": sc_over,
            "bookkeeping_us": sc_book,
            "overhead_over_units_step": sc_over / med["scripted.units_step"],
        },
        "fmu": {
            "master_us": med["fmu.master"],
            "master_linear_extrapolation_feedthrough_us": med["fmu.master_linear_feedthrough"],
            "master_with_parquet_recorder_us": med["fmu.master_recorder"],
            "do_step_us_both": med["fmu.do_step"],
            "do_step_us_per_fmu": per_fmu_step,
            "exchange_us": med["fmu.exchange"],
            "master_overhead_us": fmu_over,
            "bookkeeping_us": book,
            "overhead_over_do_step_both": fmu_over / med["fmu.do_step"],
            "bookkeeping_over_do_step_both": book / med["fmu.do_step"],
            "bookkeeping_over_reference_fmu_step_17us": book / 17.0,
        },
        "min_wall_us": best,
        "median_cpu_us": cpu,
        "cpu": {
            "scripted_master_us": cpu["scripted.master"],
            "scripted_units_step_us": cpu["scripted.units_step"],
            "scripted_exchange_us": cpu["scripted.exchange"],
            "scripted_bookkeeping_us": cpu["scripted.master"] - cpu["scripted.units_step"] - cpu["scripted.exchange"],
            "fmu_master_us": cpu["fmu.master"],
            "fmu_do_step_us_both": cpu["fmu.do_step"],
            "fmu_exchange_us": cpu["fmu.exchange"],
            "fmu_bookkeeping_us": cpu["fmu.master"] - cpu["fmu.do_step"] - cpu["fmu.exchange"],
            "fmu_bookkeeping_over_do_step_per_fmu": (cpu["fmu.master"] - cpu["fmu.do_step"] - cpu["fmu.exchange"])
            / (cpu["fmu.do_step"] / 2),
            "ecospy_us": cpu.get("ecospy"),
            "ours_over_ecospy": cpu["fmu.master"] / cpu["ecospy"] if "ecospy" in cpu else None,
        },
        "raw_wall_us": raw,
    }
    if eco_ok:
        out["ecospy"] = {
            "us_per_step": med["ecospy"],
            "ours_over_ecospy": med["fmu.master"] / med["ecospy"],
            "min_wall_us_per_step": best["ecospy"],
            "ours_over_ecospy_min": best["fmu.master"] / best["ecospy"],
            "results": compare_results(paths, connections, parameters, min(steps, 5000), h, compare=compare),
        }
    else:
        out["ecospy"] = {"available": False, "reason": eco_why,
                         "needs": "pip install ecospy; Debian libtbb12 (apt-get install -y libtbb12)"}
    print(json.dumps(out, indent=2))
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
