"""pythonfmu3 slave of the hydropneumatic circuit (FMI 3.0 co-simulation): variables, physics calls.

The FMI 3.0 twin of fmus/slave/hydropneumatic_slave.py: the same physics package (bundled
under a content-hashed name), the same manifest (parameter names, defaults, units, bounds,
plus the SI exponents of every unit for FMI 3.0's UnitDefinitions), the same variable
names, plus the independent variable ``time`` FMI 3.0 requires. Runtime needs: numpy, numba.

Signs and units: see the physics package (compression positive, SI, absolute pressures).
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path

from pythonfmu3 import (Boolean, Fmi3Causality, Fmi3Slave, Fmi3Status, Fmi3StepResult, Fmi3Variability, Float64,
                        Int32, Unit)

import pythonfmu_exit  # bundled next to this slave

__all__ = ["Hydropneumatic3"]

_HERE = Path(__file__).resolve().parent
_MANIFEST = json.loads((_HERE / "manifest.json").read_text())

# pythonfmu's exporter corrupts the heap at exit() unless its state is emptied before
# (bundled fmus/pythonfmu_exit.py); only when the host is a Python program
pythonfmu_exit.install_for_python_host()


# the bundled loader shared with the FMI 2.0 slave (physics from a stable copy, kernels warmed)
_loader = importlib.import_module(_MANIFEST["loader_module"])
_circuit_mod, L, _interface = _loader.load(_HERE, _MANIFEST)


class Hydropneumatic3(_loader.CircuitAccess, Fmi3Slave):
    """Six-cylinder hydropneumatic suspension circuit of the half-vehicle (Qin et al. 2021), FMI 3.0."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        import numpy as np

        self.modelName = _MANIFEST["model_identifier"]
        self.author = "hydrocosim"
        self.description = ("Hydropneumatic suspension circuit: six gas-spring cylinders with damping pipes, "
                            "LuGre seal friction and end stops, valves A-D, accumulators, pump, tension cylinder")
        self._manifest = _MANIFEST
        self.circuit = _circuit_mod.Circuit(np.array([p["default"] for p in _MANIFEST["parameters"]], dtype=np.float64))
        self._initialized = False
        self.time = 0.0
        self.register_units([Unit(name, **exps) for name, exps in _MANIFEST["unit_exponents"].items()])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, description="Simulation time [s]",
                                       unit="s", getter=lambda: self.time))
        for i, p in enumerate(_MANIFEST["parameters"]):
            if p.get("type") == "Boolean":  # a switch stored as 0/1 in the parameter array
                self.register_variable(Boolean(
                    p["name"], causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                    description=p["description"], start=bool(p["default"]),
                    getter=self._par_getter(i, bool), setter=self._par_setter(i)))
                continue
            self.register_variable(Float64(
                p["name"], causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                description=p["description"], start=p["default"], unit=p["unit"] or None,
                getter=self._par_getter(i), setter=self._par_setter(i)))
        self.register_variable(Float64(
            "gas_precharge_volume", causality=Fmi3Causality.calculatedParameter, variability=Fmi3Variability.fixed,
            description="V0 = A1 L [m3]", unit="m3", getter=self._precharge_volume))
        for port in _interface.INPUTS:
            if port.kind == "Boolean":
                self.register_variable(Boolean(
                    port.name, causality=Fmi3Causality.input, variability=Fmi3Variability.discrete,
                    start=bool(self.circuit.inputs[port.index]), description=port.description,
                    getter=self._in_getter(port.index, bool), setter=self._in_setter(port.index)))
            else:
                self.register_variable(Float64(
                    port.name, causality=Fmi3Causality.input, variability=Fmi3Variability.continuous,
                    start=0.0, unit=port.unit, description=port.description,
                    getter=self._in_getter(port.index), setter=self._in_setter(port.index)))
        for port in _interface.OUTPUTS:
            if port.kind == "Integer":
                self.register_variable(Int32(
                    port.name, causality=Fmi3Causality.output, variability=Fmi3Variability.discrete,
                    description=port.description, getter=self._out_getter(port.index, int)))
            else:
                self.register_variable(Float64(
                    port.name, causality=Fmi3Causality.output, variability=Fmi3Variability.continuous,
                    description=port.description, unit=port.unit or None, getter=self._out_getter(port.index)))
        self._index_ports(_interface)

    def set_float64(self, vrs, values):
        self._set_inputs_fast(vrs, values, super().set_float64)

    def get_float64(self, vrs):
        return self._get_outputs_fast(vrs, "Real", super().get_float64)

    def get_int32(self, vrs):
        return self._get_outputs_fast(vrs, "Integer", super().get_int32)

    # -- FMI life cycle -------------------------------------------------------------
    def exit_initialization_mode(self):
        self._initialize_checked(_interface, Fmi3Status.error)

    def do_step(self, current_time, step_size):
        try:
            self.circuit.step(step_size)
        except _circuit_mod.CircuitStepError as exc:
            self.log(f"t = {current_time + step_size:.6g} s: {exc}", Fmi3Status.discard)
            return Fmi3StepResult(status=Fmi3Status.discard, terminateSimulation=True)
        self.time = current_time + step_size
        return Fmi3StepResult()

    # -- state: the shared whole-state dict plus FMI 3.0's time -------------------------
    def _get_fmu_state(self):
        return dict(super()._get_fmu_state(), time=self.time)

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self.time = float(state["time"])
