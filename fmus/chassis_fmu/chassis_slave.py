"""pythonfmu slave wrapping the PyBullet tracked chassis (chassis.TrackedChassis) as an FMU.

Bundled by fmus.chassis_fmu.build next to ``chassis_config.json``: the chassis parameters
(chassis.ChassisParameters, speed included), the road (chassis.Road), the track kind and
the variable list (name, causality, unit, description) of TrackedChassis.variables().
Names, signs and units are the chassis API's (docs/architecture.md): inputs
``cylinder[i].force``, ``tension.force`` (N, compression positive / idler pushed out);
outputs ``cylinder[i].displacement``/``.velocity`` (compression positive), ``hull.*``,
``wheel[i].contact_force``, ``track.tension``. The chassis is built when first needed
(not at FMU build time); its state tokens are kept in memory for get/set FMU state.
Runtime needs the host's ``chassis`` package (hydrocosim installed), pybullet, numba.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from fmus.pythonfmu_exit import install_for_python_host

__all__ = ["TrackedChassisFMU"]

_CONFIG = json.loads((Path(__file__).resolve().parent / "chassis_config.json").read_text())

# pythonfmu's exporter corrupts the heap at exit() unless its state is emptied before
# (fmus/pythonfmu_exit.py, from the installed project like chassis); Python hosts only
install_for_python_host()


class TrackedChassisFMU(Fmi2Slave):
    """The in-plane tracked chassis (PyBullet) of the paper's half vehicle."""

    author = "hydrocosim"
    description = "PyBullet in-plane tracked chassis: hull, six road wheels, track (band or chain)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = _CONFIG["model_identifier"]
        self.ch = None
        self._held = {}
        for v in _CONFIG["variables"]:
            name = v["name"]
            if v["causality"] == "input":
                self._held[name] = float(v["start"])
                self.register_variable(Real(name, causality=Fmi2Causality.input, start=float(v["start"]),
                                            description=v["description"], getter=self._held_getter(name),
                                            setter=self._setter(name)))
            else:
                self.register_variable(Real(name, causality=Fmi2Causality.output,
                                            variability=Fmi2Variability.continuous,
                                            description=v["description"], getter=self._getter(name)))

    def _chassis(self):
        if self.ch is None:
            from chassis import ChassisParameters, Road, TrackedChassis

            cfg = _CONFIG
            road = dict(cfg["road"])
            if road.get("points") is not None:
                road["points"] = tuple(tuple(p) for p in road["points"])
            self.ch = TrackedChassis(params=ChassisParameters(**cfg["params"]), road=Road(**road), track=cfg["track"])
            for name, value in self._held.items():
                self.ch.set_value(name, value)
        return self.ch

    def _held_getter(self, name):
        return lambda: self._held[name]

    def _setter(self, name):
        def setter(value):
            self._held[name] = float(value)
            if self.ch is not None:
                self.ch.set_value(name, float(value))
        return setter

    def _getter(self, name):
        return lambda: float(self._chassis().get_value(name))

    def exit_initialization_mode(self):
        self._chassis()

    def do_step(self, current_time, step_size):
        try:
            self._chassis().do_step(current_time, step_size)
        except (ValueError, RuntimeError, ArithmeticError) as exc:
            self.log(f"t = {current_time:.9g} s: chassis step failed: {exc}", Fmi2Status.discard)
            return False
        return math.isfinite(self.ch.get_value("hull.z"))

    def terminate(self):
        if self.ch is not None:
            self.ch.close()
            self.ch = None

    def _get_fmu_state(self):
        return {"token": self._chassis().get_state(), "held": dict(self._held)}

    def _set_fmu_state(self, state):
        self._chassis().set_state(state["token"])
        self._held = dict(state["held"])
        for name, value in self._held.items():
            self.ch.set_value(name, value)
