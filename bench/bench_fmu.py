"""Benchmark the hydropneumatic physics and its FMU; prints JSON.

Measures (CPU time per 1 ms macro step, median over rounds, sine excitation on all six
cylinders): the plain physics kernel, the physics through its Python wrapper, the FMU
through fmpy (12 reals in, doStep, 6 reals out), the FMU through cosim.units.fmu as the
master drives it (14 inputs set, doStep, every output read: the slaves' bulk paths), and the cost of instantiating the FMU
(first in a process with numba's cache warm, later ones, and a cold numba cache in a
fresh process). Usage: python bench/bench_fmu.py [--fmu PATH] [--rounds N] [--skip-cold]
(With PYTHONPATH=DIR and DIR's FMU it measures another checkout, e.g. before a change.)
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

STEPS = 2000
H = 1e-3


def _inputs(n):
    t = n * H
    xs = [0.03 * math.sin(2 * math.pi * 1.5 * t + i) for i in range(6)]
    vs = [0.03 * 2 * math.pi * 1.5 * math.cos(2 * math.pi * 1.5 * t + i) for i in range(6)]
    return xs, vs


def bench_physics(rounds):
    from fmus.params import CircuitParameters
    from fmus.physics import layout as L
    from fmus.physics.circuit import Circuit, circuit_step

    hist = [_inputs(n) for n in range(STEPS)]
    kernel, wrapper = [], []
    for _ in range(rounds):
        c = Circuit(CircuitParameters().to_array())
        c.initialize()
        arrs = []
        for xs, vs in hist:
            a = c.inputs.copy()
            a[L.IN_X:L.IN_X + 6] = xs
            a[L.IN_V:L.IN_V + 6] = vs
            arrs.append(a)
        state = c.state.copy()
        t0 = time.process_time()
        for a in arrs:
            circuit_step(state, c.par, a, H)
        kernel.append((time.process_time() - t0) / STEPS)
        c.initialize()
        t0 = time.process_time()
        for xs, vs in hist:
            for i in range(6):
                c.set_input(L.IN_X + i, xs[i])
                c.set_input(L.IN_V + i, vs[i])
            c.step(H)
            c.outputs()
        wrapper.append((time.process_time() - t0) / STEPS)
    return statistics.median(kernel), statistics.median(wrapper), state[L.ST_NEWTON] / STEPS


def bench_fmu(fmu_path, rounds):
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    unzip = tempfile.mkdtemp(prefix="bench_fmu_")
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(unzip)
    md = read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    xs = [vr[f"cylinder[{i}].displacement"] for i in range(1, 7)]
    vs = [vr[f"cylinder[{i}].velocity"] for i in range(1, 7)]
    fs = [vr[f"cylinder[{i}].force"] for i in range(1, 7)]
    hist = [a + b for a, b in (_inputs(n) for n in range(STEPS))]
    inst_times, per_step = [], []
    instances = []
    for r in range(rounds):
        t0 = time.perf_counter()
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=f"b{r}")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=H)  # first call loads kernels
        inst_times.append(time.perf_counter() - t0)
        vrs = xs + vs
        t0 = time.process_time()
        for n, vals in enumerate(hist):
            fmu.setReal(vrs, vals)
            fmu.doStep(currentCommunicationPoint=(n + 1) * H, communicationStepSize=H)
            fmu.getReal(fs)
        per_step.append((time.process_time() - t0) / STEPS)
        fmu.terminate()
        instances.append(fmu)
    for fmu in instances:  # free before exit; never unload the library (fmi-notes)
        fmu.fmi2FreeInstance(fmu.component)
    return statistics.median(per_step), inst_times[0], statistics.median(inst_times[1:]) if rounds > 1 else None


def bench_unit(fmu_path, rounds):
    """Per step through cosim.units.fmu (the master's path): the compiled setter of the 14
    Real inputs, the stepper, and the getter of every output (46 Real + 6 Integer, what a
    run records); also each call alone. CPU time, medians over rounds (us)."""
    from cosim.units.fmu import FMUUnit

    u = FMUUnit(fmu_path, name="bench")
    u.setup(0.0)
    u.initialize()
    vi = u.variables()
    outs = [n for n, v in vi.items() if v.causality == "output"]
    ins = [n for n, v in vi.items() if v.causality == "input" and v.type == "Real"]
    get, put, step = u.make_getter(outs), u.make_setter(ins), u.make_stepper()
    hist = [(xs + vs + [0.0, 0.0]) for xs, vs in (_inputs(n) for n in range(STEPS))]
    order = [f"cylinder[{i}].displacement" for i in range(1, 7)] + [f"cylinder[{i}].velocity" for i in range(1, 7)]
    perm = [order.index(n) if n in order else 12 + ["tension.displacement", "tension.velocity"].index(n) for n in ins]
    hist = [[vals[k] for k in perm] for vals in hist]
    full, g_only, s_only = [], [], []
    for _ in range(rounds):
        t0 = time.process_time()
        for n, vals in enumerate(hist):
            put(vals)
            step(n * H, H)
            get()
        full.append((time.process_time() - t0) / STEPS)
        t0 = time.process_time()
        for _ in range(STEPS):
            get()
        g_only.append((time.process_time() - t0) / STEPS)
        t0 = time.process_time()
        for vals in hist:
            put(vals)
        s_only.append((time.process_time() - t0) / STEPS)
    u.terminate()
    med = statistics.median
    return {"unit_set14_step_get_all_us": med(full) * 1e6, "unit_get_all_outputs_us": med(g_only) * 1e6,
            "unit_set_14_inputs_us": med(s_only) * 1e6, "outputs_read": len(outs)}


def bench_cold_instantiate(fmu_path):
    """Instantiate + first step in a fresh process with an empty numba cache (compiles)."""
    code = (
        "import time,sys; t=time.perf_counter()\n"
        "from fmpy import read_model_description, extract\nfrom fmpy.fmi2 import FMU2Slave\n"
        "p=sys.argv[1]; md=read_model_description(p); d=extract(p)\n"
        "f=FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName='c')\n"
        "f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()\n"
        "f.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)\n"
        "print(time.perf_counter()-t); f.terminate(); f.fmi2FreeInstance(f.component)\n")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, HYDROPNEUMATIC_FMU_CACHE=cache)
        for label in ("cold_cache_s", "warm_cache_new_process_s"):
            res = subprocess.run([sys.executable, "-c", code, str(fmu_path)], capture_output=True,
                                 text=True, env=env, timeout=900)
            out[label] = float(res.stdout.strip().splitlines()[-1]) if res.returncode == 0 else None
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", type=Path, default=None, help="FMU to measure (default: build one)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--skip-cold", action="store_true", help="skip the fresh-process instantiation (a numba compile)")
    args = ap.parse_args(argv)
    fmu_path = args.fmu
    if fmu_path is None:
        from fmus.build import build_fmu

        fmu_path = build_fmu(Path(tempfile.mkdtemp(prefix="bench_build_")))
    kernel, wrapper, newton = bench_physics(args.rounds)
    fmu_step, first_inst, later_inst = bench_fmu(fmu_path, args.rounds)
    unit = bench_unit(fmu_path, args.rounds)
    cold = None if args.skip_cold else bench_cold_instantiate(fmu_path)
    result = {
        "macro_step_s": H,
        "physics_kernel_us_per_step": kernel * 1e6,
        "physics_wrapper_us_per_step": wrapper * 1e6,
        "newton_iterations_per_step": float(newton),
        "fmu_us_per_step": fmu_step * 1e6,
        "fmu_over_physics_ratio": fmu_step / kernel,
        **unit,
        "instantiate_first_in_process_s": first_inst,
        "instantiate_later_s": later_inst,
        "instantiate_fresh_process": cold,
        "rounds": args.rounds,
        "cpu_count": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
