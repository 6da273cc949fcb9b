"""Interoperability costs, printed as JSON (medians of --rounds runs, ratios from one run).

* ``fmi2_us_per_step`` / ``fmi3_us_per_step``: our hydropneumatic FMU as FMI 2.0 (pythonfmu)
  and FMI 3.0 (pythonfmu3) through cosim.units.fmu.FMUUnit: 14 inputs set, doStep, 15
  outputs read, per 1 ms step (wall time).
* ``vendor_raw_us_per_step`` / ``vendor_mapped_us_per_step``: the plain-C vendor strut
  (tests/vendor) through FMUUnit at its own names, and through MappedFMUUnit (the unit
  conversion and sign flips of cosim.fmi.mapping) at ours: the mapping's overhead.
* ``ecos_us_per_step`` / ``ours_us_per_step``: the hydropneumatic FMU under ecospy (own
  process, set_real x 14 + step + get_real x 7, timed inside it) and under our master
  (Master with a scripted source unit), same scripted motion.

Usage: python bench/bench_interop.py [--steps N] [--rounds R]
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "vendor"))
sys.path.insert(0, str(ROOT / "tests" / "cosim"))

__all__ = ["main"]

IN = [f"cylinder[{i}].{q}" for q in ("displacement", "velocity") for i in range(1, 7)] + ["tension.displacement",
                                                                                         "tension.velocity"]
OUT = ([f"cylinder[{i}].force" for i in range(1, 7)] + [f"cylinder[{i}].p_gas" for i in range(1, 7)]
       + ["tension.force"])


def _time_unit(unit, steps: int, names_in, names_out) -> float:
    from ecospy_run import motion

    unit.setup(0.0)
    unit.initialize()
    setx = unit.make_setter(names_in)
    get = unit.make_getter(names_out)
    stepper = unit.make_stepper()
    rows = [[motion(n * 1e-3)[k] for k in IN] for n in range(steps)]
    t0 = time.perf_counter()
    for n, row in enumerate(rows):
        setx(row)
        stepper(n * 1e-3, 1e-3)
        get()
    dt = time.perf_counter() - t0
    unit.terminate()
    return dt / steps * 1e6


def _ecos(fmu: Path, steps: int) -> float:
    code = f"""
import sys, time, json
sys.path.insert(0, {str(ROOT / 'tests' / 'vendor')!r})
from ecospy_run import motion
from ecos_preload import preload_tbb
preload_tbb()
from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
EcosLib.set_log_level("warn")
ss = EcosSimulationStructure(); ss.add_model("hydraulics", {str(fmu)!r})
sim = EcosSimulation(structure=ss, step_size=1e-3); sim.init()
names = {OUT[:6] + ['tension.force']!r}
rows = [list(motion(n * 1e-3).items()) for n in range({steps})]
t0 = time.perf_counter()
for row in rows:
    for k, v in row:
        sim.set_real("hydraulics::" + k, v)
    sim.step(1)
    [sim.get_real("hydraulics::" + k) for k in names]
print(json.dumps((time.perf_counter() - t0) / {steps} * 1e6))
sim.terminate()
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _ours(fmu: Path, steps: int) -> float:
    from test_vendor_ecospy import MotionSource

    from cosim.connections import connect
    from cosim.master import Master, System
    from cosim.units.fmu import FMUUnit

    hyd = FMUUnit(fmu, name="hydraulics")
    conns = [c for k in IN for c in connect(f"source.{k}", f"hydraulics.{k}")]
    m = Master(System(units=[MotionSource(), hyd], connections=conns), macro_step=1e-3)
    t0 = time.perf_counter()
    r = m.run(steps * 1e-3)
    dt = time.perf_counter() - t0
    hyd.terminate()
    assert r.ok, r.message
    return dt / steps * 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args(argv)
    from vendor_fmus import VENDOR_MAPPING, build_vendor_strut, isolated_build

    from cosim.fmi.mapping import PortMapSpec
    from cosim.units.fmu import FMUUnit
    from cosim.units.mapped import MappedFMUUnit

    with tempfile.TemporaryDirectory(prefix="bench_interop_") as tmp:
        tmp = Path(tmp)
        # built by child processes: pythonfmu's builders next to loaded FMUs corrupt the heap (seen at exit)
        fmu2, fmu3, vendor = isolated_build("hydro"), isolated_build("hydro3"), build_vendor_strut(tmp)
        mapping = {k: PortMapSpec(**v) for k, v in VENDOR_MAPPING.items()}
        vendor_in = [f"strut_{i}.{q}" for q in ("stroke", "stroke_rate") for i in range(1, 7)] + ["tensioner.stroke",
                                                                                                   "tensioner.stroke_rate"]
        vendor_out = [f"strut_{i}.force" for i in range(1, 7)] + [f"strut_{i}.pressure" for i in range(1, 7)] + [
            "tensioner.force"]
        res: dict[str, list[float]] = {k: [] for k in ("fmi2", "fmi3", "vendor_raw", "vendor_mapped", "ecos", "ours")}
        for r in range(a.rounds):
            res["fmi2"].append(_time_unit(FMUUnit(fmu2, name=f"h2_{r}"), a.steps, IN, OUT))
            res["fmi3"].append(_time_unit(FMUUnit(fmu3, name=f"h3_{r}"), a.steps, IN, OUT))
            res["vendor_raw"].append(_time_unit(FMUUnit(vendor, name=f"v_{r}"), a.steps, vendor_in, vendor_out))
            res["vendor_mapped"].append(_time_unit(MappedFMUUnit(vendor, mapping=mapping, name=f"vm_{r}"), a.steps, IN,
                                                   OUT[:6] + OUT[6:12] + ["tension.force"]))
            res["ours"].append(_ours(fmu2, a.steps))
            res["ecos"].append(_ecos(fmu2, a.steps))
    med = {f"{k}_us_per_step": round(statistics.median(v), 2) for k, v in res.items()}
    med["fmi3_over_fmi2"] = round(statistics.median(b / c for b, c in zip(res["fmi3"], res["fmi2"])), 3)
    med["mapping_overhead_us_per_step"] = round(
        statistics.median(b - c for b, c in zip(res["vendor_mapped"], res["vendor_raw"])), 2)
    med["ecos_over_ours"] = round(statistics.median(b / c for b, c in zip(res["ecos"], res["ours"])), 3)
    med.update({"steps": a.steps, "rounds": a.rounds})
    print(json.dumps(med, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
