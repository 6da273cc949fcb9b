"""Small stand-ins for the hydraulic FMU and the PyBullet chassis, with the contract's names.

FakeChassis: a rigid hull (mass M, pitch inertia J) whose six wheels follow the road
rigidly at x_i = hull.x + a_i; cylinder i's compression x_i = x_s + road(x_i) - z - a_i
theta (the architecture's sign convention), z from the static position. Hull:
M z'' = sum F_i - M g, J theta'' = sum a_i F_i (semi-implicit Euler, internal step
<= 1e-4 s, forces held over the macro step).
FakeHydraulics: linear gas-spring-and-damper cylinders F_i = F0 + k x + c v (N, compr.
positive) with F0 + k x_s = M g / 6, so the hull starts at equilibrium. With c = 0 the
coupled system bounces at omega = sqrt(6 k / M) and pitches at sqrt(k sum a_i^2 / J).

This file holds no tests; test_run.py, test_steps.py and test_cli_run.py import it.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from chassis.road import Road
from cosim.errors import UnitError
from cosim.units.base import UnitBase, Value, VariableInfo

__all__ = ["FakeChassis", "FakeHydraulics", "fake_units", "WHEEL_X", "MASS", "INERTIA", "K", "G"]

WHEEL_X = (1.40, 0.84, 0.28, -0.28, -0.84, -1.40)
MASS = 1250.0
INERTIA = 1523.0
K = 18500.0
G = 9.81
X_STATIC = 0.02


class FakeHydraulics(UnitBase):
    """Six linear cylinders and a constant tension force; valve/pump commands are recorded."""

    can_rollback = True

    def __init__(self, *, name: str = "hydraulics", k: float = K, c: float = 0.0, tension_force: float = 12000.0,
                 top_stop_m: float = 0.08, x0_m: Sequence[float] = (X_STATIC,) * 6) -> None:
        self.name = name
        self.k, self.c, self.tension = k, c, tension_force
        self.f0 = MASS * G / 6 - k * X_STATIC
        self.top = top_stop_m
        self.inp: dict[str, Value] = {}
        self.params = {"pipe_diameter": 0.006, "pipe_length": 0.5, "gas_chamber_length": 0.085}
        vs = {}
        for i in range(1, 7):
            for v, u, x0 in (("displacement", "m", x0_m[i - 1]), ("velocity", "m/s", 0.0)):
                vs[f"cylinder[{i}].{v}"] = VariableInfo(f"cylinder[{i}].{v}", "input", "Real", u, start=x0)
                self.inp[f"cylinder[{i}].{v}"] = x0
            for v, u in (("force", "N"), ("p_gas", "Pa"), ("p_oil", "Pa"), ("oil_flow", "m3/s")):
                vs[f"cylinder[{i}].{v}"] = VariableInfo(f"cylinder[{i}].{v}", "output", "Real", u)
            vs[f"cylinder[{i}].end_stop"] = VariableInfo(f"cylinder[{i}].end_stop", "output", "Integer", None)
        for v, u in (("displacement", "m"), ("velocity", "m/s")):
            vs[f"tension.{v}"] = VariableInfo(f"tension.{v}", "input", "Real", u, start=0.0)
            self.inp[f"tension.{v}"] = 0.0
        vs["tension.force"] = VariableInfo("tension.force", "output", "Real", "N")
        for name_ in ("valve_a", "valve_b", "valve_c", "valve_d", "pump"):
            vs[f"{name_}.command"] = VariableInfo(f"{name_}.command", "input", "Boolean", None, start=False)
            self.inp[f"{name_}.command"] = False
        vs["oil.volume_total"] = VariableInfo("oil.volume_total", "output", "Real", "m3")
        for p in self.params:
            vs[p] = VariableInfo(p, "parameter", "Real", "m")
        self._vars = vs
        self.out = self._outputs(0.0)
        self.command_log: list[tuple[float, dict[str, Value]]] = []

    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    def set(self, values: dict[str, Value]) -> None:
        for k_, v in values.items():
            if k_ in self.params:
                self.params[k_] = v
            else:
                self.inp[k_] = v

    def get(self, names: list[str]) -> list[Value]:
        return [self.out[n] for n in names]

    def _outputs(self, h: float) -> dict[str, Value]:
        out: dict[str, Value] = {}
        for i in range(1, 7):
            x = self.inp[f"cylinder[{i}].displacement"] + h * self.inp[f"cylinder[{i}].velocity"]
            v = self.inp[f"cylinder[{i}].velocity"]
            out[f"cylinder[{i}].force"] = self.f0 + self.k * x + self.c * v
            out[f"cylinder[{i}].p_gas"] = 8e5 + 1e7 * x
            out[f"cylinder[{i}].p_oil"] = 1e5
            out[f"cylinder[{i}].oil_flow"] = -8.64e-4 * v
            out[f"cylinder[{i}].end_stop"] = 1 if x > self.top else 0
        out["tension.force"] = self.tension
        out["oil.volume_total"] = 1e-3
        return out

    def step(self, t: float, h: float) -> None:
        cmds = {k_: v for k_, v in self.inp.items() if k_.endswith(".command")}
        if not self.command_log or self.command_log[-1][1] != cmds:
            self.command_log.append((t, cmds))
        self.out = self._outputs(h)

    def save_state(self) -> object:
        return (dict(self.inp), dict(self.out))

    def restore_state(self, s: object) -> None:
        self.inp, self.out = dict(s[0]), dict(s[1])


class FakeChassis(UnitBase):
    """Rigid hull on six road-following wheels (see the module docstring)."""

    can_rollback = True

    def __init__(self, *, name: str = "chassis", road: Road | None = None, speed_m_per_s: float = 1 / 3.6,
                 z0_m: float = 0.0, pitch0_rad: float = 0.0, fail_at_time_s: float | None = None,
                 dt_max_s: float = 1e-4, x_static_m: float = X_STATIC) -> None:
        self.name = name
        self.x_static = x_static_m
        self.road = road or Road(kind="flat")
        self._profile = self.road.profile()
        self.v = speed_m_per_s
        self.fail_at = fail_at_time_s
        self.dt_max = dt_max_s
        self.s = [0.0, z0_m, 0.0, pitch0_rad, 0.0]  # x, z, vz, theta, omega
        self.acc = [0.0, 0.0]
        self.f = [MASS * G / 6] * 6
        self.t_force = 0.0
        outs = ["hull.x", "hull.vx", "hull.z", "hull.vz", "hull.az", "hull.pitch", "hull.pitch_rate",
                "hull.pitch_acc", "track.tension"]
        outs += [f"cylinder[{i}].{v}" for i in range(1, 7) for v in ("displacement", "velocity")]
        outs += [f"wheel[{i}].contact_force" for i in range(1, 7)]
        outs += ["tension.displacement", "tension.velocity"]
        self._vars = {n: VariableInfo(n, "output", "Real", "m/s" if n.endswith("velocity") else None) for n in outs}
        for i in range(1, 7):
            self._vars[f"cylinder[{i}].force"] = VariableInfo(f"cylinder[{i}].force", "input", "Real", "N", start=MASS * G / 6)
        self._vars["tension.force"] = VariableInfo("tension.force", "input", "Real", "N", start=0.0)
        self._update_acc()

    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    def set(self, values: dict[str, Value]) -> None:
        for k_, v in values.items():
            if k_ == "tension.force":
                self.t_force = v
            else:
                self.f[int(k_[9]) - 1] = float(v)

    def _update_acc(self) -> None:
        self.acc = [sum(self.f) / MASS - G, sum(a * f for a, f in zip(WHEEL_X, self.f)) / INERTIA]

    def _road(self, x: float) -> tuple[float, float]:
        px, pz = self._profile
        dx = 1e-4
        r = float(np.interp(x, px, pz))
        return r, (float(np.interp(x + dx, px, pz)) - float(np.interp(x - dx, px, pz))) / (2 * dx) * self.v

    def get(self, names: list[str]) -> list[Value]:
        x, z, vz, th, om = self.s
        out = []
        for n in names:
            if n.startswith("cylinder["):
                i = int(n[9]) - 1
                a = WHEEL_X[i]
                r, rd = self._road(x + a)
                out.append(self.x_static + r - z - a * th if n.endswith("displacement") else rd - vz - a * om)
            elif n.startswith("wheel["):
                out.append(self.f[int(n[6]) - 1] + 20 * G)
            else:
                out.append({"hull.x": x, "hull.vx": self.v, "hull.z": z, "hull.vz": vz, "hull.az": self.acc[0],
                            "hull.pitch": th, "hull.pitch_rate": om, "hull.pitch_acc": self.acc[1],
                            "track.tension": math.nan, "tension.displacement": 0.0,
                            "tension.velocity": 0.0}[n])
        return out

    def step(self, t: float, h: float) -> None:
        if self.fail_at is not None and t + h > self.fail_at:
            raise UnitError(f"fake chassis failure at t = {t + h:g} s", unit=self.name, time=t + h)
        m = max(1, math.ceil(h / self.dt_max - 1e-9))
        dt = h / m
        self._update_acc()
        az, al = self.acc
        x, z, vz, th, om = self.s
        for _ in range(m):
            vz += dt * az
            z += dt * vz
            om += dt * al
            th += dt * om
            x += dt * self.v
        self.s = [x, z, vz, th, om]

    def save_state(self) -> object:
        return (list(self.s), list(self.f), list(self.acc))

    def restore_state(self, s: object) -> None:
        self.s, self.f, self.acc = list(s[0]), list(s[1]), list(s[2])


def fake_units(scenario=None, *, c: float = 0.0, k: float = K, z0_m: float = 0.0, pitch0_rad: float = 0.0,
               fail_at_time_s: float | None = None, road: Road | None = None, dt_max_s: float = 1e-4,
               can_rollback: bool = True) -> dict[str, UnitBase]:
    """Fresh fake units; the road and speed come from the scenario when given."""
    speed = scenario.speed_kmh / 3.6 if scenario is not None else 1 / 3.6
    if road is None and scenario is not None:
        road = scenario.road.to_chassis_road()
    # start values of the hydraulics' inputs consistent with the hull's initial state
    x0 = [X_STATIC - z0_m - a * pitch0_rad for a in WHEEL_X]
    units = {"hydraulics": FakeHydraulics(k=k, c=c, x0_m=x0),
             "chassis": FakeChassis(road=road, speed_m_per_s=speed, z0_m=z0_m, pitch0_rad=pitch0_rad,
                                    fail_at_time_s=fail_at_time_s, dt_max_s=dt_max_s)}
    if not can_rollback:
        units["chassis"].can_rollback = False
    return units

