"""Cost of `cosim run` end to end, its start-up, and the master loop against the units' own stepping.

Prints JSON (times in s, wall clock, medians of --repeat runs; the load average at start
and end beside them). Measurements:

1. ``end_to_end``: the real `cosim run SCENARIO --no-plots --no-progress` in a new
   process per run (load, check, build, run, outputs), per track (--tracks band,chain;
   ``--set units.chassis.track=...``), numba and FMU caches warm (one unmeasured run
   first). ``real_time_factor`` = simulated time / that wall time (``_cpu``: / the
   process's CPU time, user + system, steadier on a shared machine); ``master`` the run's
   own summary (master wall time and its real-time factor), ``communication_steps`` and
   ``rejected_steps`` (a variable-step algorithm's). ``plots_s``: the five PNGs of
   one band run, timed apart. ``end_to_end_bytecode_cache`` (band): the same with Python's
   bytecode cache on, as on a user's machine (this sandbox sets PYTHONDONTWRITEBYTECODE=1,
   so each process there compiles the project's sources anew; see 2.).
2. ``first_macro_step``: a new `cosim run` of a single macro step (end_time = one macro
   step): ``to_first_step_s``, the time from the process's start (the kernel's record,
   /proc) to its first macro step, and ``cpu_to_first_step_s``, the process's CPU time by
   then (what the machine's load does not inflate); ``process_wall_s`` the whole process
   (one step, its tiny outputs, exit the way `cosim` exits: cosim.cli.entry's os._exit). ``env_as_is``: this environment (the sandbox sets
   PYTHONDONTWRITEBYTECODE=1, so every process compiles the project's sources anew);
   ``bytecode_cache``: with Python's bytecode cache on, as on a user's machine (caches
   under ~/.cache/hydrocosim/pycache, filled by one unmeasured run). ``startup_phases``:
   one fresh process timing its own imports, scenario load, unit building and the FMU's
   setup/initialise.
3. ``loop_vs_units`` (per track, in a fresh process): the scenario run through
   cosim.run.run_scenario with the units' steppers timed: ``chassis_step_s`` (the
   chassis' do_step), ``fmu_do_step_s`` (fmi2DoStep through the FMI boundary) and
   ``fmu_physics_s`` (the circuit's own step inside the FMU, timed by wrapping the physics
   module the FMU imported). ``loop_s`` is the master's loop (RunResult.loop_time_s);
   ``ratio_loop_over_units`` = loop_s / (fmu_physics_s + chassis_step_s) (issue 11's
   measure; 1.0 would be a master costing nothing), ``ratio_loop_over_unit_steps`` uses
   fmu_do_step_s instead. The timers cost ~0.1 us per call, included in the units'
   times. A run that took the compiled loop (cosim.algorithms.compiled: the units are not
   stepped through their interfaces) has ``compiled_loop`` true; its units' own stepping
   is then ``units_replay_s``: both kernels stepped, in one numba loop from the run's
   initial arrays, on the inputs every accepted step recorded (``replay_exact``: the
   replay ends on the run's last outputs, bit for bit); the rejected trials are not
   recorded, ``ratio_loop_over_units_with_rejected_estimate`` counts them at the accepted
   steps' mean cost; ``units_replay_with_outputs_s`` also evaluates each unit's outputs
   once a step (what any master reads: the FMU's forces from its state), and
   ``ratio_loop_over_units_with_outputs`` is the loop over that (rejected trials estimated). ``--clock cpu`` times the loop and the units in process CPU time instead
   (steadier when other jobs load the machine).

--baseline DIR: every measurement also runs on another checkout of the project with this
venv (e.g. the commit before a change: ``git archive C | tar -x -C DIR``), alternating
with this one run by run so both see the same machine load; the output then has
``this``, ``baseline`` and ``ratio`` (this / baseline of each median). Other options:
--scenario (default scenarios/trapezoid.yaml), --end-time (default: the scenario's),
--set KEY=VALUE (every run, e.g. master.macro_step_s=1e-3), --skip e2e,first,loop,sweep,plots,
--own-scenario (each checkout runs its own copy of the scenario: its shipped settings).

4. ``sweep_worker``: a real `dask scheduler` and `dask worker --nworkers 2 --nthreads 1`
   (new processes of the measured code), then `cosim sweep --scheduler` of --sweep-cases
   trapezoid cases of --sweep-end-time s (the pipe diameter swept): per case, from its
   case.json, the runner's wall time on its worker, the master's run (summary
   wall_time_s) and loop; ``overhead_s`` = case wall - master run, reported for each
   worker's first case and the later ones (the measure of issue 11: <= 0.5 s).

Usage: .venv/bin/python bench/bench_run.py [--tracks band,chain] [--repeat 3] [--baseline DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if __name__ == "__main__" and "--in-process-loop" in sys.argv:  # measured code first on the path
    sys.path.insert(0, sys.argv[sys.argv.index("--code") + 1] if "--code" in sys.argv else str(ROOT))

__all__ = ["main"]

_COSIM = str(Path(sys.executable).with_name("cosim"))
_PHASES_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
from pathlib import Path
import cosim.run as R
from cosim.scenario import load_scenario
t1 = time.perf_counter()
sc = load_scenario(Path(sys.argv[1]))
fmu = R.builtin_fmu_path()
t2 = time.perf_counter()
try:
    units = R.build_units(sc)
except TypeError:  # an older checkout: build_units(scenario, fmu_path)
    units = R.build_units(sc, fmu)
t3 = time.perf_counter()
h = units["hydraulics"]; h.setup(0.0); h.initialize()
t4 = time.perf_counter()
units["chassis"].setup(0.0); units["chassis"].initialize()
t5 = time.perf_counter()
for u in units.values():
    u.terminate()
print(json.dumps({"imports_s": t1 - t0, "scenario_load_s": t2 - t1, "units_build_s": t3 - t2,
                  "fmu_setup_initialize_s": t4 - t3, "chassis_setup_initialize_s": t5 - t4}))
"""


