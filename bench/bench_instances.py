"""Benchmark: N instances of one FMU under the master, against one instance; prints JSON.

The FMU is the plain-C one-strut FMU of tests/vendor (one_strut.c, compiled here into a
temp folder). A cheap kinematic source unit (pure Python: each cylinder's displacement
and velocity a sine) drives N mapped instances, as the chassis would; jacobi, constant
extrapolation. Per macro step, medians over ``--rounds`` rounds run interleaved (machine
load hits all alike), microseconds of wall time:

* ``fmu_step_us``: one instance's own work per step, the calls the master makes (its
  compiled setter of the two inputs, doStep, its compiled getter of the connected force)
  in a bare loop, through the mapping (MappedFMUUnit);
* ``source_us``: the source unit's step and get alone (its force inputs are ignored);
* ``master_N_us``: the master's loop per macro step with N instances (RunResult.loop_time_s);
* ``overhead_N_us`` = master_N - N * fmu_step - source: the master's own bookkeeping;
  ``overhead_N_fraction`` of master_N; ``scaling`` = (master_6 - source) / (master_1 - source)
  (6 if the cost is the instances' own); ``per_round_median``: the same ratios taken within
  each round, then their median (steadier on a loaded machine).

Usage: python bench/bench_instances.py [--steps N] [--rounds R] [--instances 6]
"""
from __future__ import annotations

import argparse
import gc
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "vendor"))

from cosim.connections import connect  # noqa: E402
from cosim.fmi.mapping import PortMapSpec  # noqa: E402
from cosim.master import Master, System  # noqa: E402
from cosim.units.base import UnitBase, VariableInfo  # noqa: E402
from cosim.units.mapped import MappedFMUUnit  # noqa: E402

__all__ = ["main"]


class SineSource(UnitBase):
    """Cylinder displacements x_i = x0 + a sin(w t + i) (m) and velocities (m/s), i = 1..n; takes the
    cylinder forces as inputs (and ignores them), as the chassis would take them."""

    can_rollback = True

    def __init__(self, n: int, *, x0: float = 0.0195, a: float = 0.01, w: float = 6.0) -> None:
        self.name, self.n, self.x0, self.a, self.w = "source", n, x0, a, w
        self._names = [f"cylinder[{i}].{q}" for i in range(1, n + 1) for q in ("displacement", "velocity")]
        self._vars = {v: VariableInfo(v, "output", "Real", "m" if v.endswith("displacement") else "m/s")
                      for v in self._names}
        self._vars.update({f"cylinder[{i}].force": VariableInfo(f"cylinder[{i}].force", "input", "Real", "N")
                           for i in range(1, n + 1)})
        self._y = [0.0] * len(self._names)
        self._set(0.0)

    def _set(self, t: float) -> None:
        y = self._y
        for i in range(self.n):
            ph = self.w * t + i + 1
            y[2 * i] = self.x0 + self.a * math.sin(ph)
            y[2 * i + 1] = self.a * self.w * math.cos(ph)

    def variables(self):
        return dict(self._vars)

    def set(self, values):
        pass

    def make_setter(self, names):
        return lambda values: None

    def get(self, names):
        d = dict(zip(self._names, self._y))
        return [d[n] for n in names]

    def make_getter(self, names):
        idx = [self._names.index(n) for n in names]
        y = self._y
        return lambda: [y[k] for k in idx]

    def step(self, t, h):
        self._set(t + h)

    def save_state(self):
        return None

    def restore_state(self, s):
        pass


MAPPING = {"cylinder[{i}].displacement": {"variable": "rod_displacement", "sign": -1},
           "cylinder[{i}].velocity": {"variable": "rod_velocity", "sign": -1},
           "cylinder[{i}].force": {"variable": "rod_force"},
           "cylinder[{i}].p_gas": {"variable": "gas_pressure"}}


def _strut(fmu: Path, i: int) -> MappedFMUUnit:
    mapping = {k.replace("{i}", str(i)): PortMapSpec(**v) for k, v in MAPPING.items()}
    return MappedFMUUnit(fmu, mapping=mapping, name=f"strut{i}",
                         parameters={f"cylinder[{i}].displacement": 0.0195})


def _timed(fn) -> float:
    gc.collect()
    gc.disable()
    try:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0
    finally:
        gc.enable()


