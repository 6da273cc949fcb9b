"""Our hydropneumatic.fmu under another master: ecospy (the ecos C++ co-simulation engine).

The same scripted motion (tests/vendor/ecospy_run.py: motion) drives the FMU under ecos
(own process) and under our master (cosim.master.Master, the FMU unit fed by a scripted
source unit through connections). The reference for each is the other, independent
master: every force, gas pressure and the tension force must agree to round-off.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

VENDOR = Path(__file__).resolve().parents[1] / "vendor"
sys.path.insert(0, str(VENDOR))
from ecospy_run import motion  # noqa: E402
from vendor_fmus import isolated_build  # noqa: E402

from cosim.units.base import UnitBase, VariableInfo  # noqa: E402

NAMES = ([f"cylinder[{i}].force" for i in range(1, 7)] + [f"cylinder[{i}].p_gas" for i in range(1, 7)]
         + ["tension.force", "line.pressure"])
H, N = 1e-3, 400


class MotionSource(UnitBase):
    """A scripted unit whose outputs are motion(t) at its current time t = t0 + n h."""

    can_rollback = False

    def __init__(self) -> None:
        self.name = "source"
        self.t = 0.0
        self._vars = {k: VariableInfo(k, "output", "Real", "m" if k.endswith("displacement") else "m/s")
                      for k in motion(0.0)}

    def variables(self):
        return dict(self._vars)

    def setup(self, start_time):
        self.t = start_time

    def set(self, values):
        pass

    def get(self, names):
        m = motion(self.t)
        return [m[n] for n in names]

    def step(self, t, h):
        self.t = t + h


@pytest.fixture(scope="module")
def hydro_fmu() -> Path:
    return isolated_build("hydro")


def ecos_rows(fmu: Path) -> dict:
    proc = subprocess.run([sys.executable, str(VENDOR / "ecospy_run.py"), str(fmu), str(N), str(H), *NAMES],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def our_rows(fmu: Path) -> list[list[float]]:
    from cosim.connections import connect
    from cosim.master import Master, System
    from cosim.observers import MemoryRecorder
    from cosim.units.fmu import FMUUnit

    hyd = FMUUnit(fmu, name="hydraulics")
    conns = [c for k in motion(0.0) for c in connect(f"source.{k}", f"hydraulics.{k}")]
    rec = MemoryRecorder(columns=["time"] + [f"hydraulics.{n}" for n in NAMES])
    try:
        r = Master(System(units=[MotionSource(), hyd], connections=conns), macro_step=H, observers=[rec]).run(N * H)
    finally:
        hyd.terminate()
    assert r.ok, r.message
    cols = [rec.column(f"hydraulics.{n}") for n in NAMES]
    times = rec.column("time")
    assert times[1] == pytest.approx(H) and len(times) == N + 1
    return [[c[k] for c in cols] for k in range(1, N + 1)]  # row 0 is t0, before any step


def test_ecospy_gives_our_masters_forces(hydro_fmu):
    """400 steps of 1 ms, scripted compressions on all cylinders and the tensioner: ecos and our
    master give the same forces, gas pressures, tension force and line pressure."""
    ecos = ecos_rows(hydro_fmu)
    ours = our_rows(hydro_fmu)
    assert ecos["time"][-1] == pytest.approx(N * H, rel=1e-12)
    assert len(ecos["rows"]) == len(ours) == N
    forces = [row[0] for row in ours]
    assert max(forces) - min(forces) > 500.0  # the motion really loads the struts (N)
    worst = 0.0
    for a, b in zip(ecos["rows"], ours):
        for x, y in zip(a, b):
            worst = max(worst, abs(x - y) / max(1.0, abs(y)))
    assert worst <= 1e-12, worst