def _env(code: Path) -> dict:
    """Environment of a process running checkout `code` with this venv."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(code)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))


def _sets(args: argparse.Namespace, extra: dict[str, str]) -> list[str]:
    out: list[str] = []
    for kv in list(args.set) + [f"{k}={v}" for k, v in extra.items()]:
        out += ["--set", kv]
    return out


def _scenario(args: argparse.Namespace, code: Path) -> Path:
    """The scenario a checkout runs: args.scenario, or with --own-scenario its own copy."""
    if getattr(args, "own_scenario", False) and args.scenario.is_relative_to(ROOT):
        return code / args.scenario.relative_to(ROOT)
    return args.scenario


def _cosim_run(code: Path, scenario: Path, sets: list[str], out_dir: Path | None = None,
               env: dict | None = None) -> tuple[float, dict]:
    """Wall time (s) of one `cosim run` process of checkout `code` and its summary.json
    (env: the process's environment, default _env(code))."""
    with tempfile.TemporaryDirectory() as d:
        out = out_dir or Path(d) / "run"
        t0 = time.perf_counter()
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        res = subprocess.run([_COSIM, "run", str(scenario), "--out", str(out), "--no-plots", "--no-progress", *sets],
                             capture_output=True, text=True, cwd=code, env=env or _env(code))
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if res.returncode != 0:
            raise RuntimeError(f"cosim run failed ({res.returncode}): {res.stderr[-2000:]}")
        summary = json.loads((out / "summary.json").read_text())
        # the process's CPU time (user + system): what one free core would take on a shared machine
        summary["_cpu_s"] = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
        return wall, summary


def _alternate(codes: list[Path], repeat: int, one) -> list[list]:
    """one(code) for each code, repeat times, alternating; the results per code."""
    got: list[list] = [[] for _ in codes]
    for _ in range(repeat):
        for k, code in enumerate(codes):
            got[k].append(one(code))
    return got


def end_to_end(args: argparse.Namespace, codes: list[Path], track: str, bytecode: bool = False) -> list[dict]:
    """bytecode: with Python's bytecode cache on (as on a user's machine; _bytecode_env,
    filled by one unmeasured run first) instead of this environment as it is."""
    sets = _sets(args, {"units.chassis.track": track} | ({"master.end_time_s": str(args.end_time)} if args.end_time else {}))
    make_env = _bytecode_env if bytecode else _env
    if bytecode:
        for code in codes:
            _cosim_run(code, _scenario(args, code), sets, env=make_env(code))
    out = []
    for runs in _alternate(codes, args.repeat,
                           lambda code: _cosim_run(code, _scenario(args, code), sets, env=make_env(code))):
        walls = [w for w, _ in runs]
        masters = [s["wall_time_s"] for _, s in runs]
        cpus = [s["_cpu_s"] for _, s in runs]
        summ = runs[-1][1]
        sim = summ["simulated_time_s"]
        med = statistics.median(walls)
        out.append({"wall_s_median": med, "wall_s_runs": walls, "simulated_s": sim, "real_time_factor": sim / med,
                    "cpu_s_median": statistics.median(cpus), "cpu_s_runs": cpus,
                    "real_time_factor_cpu": sim / statistics.median(cpus),
                    "master_wall_s_median": statistics.median(masters),
                    "real_time_factor_master": sim / statistics.median(masters),
                    "EF": summ.get("EF"), "stop_contacts": len(summ.get("breakdowns") or []),
                    "communication_steps": summ.get("steps"),
                    "rejected_steps": ((summ.get("master") or {}).get("algorithm_state") or {}).get("rejected")})
    return out


_FIRST_STEP_PROBE = r"""
import json, os, sys, time
def since_start():  # s since this process started (the kernel's start time, 10 ms ticks)
    with open("/proc/self/stat") as f:
        ticks = int(f.read().rpartition(")")[2].split()[19])
    with open("/proc/uptime") as f:
        return float(f.read().split()[0]) - ticks / os.sysconf("SC_CLK_TCK")
first = {}
import cosim.cli as cli
run_main = cli.main
def main_then_report(argv=None):
    # cosim.core imported here, inside the entry: what the entry sets up before numpy loads applies
    try:
        import cosim.core as C
    except ImportError:  # an older checkout: Core lived in cosim.master
        import cosim.master as C
    start = C.Core.start
    def timed_start(self, *a, **k):  # the initial exchange: the last thing before the first macro step
        r = start(self, *a, **k)
        first.setdefault("wall", since_start()); first.setdefault("cpu", time.process_time())
        return r
    C.Core.start = timed_start
    rc = run_main(argv)
    print(json.dumps({"rc": rc, "to_first_step_s": first.get("wall"), "cpu_to_first_step_s": first.get("cpu")}), flush=True)
    return rc
cli.main = main_then_report
cli.entry()  # and leave as `cosim` does (os._exit), not through the interpreter's finalisation (~0.15 s more)
"""


def _bytecode_env(code: Path) -> dict:
    """_env with Python's bytecode cache on (PYTHONDONTWRITEBYTECODE unset, caches under the
    user cache), as on a user's machine; this sandbox sets PYTHONDONTWRITEBYTECODE=1."""
    env = _env(code)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(Path.home() / ".cache" / "hydrocosim" / "pycache")
    return env


def _first_step_once(code: Path, scenario: Path, sets: list[str], env: dict) -> dict:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-c", _FIRST_STEP_PROBE, "run", str(scenario), "--out", str(Path(d) / "r"),
                              "--no-plots", "--no-progress", *sets], capture_output=True, text=True, cwd=code, env=env)
        wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"first-step probe failed: {res.stderr[-2000:]}")
    return json.loads(res.stdout.strip().splitlines()[-1]) | {"process_wall_s": wall}