def fmu_step_us(fmu: Path, steps: int, h: float) -> float:
    u = _strut(fmu, 1)
    u.setup(0.0)
    u.initialize()
    setter = u.make_setter(["cylinder[1].displacement", "cylinder[1].velocity"])
    getter = u.make_getter(["cylinder[1].force"])
    stepper = u.make_stepper()
    vals = [0.0195, 0.0]

    def loop() -> None:
        for n in range(steps):
            vals[0] = 0.0195 + 1e-6 * (n % 7)
            setter(vals)
            stepper(n * h, h)
            getter()

    try:
        return _timed(loop) / steps * 1e6
    finally:
        u.terminate()


def source_us(n: int, steps: int, h: float) -> float:
    src = SineSource(n)
    get = src.make_getter(src._names)

    def loop() -> None:
        for k in range(steps):
            src.step(k * h, h)
            get()

    return _timed(loop) / steps * 1e6


def master_us(fmu: Path, n: int, steps: int, h: float) -> float:
    src = SineSource(n)
    units = [src] + [_strut(fmu, i) for i in range(1, n + 1)]
    conns = []
    for i in range(1, n + 1):
        conns += connect(f"source.cylinder[{i}].displacement", f"strut{i}.cylinder[{i}].displacement")
        conns += connect(f"source.cylinder[{i}].velocity", f"strut{i}.cylinder[{i}].velocity")
        conns += connect(f"strut{i}.cylinder[{i}].force", f"source.cylinder[{i}].force")
    master = Master(System(units=units, connections=conns), macro_step=h, algorithm="jacobi")
    res = master.run(t_end=steps * h)
    assert res.ok, res.message
    return res.loop_time_s / steps * 1e6


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--instances", type=int, default=6)
    ap.add_argument("--macro-step", type=float, default=1e-3)
    a = ap.parse_args(argv)
    from vendor_fmus import build_one_strut

    n, h, steps = a.instances, a.macro_step, a.steps
    with tempfile.TemporaryDirectory(prefix="bench_instances_") as d:
        fmu = build_one_strut(Path(d))
        samples: dict[str, list[float]] = {k: [] for k in ("fmu_step_us", "source_1_us", f"source_{n}_us",
                                                           "master_1_us", f"master_{n}_us")}
        for _ in range(a.rounds):
            samples["fmu_step_us"].append(fmu_step_us(fmu, steps, h))
            samples["source_1_us"].append(source_us(1, steps, h))
            samples[f"source_{n}_us"].append(source_us(n, steps, h))
            samples["master_1_us"].append(master_us(fmu, 1, steps, h))
            samples[f"master_{n}_us"].append(master_us(fmu, n, steps, h))
    med = {k: statistics.median(v) for k, v in samples.items()}
    f = med["fmu_step_us"]
    out = {"bench": "instances", "fmu": "fmus/examples/one_strut.c (mapped: mm, kN, bar, extension positive)",
           "instances": n, "steps": steps, "rounds": a.rounds, "macro_step_s": h,
           "load_1min": os.getloadavg()[0], "medians_us": {k: round(v, 3) for k, v in med.items()},
           "samples_us": {k: [round(x, 3) for x in v] for k, v in samples.items()}}
    for k in (1, n):
        m, s = med[f"master_{k}_us"], med[f"source_{k}_us"]
        over = m - k * f - s
        out[f"overhead_{k}_us"] = round(over, 3)
        out[f"overhead_{k}_fraction"] = round(over / m, 3)
        out[f"overhead_{k}_per_instance_us"] = round(over / k, 3)
    out["scaling"] = round((med[f"master_{n}_us"] - med[f"source_{n}_us"]) /
                           (med["master_1_us"] - med["source_1_us"]), 3)
    out["master_per_fmu_step"] = round(med[f"master_{n}_us"] / (n * f), 3)
    # the same ratios within each round (the five measurements of a round run back to back, so a
    # slow phase of the shared machine scales all of them), then their median
    rounds = range(a.rounds)
    per_scaling = [(samples[f"master_{n}_us"][r] - samples[f"source_{n}_us"][r]) /
                   (samples["master_1_us"][r] - samples["source_1_us"][r]) for r in rounds]
    per_over = [(samples[f"master_{n}_us"][r] - n * samples["fmu_step_us"][r] - samples[f"source_{n}_us"][r]) /
                samples[f"master_{n}_us"][r] for r in rounds]
    out["per_round_median"] = {"scaling": round(statistics.median(per_scaling), 3),
                               f"overhead_{n}_fraction": round(statistics.median(per_over), 3)}
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
