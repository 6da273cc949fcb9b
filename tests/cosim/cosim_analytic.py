"""Helpers for the analytic two-mass tests: build, run, compare with the exact solution."""
from __future__ import annotations

import math

import numpy as np

from cosim.connections import connect
from cosim.master import Master, System
from cosim.observers import MemoryRecorder
from cosim.units.base import UnitBase, VariableInfo
from cosim.units.scripted import TwoMassParameters, two_mass_energy, two_mass_exact_series, two_mass_split

__all__ = ["PARAMS", "Wall", "build_system", "run_two_mass", "rms_error", "energy_drift", "order"]

PARAMS = TwoMassParameters()


def build_system(p: TwoMassParameters = PARAMS, *, coupling: str = "force-velocity", **unit_kw):
    a, b = two_mass_split(p, coupling=coupling, **unit_kw)
    back = "velocity" if coupling == "force-velocity" else "position"
    conns = connect("mass2.force", "mass1.force") + connect(f"mass1.{back}", f"mass2.port_{back}")
    return System(units=[a, b], connections=conns), a, b


def run_two_mass(*, algorithm="jacobi", extrapolation="constant", h=1e-3, t_end=4.0, coupling="force-velocity", p=PARAMS, **master_kw):
    system, _, _ = build_system(p, coupling=coupling)
    rec = MemoryRecorder()
    m = Master(system, algorithm=algorithm, macro_step=h, extrapolation=extrapolation, observers=[rec], **master_kw)
    result = m.run(t_end)
    assert result.ok, result.message
    return rec.frame(), result


def rms_error(frame, p: TwoMassParameters = PARAMS) -> float:
    """RMS over the run of the position error of both masses against the exact solution (m)."""
    ex = two_mass_exact_series(p, frame["time"])
    return float(np.sqrt(np.mean((frame["mass1.position"] - ex[:, 0]) ** 2 + (frame["mass2.position"] - ex[:, 2]) ** 2)))


def energy_drift(frame, p: TwoMassParameters = PARAMS) -> float:
    """max |E(t) - E(0)| / E(0) of the total mechanical energy (conserved exactly when undamped)."""
    e = np.array([
        two_mass_energy(p, *row)
        for row in zip(frame["mass1.position"], frame["mass1.velocity"], frame["mass2.position"], frame["mass2.velocity"])
    ])
    return float(np.max(np.abs(e - e[0])) / e[0])


def order(e_coarse: float, e_fine: float) -> float:
    return math.log2(e_coarse / e_fine)


class Wall(UnitBase):
    """A rigid-ish elastic wall at x = 0: force = -k max(x, 0) on the mass (N), stateless."""

    can_rollback = True

    def __init__(self, k: float) -> None:
        self.name = "wall"
        self.k = k
        self.x = 0.0

    def variables(self):
        return {"position": VariableInfo("position", "input", "Real", "m"),
                "force": VariableInfo("force", "output", "Real", "N")}

    def set(self, values):
        self.x = float(values.get("position", self.x))

    def get(self, names):
        return [-self.k * max(self.x, 0.0) if n == "force" else self.x for n in names]

    def step(self, t, h):
        pass

    def save_state(self):
        return self.x

    def restore_state(self, s):
        self.x = s