def first_macro_step(args: argparse.Namespace, codes: list[Path]) -> list[dict]:
    """A new `cosim run` of one macro step: the time from the process's start to its first
    macro step (wall and the process's CPU), and the whole process (plus writing its tiny
    outputs and exiting); as this environment is and with the bytecode cache on."""
    from cosim.scenario import load_scenario

    h = max(load_scenario(_scenario(args, code)).master.macro_step_s for code in codes)
    for kv in args.set:
        if kv.startswith("master.macro_step_s="):
            h = float(kv.split("=", 1)[1])
    sets = _sets(args, {"master.end_time_s": repr(h)})
    variants = {"env_as_is": _env}
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        variants["bytecode_cache"] = _bytecode_env
        for code in codes:  # fill the bytecode cache once, unmeasured
            _first_step_once(code, _scenario(args, code), sets, _bytecode_env(code))
    out = [{} for _ in codes]
    for name, make_env in variants.items():
        runs = _alternate(codes, args.repeat, lambda code: _first_step_once(code, _scenario(args, code), sets, make_env(code)))
        for k, rs in enumerate(runs):
            out[k][name] = {key + "_median": (statistics.median(v) if (v := [r[key] for r in rs if r[key] is not None])
                                               else None)
                            for key in ("to_first_step_s", "cpu_to_first_step_s", "process_wall_s")}
            out[k][name]["to_first_step_s_runs"] = [r["to_first_step_s"] for r in rs]
    for k, code in enumerate(codes):
        res = subprocess.run([sys.executable, "-c", _PHASES_PROBE, str(_scenario(args, code))], capture_output=True, text=True,
                             cwd=code, env=_env(code))
        out[k]["startup_phases"] = (json.loads(res.stdout.strip().splitlines()[-1]) if res.returncode == 0
                                    else {"error": res.stderr[-1000:]})
    return out


