"""pythonfmu slave of the hydropneumatic circuit: declares variables, calls the physics.

Bundled into the FMU's resources by ``fmus.build`` next to ``manifest.json`` (parameter
names, defaults, units) and the physics package under a content-hashed name, so two
FMUs built from different sources can share one process. Runtime needs: numpy, numba.

Signs and units: see the physics package (compression positive, SI, absolute pressures).
"""
from __future__ import annotations

import functools
import importlib
import json
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

import pythonfmu_exit  # bundled next to this slave

_HERE = Path(__file__).resolve().parent
_MANIFEST = json.loads((_HERE / "manifest.json").read_text())

# pythonfmu's exporter corrupts the heap at exit() unless its state is emptied before
# (bundled fmus/pythonfmu_exit.py); only when the host is a Python program
pythonfmu_exit.install_for_python_host()


# the bundled loader: shared with the FMI 3.0 slave, named per physics build (sys.modules)
_loader = importlib.import_module(_MANIFEST["loader_module"])
_circuit_mod, L, _interface = _loader.load(_HERE, _MANIFEST)


class Hydropneumatic(_loader.CircuitAccess, Fmi2Slave):
    """Six-cylinder hydropneumatic suspension circuit of the half-vehicle (Qin et al. 2021)."""

    author = "hydrocosim"
    description = ("Hydropneumatic suspension circuit: six gas-spring cylinders with damping pipes, "
                   "LuGre seal friction and end stops, valves A-D, accumulators, pump, tension cylinder")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "hydropneumatic"
        import numpy as np

        self._manifest = _MANIFEST
        defaults = np.array([p["default"] for p in _MANIFEST["parameters"]], dtype=np.float64)
        self.circuit = _circuit_mod.Circuit(defaults)
        self._initialized = False
        for i, p in enumerate(_MANIFEST["parameters"]):
            if p.get("type") == "Boolean":
                var = Boolean(p["name"], causality=Fmi2Causality.parameter,
                              variability=Fmi2Variability.fixed, description=p["description"],
                              start=bool(p["default"]), getter=self._par_getter(i, bool),
                              setter=self._par_setter(i))
            else:
                var = Real(p["name"], causality=Fmi2Causality.parameter,
                           variability=Fmi2Variability.fixed, description=p["description"],
                           start=p["default"], getter=self._par_getter(i),
                           setter=self._par_setter(i))
            self.register_variable(var)
        self.register_variable(Real(
            "gas_precharge_volume", causality=Fmi2Causality.calculatedParameter,
            variability=Fmi2Variability.fixed, description="V0 = A1 L [m3]",
            getter=self._precharge_volume))
        self._register_inputs()
        self._register_outputs()
        self._index_ports(_interface)
        self._generic_set_real = functools.partial(Fmi2Slave.set_real, self)
        self._generic_get_real = functools.partial(Fmi2Slave.get_real, self)
        self._generic_get_integer = functools.partial(Fmi2Slave.get_integer, self)

    # bulk paths for inputs and outputs (CircuitAccess); anything else: pythonfmu's own
    # (bound once: the host calls these every step)
    def set_real(self, vrs, values):
        self._set_inputs_fast(vrs, values, self._generic_set_real)

    def get_real(self, vrs):
        return self._get_outputs_fast(vrs, "Real", self._generic_get_real)

    def get_integer(self, vrs):
        return self._get_outputs_fast(vrs, "Integer", self._generic_get_integer)

    def _register_inputs(self):
        for port in _interface.INPUTS:
            if port.kind == "Boolean":
                self.register_variable(Boolean(
                    port.name, causality=Fmi2Causality.input, variability=Fmi2Variability.discrete,
                    start=bool(self.circuit.inputs[port.index]), description=port.description,
                    getter=self._in_getter(port.index, bool), setter=self._in_setter(port.index)))
            else:
                self.register_variable(Real(
                    port.name, causality=Fmi2Causality.input, start=0.0,
                    description=port.description,
                    getter=self._in_getter(port.index), setter=self._in_setter(port.index)))

    def _register_outputs(self):
        for port in _interface.OUTPUTS:
            if port.kind == "Integer":
                var = Integer(port.name, causality=Fmi2Causality.output,
                              variability=Fmi2Variability.discrete, description=port.description,
                              getter=self._out_getter(port.index, int))
            else:
                var = Real(port.name, causality=Fmi2Causality.output,
                           variability=Fmi2Variability.continuous, description=port.description,
                           getter=self._out_getter(port.index))
            self.register_variable(var)

    # -- FMI life cycle -------------------------------------------------------------
    def exit_initialization_mode(self):
        self._initialize_checked(_interface, Fmi2Status.error)

    def do_step(self, current_time, step_size):
        try:
            self.circuit.step(step_size)
        except _circuit_mod.CircuitStepError as exc:
            self.log(f"t = {current_time + step_size:.6g} s: {exc}", Fmi2Status.discard)
            return False
        return True
