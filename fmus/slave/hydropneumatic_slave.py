"""pythonfmu slave of the hydropneumatic circuit: declares variables, calls the physics.

Bundled into the FMU's resources by ``fmus.build`` next to ``manifest.json`` (parameter
names, defaults, units) and the physics package under a content-hashed name, so two
FMUs built from different sources can share one process. Runtime needs: numpy, numba.

Signs and units: see the physics package (compression positive, SI, absolute pressures).
"""
from __future__ import annotations

import importlib
import json
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

_HERE = Path(__file__).resolve().parent
_MANIFEST = json.loads((_HERE / "manifest.json").read_text())


# the bundled loader: shared with the FMI 3.0 slave, named per physics build (sys.modules)
_circuit_mod, L, _interface = importlib.import_module(_MANIFEST["loader_module"]).load(_HERE, _MANIFEST)


class Hydropneumatic(Fmi2Slave):
    """Six-cylinder hydropneumatic suspension circuit of the half-vehicle (Qin et al. 2021)."""

    author = "hydrocosim"
    description = ("Hydropneumatic suspension circuit: six gas-spring cylinders with damping pipes, "
                   "LuGre seal friction and end stops, valves A-D, accumulators, pump, tension cylinder")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "hydropneumatic"
        import numpy as np

        self._np = np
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

    # -- variable plumbing ----------------------------------------------------------
    def _par_getter(self, i, kind=float):
        return lambda: kind(self.circuit.par[i])

    def _par_setter(self, i):
        def setter(value):
            if not self._initialized:
                self.circuit.par[i] = float(value)
        return setter

    def _precharge_volume(self):
        par = self.circuit.par
        bore = par[L.P_BORE_DIAMETER]
        return float(0.7853981633974483 * bore * bore * par[L.P_GAS_CHAMBER_LENGTH])

    def _in_getter(self, idx, kind=float):
        return lambda: kind(self.circuit.inputs[idx])

    def _in_setter(self, idx):
        return lambda value: self.circuit.set_input(idx, float(value))

    def _out_getter(self, idx, kind=float):
        return lambda: kind(self.circuit.outputs()[idx])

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
        problems = _check_parameters(self.circuit.par, L)
        if problems:
            msg = "invalid parameters: " + "; ".join(problems)
            self.log(msg, Fmi2Status.error)
            raise ValueError(msg)
        self.circuit.initialize()
        self._initialized = True

    def do_step(self, current_time, step_size):
        try:
            self.circuit.step(step_size)
        except _circuit_mod.CircuitStepError as exc:
            self.log(f"t = {current_time + step_size:.6g} s: {exc}", Fmi2Status.discard)
            return False
        return True

    # -- state: the whole internal state, not only registered variables -----------------
    def _get_fmu_state(self):
        c = self.circuit
        return {"state": c.state.tolist(), "inputs": c.inputs.tolist(), "par": c.par.tolist(),
                "initialized": self._initialized}

    def _set_fmu_state(self, state):
        np = self._np
        c = self.circuit
        c.par[:] = np.asarray(state["par"], dtype=np.float64)
        c.inputs[:] = np.asarray(state["inputs"], dtype=np.float64)
        c.set_state(np.asarray(state["state"], dtype=np.float64))
        self._initialized = bool(state["initialized"])


def _check_parameters(par, layout):
    """Bounds from the manifest (the pydantic model's) plus the physics' consistency rules."""
    problems = []
    for i, p in enumerate(_MANIFEST["parameters"]):
        v = par[i]
        if not (v == v) or v in (float("inf"), float("-inf")):
            problems.append(f"{p['name']} = {v} is not finite")
        elif "gt" in p and not v > p["gt"]:
            problems.append(f"{p['name']} = {v} must be > {p['gt']}")
        elif "ge" in p and not v >= p["ge"]:
            problems.append(f"{p['name']} = {v} must be >= {p['ge']}")
        elif "le" in p and not v <= p["le"]:
            problems.append(f"{p['name']} = {v} must be <= {p['le']}")
    return problems + _interface.consistency_problems(par)