def _timed(fn, acc: list[float], clock):
    """fn wrapped to add its time to acc[0] and count its calls in acc[1]."""

    def timed(*args):
        t0 = clock()
        try:
            return fn(*args)
        finally:
            acc[0] += clock() - t0
            acc[1] += 1

    return timed


def _timed_stepper(unit, acc: list[float], clock) -> None:
    make = unit.make_stepper
    unit.make_stepper = lambda: _timed(make(), acc, clock)


def _physics_package(fmu_path: Path) -> str:
    with zipfile.ZipFile(fmu_path) as z:
        return json.loads(z.read("resources/manifest.json"))["physics_package"]


def _time_fmu_physics(unit, pkg: str, acc: list[float], clock) -> None:
    """After the FMU's setup (which imports its physics), wrap Circuit.step of that module."""
    setup = unit.setup

    def timed_setup(t0: float) -> None:
        setup(t0)
        cls = sys.modules[f"{pkg}.circuit"].Circuit
        step = cls.__dict__.get("_bench_untimed_step", cls.step)
        cls._bench_untimed_step = step
        cls.step = _timed(step, acc, clock)

    unit.setup = timed_setup


class _LoopTime:
    """Observer keeping the master's loop times (RunResult.loop_time_s / loop_cpu_s) from finish()."""

    loop_s = loop_cpu_s = float("nan")

    def needs(self, available: list[str]) -> list[str]:
        return []

    def start(self, info) -> None:
        pass

    def observe(self, n: int, t: float, row: list) -> None:
        pass

    def observe_block(self, rows) -> None:
        pass

    def finish(self, result) -> None:
        self.loop_s = result.loop_time_s
        self.loop_cpu_s = result.loop_cpu_s


_REPLAY = '''"""Generated by bench/bench_run.py: the two kernels stepped on a run's recorded inputs."""
import math

from numba import njit

from {a} import kout as out_a, kstep as step_a
from {b} import kout as out_b, kstep as step_b


@njit(cache=True)
def replay(sa, fa, ia, ua, sb, fb, ib, ub, rows, ca, cb, sub, adaptive, ref, tick, ya, yb, outputs):
    for r in range(1, rows.shape[0]):
        t = rows[r - 1, 0]
        hh = int(round((rows[r, 0] - t) / tick)) * tick
        for j in range(ca.shape[0]):
            ua[ca[j, 1]] = rows[r, ca[j, 0]]
        n = max(1, math.ceil(sub[0] * hh / ref - 1e-9)) if adaptive else sub[0]
        hs = hh / n
        for q in range(n):
            step_a(sa, fa, ia, ua, hs, t + q * hs)
        for j in range(cb.shape[0]):
            ub[cb[j, 1]] = rows[r, cb[j, 0]]
        n = max(1, math.ceil(sub[1] * hh / ref - 1e-9)) if adaptive else sub[1]
        hs = hh / n
        for q in range(n):
            step_b(sb, fb, ib, ub, hs, t + q * hs)
        if outputs:  # each unit's outputs once a step, as any master reads them
            out_a(sa, fa, ia, ua, ya)
            out_b(sb, fb, ib, ub, yb)
    out_a(sa, fa, ia, ua, ya)
    out_b(sb, fb, ib, ub, yb)
'''


class _Rows:
    """Every row of the run (a block observer: the compiled loop stays on)."""

    def start(self, info) -> None:
        self.blocks = []

    def observe_block(self, rows) -> None:
        self.blocks.append(rows.copy())

    def finish(self, result) -> None:
        pass


def _copies(k) -> tuple:
    """Fresh copies of a kernel's state and inputs, the inputs a view of the state where they are one."""
    import numpy as np

    st = k.state.copy()
    if np.shares_memory(k.inputs, k.state):
        off = (k.inputs.ctypes.data - k.state.ctypes.data) // k.state.itemsize
        return st, st[off:off + len(k.inputs)]
    return st, k.inputs.copy()


def _replay_units(cc, init, rows, tick: float, clock, repeat: int = 3, outputs: bool = False) -> tuple[float, bool]:
    """The units' own stepping in the compiled loop: both kernels stepped, from the run's initial
    arrays, on the inputs each accepted step recorded (rejected trials left out), in one numba
    loop (outputs: each unit's outputs evaluated once a step too); (median wall of ``repeat``
    replays, whether the replay ends on the run's last outputs)."""
    import numpy as np
    from cosim.algorithms.compiled import generated_module

    a, b = cc.kernels
    mod = generated_module("bench_replay", _REPLAY.format(a=a.module, b=b.module), (*a.files, *b.files))
    cmap = cc.t["cmap"]
    ca = np.array([(c, i) for c, (kind, i) in enumerate(cmap) if kind == 3], dtype=np.int64).reshape(-1, 2)
    cb = np.array([(c, i) for c, (kind, i) in enumerate(cmap) if kind == 4], dtype=np.int64).reshape(-1, 2)
    control = cc.plan.adaptive  # None: fixed step
    adaptive = control is not None
    times, exact = [], True
    for _ in range(repeat + 1):  # the first also compiles (or loads) the replay
        (sa, ua), (sb, ub) = _copies(init[0]), _copies(init[1])
        ya, yb = np.zeros(a.n_outputs), np.zeros(b.n_outputs)
        t0 = clock()
        mod.replay(sa, a.fpar, a.ipar, ua, sb, b.fpar, b.ipar, ub, rows, ca, cb, cc.t["sub"], adaptive,
                   control.reference_s if adaptive else 1.0, tick, ya, yb, outputs)
        times.append(clock() - t0)
        last = rows[-1]
        for c, (kind, i) in enumerate(cmap):
            if kind in (1, 2) and not (last[c] == (ya if kind == 1 else yb)[i] or last[c] != last[c]):
                exact = False
    return statistics.median(times[1:]), exact


def _loop_once(args: argparse.Namespace, track: str) -> dict:
    """One instrumented run in this process (the checkout first on sys.path)."""
    from cosim.commands.run import apply_sets
    from cosim.run import build_units, builtin_fmu_path, run_scenario
    from cosim.scenario import load_scenario

    sets = list(args.set) + [f"units.chassis.track={track}"]
    if args.end_time:
        sets.append(f"master.end_time_s={args.end_time}")
    sc = apply_sets(load_scenario(args.scenario), sets)
    fmu_path = builtin_fmu_path()
    try:
        units = build_units(sc)
    except TypeError:  # an older checkout: build_units(scenario, fmu_path)
        units = build_units(sc, fmu_path)
    ch, fmu_step, phys = [0.0, 0], [0.0, 0], [0.0, 0]
    clock = time.process_time if args.clock == "cpu" else time.perf_counter
    _timed_stepper(units["chassis"], ch, clock)
    _timed_stepper(units["hydraulics"], fmu_step, clock)
    _time_fmu_physics(units["hydraulics"], _physics_package(fmu_path), phys, clock)
    grab = _LoopTime()
    compiled: dict = {}
    observers: list = [grab]
    try:
        import cosim.master as master_mod
        from cosim.algorithms.compiled import generated_module  # noqa: F401 - a checkout with the compiled loop

        real_build = master_mod.build_coupling

        def spy(core, plan, us, events):
            cc, why = real_build(core, plan, us, events)
            if cc is not None:  # the kernels' arrays before the loop steps them
                from types import SimpleNamespace

                compiled.update(cc=cc, init=[SimpleNamespace(state=st, inputs=u) for st, u in map(_copies, cc.kernels)])
            return cc, why

        master_mod.build_coupling = spy
        rows_ob = _Rows()
        observers.append(rows_ob)
    except ImportError:  # an older checkout: no compiled loop
        rows_ob = None
    with tempfile.TemporaryDirectory() as d:
        s = run_scenario(sc, Path(d), units=units, plots=False, observers=observers)
    if s.status != "ok":
        raise RuntimeError(f"run {s.status}: {s.message}")
    extra: dict = {"compiled_loop": bool(compiled)}
    if compiled:
        import numpy as np

        rows = np.vstack(rows_ob.blocks)
        units_s, exact = _replay_units(compiled["cc"], compiled["init"], rows, sc.master.macro_step_s, clock)
        with_out, exact_out = _replay_units(compiled["cc"], compiled["init"], rows, sc.master.macro_step_s, clock,
                                            outputs=True)
        extra.update(units_replay_s=units_s, units_replay_with_outputs_s=with_out, replay_exact=exact and exact_out)
    out = {"loop_s": grab.loop_cpu_s if args.clock == "cpu" else grab.loop_s, "wall_s": s.wall_time_s,
            "chassis_step_s": ch[0], "chassis_steps": ch[1], "fmu_do_step_s": fmu_step[0],
            "fmu_do_steps": fmu_step[1], "fmu_physics_s": phys[0], "fmu_physics_steps": phys[1],
            "simulated_s": s.simulated_time_s, "communication_steps": s.steps,
            "rejected_steps": ((getattr(s, "master", None) or {}).get("algorithm_state") or {}).get("rejected") or 0}
    return {**out, **extra}


def loop_vs_units(args: argparse.Namespace, codes: list[Path], track: str) -> list[dict]:
    def one(code: Path) -> dict:
        cmd = [sys.executable, __file__, "--in-process-loop", "--code", str(code), "--tracks", track,
               "--scenario", str(_scenario(args, code)), "--clock", args.clock, *_sets(args, {})]
        if args.end_time:
            cmd += ["--end-time", str(args.end_time)]
        res = subprocess.run(cmd, capture_output=True, text=True, cwd=code, env=_env(code))
        if res.returncode != 0:
            raise RuntimeError(f"loop measurement failed: {res.stderr[-2000:]}")
        return json.loads(res.stdout)

    return [_loop_summary(runs) for runs in _alternate(codes, args.repeat if track == "band" else 1, one)]


def _loop_summary(runs: list[dict]) -> dict:
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0] if isinstance(runs[0][k], (int, float))
           and not isinstance(runs[0][k], bool)}
    med["compiled_loop"] = all(r.get("compiled_loop", False) for r in runs)
    if med["compiled_loop"]:
        # the units ran inside the compiled loop: their own stepping is the kernels' replay of
        # the accepted steps; the rejected trials' (not recorded) estimated at the same mean
        med["replay_exact"] = all(r["replay_exact"] for r in runs)
        med["chassis_step_s"] = med["units_replay_s"]
        med["fmu_physics_s"] = 0.0
        med["chassis_steps"] = med["fmu_physics_steps"] = med["communication_steps"]
        trials = med["communication_steps"] + med["rejected_steps"]
        med["units_with_rejected_estimate_s"] = med["units_replay_s"] * trials / med["communication_steps"]
        med["ratio_loop_over_units_with_rejected_estimate"] = med["loop_s"] / med["units_with_rejected_estimate_s"]
        med["units_replay_us_per_step"] = 1e6 * med["units_replay_s"] / med["communication_steps"]
        med["ratio_loop_over_units_with_outputs"] = med["loop_s"] / (
            med["units_replay_with_outputs_s"] * trials / med["communication_steps"])
    units = med["fmu_physics_s"] + med["chassis_step_s"]
    steps = med["fmu_do_step_s"] + med["chassis_step_s"]
    med["ratio_loop_over_units"] = med["loop_s"] / units
    med["ratio_loop_over_unit_steps"] = med["loop_s"] / steps
    med["chassis_us_per_macro_step"] = 1e6 * med["chassis_step_s"] / max(med["chassis_steps"], 1)
    med["fmu_physics_us_per_step"] = 1e6 * med["fmu_physics_s"] / max(med["fmu_physics_steps"], 1)
    med["fmu_do_step_us"] = 1e6 * med["fmu_do_step_s"] / max(med["fmu_do_steps"], 1)
    med["loop_us_per_macro_step"] = 1e6 * med["loop_s"] / max(med["chassis_steps"], 1)
    med["real_time_factor_loop"] = med["simulated_s"] / med["loop_s"]
    med["runs"] = len(runs)
    return med


_DASK = str(Path(sys.executable).with_name("dask"))


def _wait_for(cond, timeout_s: float, what: str) -> None:
    t0 = time.perf_counter()
    while not cond():
        if time.perf_counter() - t0 > timeout_s:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.2)


def sweep_worker(args: argparse.Namespace, code: Path) -> dict:
    """A real `dask scheduler` + `dask worker --nworkers 2 --nthreads 1` and a `cosim sweep
    --scheduler` of --sweep-cases trapezoid cases of --sweep-end-time s: per case on its
    worker (case.json): the runner's wall time, the master's run (summary wall_time_s) and
    loop; overhead = case wall - master run, for each worker's first case and the later ones."""
    import signal

    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        env = _env(code)
        logs = [open(d / f"{n}.log", "w") for n in ("scheduler", "worker")]
        sched_file = d / "scheduler.json"
        procs = [subprocess.Popen([_DASK, "scheduler", "--scheduler-file", str(sched_file), "--port", "0",
                                   "--no-dashboard"], cwd=d, env=env, stdout=logs[0], stderr=logs[0],
                                  start_new_session=True)]
        try:
            _wait_for(lambda: sched_file.exists() and sched_file.stat().st_size > 0, 120, "the dask scheduler")
            address = json.loads(sched_file.read_text())["address"]
            procs.append(subprocess.Popen([_DASK, "worker", address, "--nworkers", "2", "--nthreads", "1",
                                           "--no-dashboard", "--memory-limit", "0"], cwd=d, env=env,
                                          stdout=logs[1], stderr=logs[1], start_new_session=True))
            from dask.distributed import Client

            with Client(address, timeout=120) as c:
                c.wait_for_workers(2, timeout=180)
            diameters = [0.003 + 0.0005 * k for k in range(args.sweep_cases)]
            sweep = d / "sweep.yaml"
            sweep.write_text(yaml_dump({"scenarios": {"trapezoid": str(args.scenario)},
                                        "set": {"master.end_time_s": args.sweep_end_time},
                                        "grid": {"units.hydraulics.parameters.pipe_diameter": diameters}}))
            out = d / "out"
            t0 = time.perf_counter()
            res = subprocess.run([_COSIM, "sweep", str(sweep), "--scheduler", address, "--out", str(out),
                                  "--no-progress", *args.sweep_args], capture_output=True, text=True, cwd=code, env=env)
            wall = time.perf_counter() - t0
            if res.returncode != 0:
                raise RuntimeError(f"cosim sweep failed ({res.returncode}): {res.stderr[-2000:]}")
        finally:
            for pr in reversed(procs):
                try:
                    os.killpg(pr.pid, signal.SIGTERM)
                    pr.wait(timeout=30)
                except (ProcessLookupError, subprocess.TimeoutExpired):
                    os.killpg(pr.pid, signal.SIGKILL)
            for f in logs:
                f.close()
        import csv

        rows = list(csv.DictReader((out / "sweep.csv").open()))  # completion order = order on each worker
        cases, seen = [], set()
        for r in rows:
            rec = json.loads((out / "cases" / r["case"] / "case.json").read_text())
            summ = rec["summary"] or {}
            pid = rec["worker_pid"]
            cases.append({"case": r["case"], "worker_pid": pid, "first_on_worker": pid not in seen,
                          "case_wall_s": rec["wall_time_s"], "case_cpu_s": rec.get("cpu_time_s"),
                          "master_wall_s": summ.get("wall_time_s"), "loop_s": summ.get("loop_time_s"),
                          "overhead_s": rec["wall_time_s"] - summ.get("wall_time_s", float("nan"))})
            seen.add(pid)
        later = [c for c in cases if not c["first_on_worker"]]
        first = [c for c in cases if c["first_on_worker"]]
        med = (lambda xs: statistics.median(xs) if xs else None)
        return {"sweep_wall_s": wall, "cases": len(cases), "workers": len(seen),
                "first_case_overhead_s_median": med([c["overhead_s"] for c in first]),
                "later_case_overhead_s_median": med([c["overhead_s"] for c in later]),
                "later_case_overhead_s_max": max((c["overhead_s"] for c in later), default=None),
                "later_case_wall_s_median": med([c["case_wall_s"] for c in later]),
                "later_case_master_wall_s_median": med([c["master_wall_s"] for c in later]),
                "per_case": cases}


def yaml_dump(data: dict) -> str:
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


def _plots(args: argparse.Namespace) -> float:
    sys.path.insert(0, str(ROOT))
    from cosim.plots import plot_run

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "run"
        _cosim_run(ROOT, args.scenario, _sets(args, {"master.end_time_s": str(args.end_time)} if args.end_time else {}),
                   out_dir=out)
        t0 = time.perf_counter()
        plot_run(out / "timeseries.parquet", out)
        return time.perf_counter() - t0


def _ratios(a, b):
    """a / b for every number in two equally shaped results (None where b is 0)."""
    if isinstance(a, dict):
        return {k: _ratios(a[k], b[k]) for k in a if k in b and not k.endswith("_runs")}
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return a / b if b else None
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "trapezoid.yaml")
    ap.add_argument("--end-time", type=float, default=None, help="simulated time (s); default: the scenario's")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--tracks", default="band,chain")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--skip", default="", help="comma list of e2e, first, loop, sweep, plots")
    ap.add_argument("--sweep-cases", type=int, default=8, help="cases of the sweep-worker measurement")
    ap.add_argument("--sweep-end-time", type=float, default=1.5, help="simulated time of each sweep case (s)")
    ap.add_argument("--sweep-arg", action="append", default=[], dest="sweep_args", metavar="ARG",
                    help="extra argument to `cosim sweep` (repeatable)")
    ap.add_argument("--baseline", type=Path, default=None, help="another checkout, measured alternately")
    ap.add_argument("--own-scenario", action="store_true",
                    help="each checkout runs its own copy of the scenario (the same path inside it): its shipped "
                    "settings, e.g. before and after a change of them")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="loop_vs_units timed in wall time or in the process's CPU time (steadier on a loaded machine)")
    ap.add_argument("--code", type=Path, default=ROOT, help=argparse.SUPPRESS)  # the checkout of --in-process-loop
    ap.add_argument("--in-process-loop", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.scenario = args.scenario.resolve()
    if args.in_process_loop:
        print(json.dumps(_loop_once(args, args.tracks)))
        return 0
    skip = set(filter(None, args.skip.split(",")))
    tracks = [t for t in args.tracks.split(",") if t]
    codes = [ROOT] + ([args.baseline.resolve()] if args.baseline else [])
    names = ["this", "baseline"][:len(codes)]
    for code in codes:  # a first build and warm caches are not part of a run's cost
        _cosim_run(code, _scenario(args, code), _sets(args, {"master.end_time_s": "0.01"}))
    out: dict = {k: {} for k in names}
    meta = {"scenario": str(args.scenario.relative_to(ROOT) if args.scenario.is_relative_to(ROOT) else args.scenario),
            "sets": args.set, "repeat": args.repeat, "clock_loop_vs_units": args.clock, "cpu_count": os.cpu_count(),
            "codes": dict(zip(names, map(str, codes))), "load_average_1min_start": os.getloadavg()[0]}
    errors: dict[str, str] = {}

    def section(name: str, fn) -> None:
        """Run one measurement; a failing one is reported, the others still run (and print)."""
        if name.split(":")[0] in skip:
            return
        try:
            fn()
        except Exception as exc:  # noqa: BLE001 - keep what the other measurements found
            errors[name] = f"{type(exc).__name__}: {exc}"[-2000:]
        print(f"# {name} done ({time.strftime('%H:%M:%S')}, load {os.getloadavg()[0]:.1f})", file=sys.stderr, flush=True)

    def first() -> None:
        for k, r in zip(names, first_macro_step(args, codes)):
            out[k]["first_macro_step"] = r

    def e2e(t: str) -> None:
        for k, r in zip(names, end_to_end(args, codes, t)):
            out[k].setdefault("end_to_end", {})[t] = r
        if os.environ.get("PYTHONDONTWRITEBYTECODE") and t == "band":
            for k, r in zip(names, end_to_end(args, codes, t, bytecode=True)):
                out[k].setdefault("end_to_end_bytecode_cache", {})[t] = r

    def loop(t: str) -> None:
        for k, r in zip(names, loop_vs_units(args, codes, t)):
            out[k].setdefault("loop_vs_units", {})[t] = r

    def sweep() -> None:
        for k, code in zip(names, codes):
            out[k]["sweep_worker"] = sweep_worker(args, code)

    def plots() -> None:
        out["this"]["plots_s"] = _plots(args)

    section("first", first)
    for t in tracks:
        section(f"e2e:{t}", lambda t=t: e2e(t))
    for t in tracks:
        section(f"loop:{t}", lambda t=t: loop(t))
    section("sweep", sweep)
    section("plots", plots)
    if errors:
        meta["errors"] = errors
    meta["load_average_1min_end"] = os.getloadavg()[0]
    if len(codes) == 1:
        print(json.dumps(meta | out["this"], indent=2))
    else:
        print(json.dumps(meta | out | {"ratio_this_over_baseline": _ratios(out["this"], out["baseline"])}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
