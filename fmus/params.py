"""Parameters of the hydropneumatic circuit: the one place for defaults and units.

Values from the paper (Qin et al. 2021, Tables 1-3) where it gives them, otherwise a
stated choice (see ../shared/docs/domain-notes.md for the readings). Field names are the
FMU's parameter names; each field's ``unit`` is declared in the model description.
Pressures are absolute. Signs: cylinder displacement compression positive, x = 0 at the
gas pre-charge volume.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from paramcheck import CheckedParameters
from fmus.physics.interface import consistency_problems
from fmus.physics.layout import PARAMETER_NAMES

__all__ = ["CircuitParameters", "parameter_table", "TABLE1_PRECHARGE_VOLUME_M3", "UNSTATED_RANGES"]

_P_ATM = 101325.0
TABLE1_PRECHARGE_VOLUME_M3 = 2.64e-4
_BORE = 0.060
_A1 = 0.25 * math.pi * _BORE**2


def _f(default: float, unit: str, description: str, *, gt: float | None = 0.0,
       ge: float | None = None, le: float | None = None) -> Any:
    kwargs: dict[str, Any] = {}
    if ge is not None:
        kwargs["ge"] = ge
    elif gt is not None:
        kwargs["gt"] = gt
    if le is not None:
        kwargs["le"] = le
    return Field(default, description=f"{description} [{unit}]",
                 json_schema_extra={"unit": unit}, **kwargs)


class CircuitParameters(CheckedParameters):
    """Every physical and numerical parameter of the circuit, with units in the docs (frozen;
    NaN, inf or a value outside a field's bounds is refused naming the field and its range)."""

    # cylinder (Table 3) and gas spring (Table 1)
    bore_diameter: float = _f(_BORE, "m", "Cylinder inner diameter, gas acts on its full area (Table 3)")
    rod_diameter: float = _f(0.050, "m", "Piston rod diameter; oil fills the annulus bore - rod (Table 3)")
    stroke: float = _f(0.155, "m", "Internal travel of the piston: compression room L plus extension room (Table 3)")
    gas_chamber_length: float = _f(
        TABLE1_PRECHARGE_VOLUME_M3 / _A1, "m",
        "Gas column length L at pre-charge, V0 = A1 L; default is Table 1's V0 = 2.64e-4 m3 "
        "(93.4 mm); the paper's ride study uses 85 mm")
    gas_precharge_pressure: float = _f(7e5 + _P_ATM, "Pa",
                                       "Gas pre-charge pressure, absolute (Table 1's 7e5 Pa read as gauge)")
    gas_polytropic_index: float = _f(1.3, "1", "Polytropic index n of the nitrogen (Table 1)", gt=0.9)
    top_stop_gas_length: float = _f(
        0.010, "m", "Gas column left when the piston meets the top stop (stated choice: "
        "head hardware keeps the gas volume finite)")
    end_stop_stiffness: float = _f(2e7, "N/m", "Contact stiffness of the top and bottom end stops (stated choice)")
    end_stop_damping: float = _f(2e4, "N.s/m", "Contact damping of the end stops (stated choice)", ge=0.0)
    chamber_dead_volume: float = _f(2e-5, "m3", "Oil in chamber and ports at full extension (stated choice)")
    # oil (Table 1, read as in domain-notes)
    oil_density: float = _f(870.0, "kg/m3", "Oil density (Table 1)")
    oil_viscosity: float = _f(8.7e-3, "Pa.s",
                              "Dynamic viscosity; Table 1's '10' read as 10 mm2/s kinematic")
    oil_bulk_modulus: float = _f(1.5e9, "Pa", "Effective bulk modulus of the oil")
    cavitation_pressure: float = _f(
        5e3, "Pa", "Absolute pressure at which oil cavitates (gas release; mineral oil: ~1-30 kPa). A negative "
        "value lets the oil take tension down to it: the paper's uncavitating model, which this project thinks "
        "unphysical (kept for the comparison, scenarios/sensitivity/unstated.yaml)", gt=None, ge=-1e10)
    ambient_pressure: float = _f(_P_ATM, "Pa", "Atmosphere on the rod side, absolute")
    tank_pressure: float = _f(_P_ATM, "Pa", "Tank pressure, absolute")
    # damping pipe (Table 1, paper 3.2.3)
    pipe_diameter: float = _f(7.5e-3, "m", "Damping pipe diameter d (Table 1)")
    pipe_length: float = _f(0.5, "m", "Damping pipe length l (Table 1)")
    pipe_loss_outflow: float = _f(1.0, "1", "Local loss coefficient for flow out of the chamber (xi1, stated)", ge=0.0)
    pipe_loss_inflow: float = _f(0.5, "1", "Local loss coefficient for flow into the chamber (xi2, stated)", ge=0.0)
    reynolds_critical: float = _f(2000.0, "1", "Laminar/turbulent switch of the friction factor (paper)")
    reynolds_blend: float = _f(0.05, "1", "Half-width of the smooth blend at the switch, fraction of it",
                               ge=0.0, le=0.5)
    # LuGre seal friction (Table 2)
    lugre_sigma0: float = _f(5e6, "N/m", "LuGre bristle stiffness sigma0 (Table 2)")
    lugre_sigma1: float = _f(30.0, "N.s/m", "LuGre pre-sliding damping sigma1 (Table 2)", ge=0.0)
    lugre_sigma2: float = _f(0.8, "N.s/m", "LuGre viscous friction sigma2 (Table 2)", ge=0.0)
    lugre_static_force: float = _f(400.0, "N", "LuGre static friction force Fs (Table 2)")
    lugre_coulomb_force: float = _f(100.0, "N", "LuGre Coulomb force Fc (Table 2)")
    lugre_stribeck_velocity: float = _f(0.02, "m/s", "LuGre Stribeck velocity vs (Table 2)")
    # circuit (paper Fig. 4; sizes are stated choices)
    line_volume: float = _f(2e-4, "m3", "Oil volume of the common line and hoses")
    valve_a_diameter: float = _f(8e-3, "m", "Valve A (pump -> line) orifice diameter")
    valve_b_diameter: float = _f(25e-3, "m", "Valve B (line -> tank) orifice diameter: the road-mode path")
    valve_c_diameter: float = _f(6e-3, "m", "Valve C (pump -> tension cylinder) orifice diameter")
    valve_d_diameter: float = _f(6e-3, "m", "Valve D (tension cylinder -> tank, release) orifice diameter")
    valve_discharge_coefficient: float = _f(0.7, "1", "Discharge coefficient of valves and ports")
    valve_opening_time: float = _f(0.05, "s", "Time a valve takes to open or close fully", ge=0.0)
    orifice_transition_pressure: float = _f(1e4, "Pa", "Pressure drop below which orifice flow turns laminar")
    pump_flow: float = _f(1.67e-4, "m3/s", "Pump delivery when on (10 L/min)", ge=0.0)
    pump_volume: float = _f(5e-5, "m3", "Oil volume between pump, relief valve and valves A, C")
    relief_pressure: float = _f(2.5e7, "Pa", "Relief valve cracking pressure above tank")
    relief_gain: float = _f(1e-10, "m3/(s.Pa)", "Relief valve flow per pressure above cracking")
    accumulator_a_gas_volume: float = _f(5e-4, "m3", "Accumulator A (holds the wheels lifted) gas volume")
    accumulator_a_precharge: float = _f(5e6, "Pa", "Accumulator A gas pre-charge, absolute")
    accumulator_b_gas_volume: float = _f(5e-4, "m3", "Accumulator B (holds track tension) gas volume")
    accumulator_b_precharge: float = _f(2e6, "Pa", "Accumulator B gas pre-charge, absolute")
    accumulator_dead_volume: float = _f(1e-5, "m3", "Oil volume in an accumulator's port when empty")
    accumulator_port_diameter: float = _f(6e-3, "m", "Accumulator port orifice diameter")
    tension_bore_diameter: float = _f(0.050, "m", "Tension cylinder bore (idler)")
    tension_volume: float = _f(1e-4, "m3", "Tension chamber oil volume at zero displacement")
    tension_initial_pressure: float = _f(3e6, "Pa", "Tension node pressure at start (track pre-load), absolute")
    # numerics
    max_internal_step: float = _f(1e-3, "s", "Longest implicit internal step inside one macro step")
    newton_tolerance: float = _f(1e-11, "1", "Newton tolerance on each node's oil amount, relative to its volume")
    # extension found on the measured rig data (cosim diagnose, docs/diagnose-findings.md)
    gas_heat_transfer: bool = Field(
        False, description="Gas exchanges heat with the wall (energy balance, time constant) instead "
        "of the fixed polytropic index; found on the bench-rig data [-]",
        json_schema_extra={"unit": ""})
    gas_thermal_time_constant: float = _f(0.42, "s", "Gas-to-wall thermal time constant "
                                          "(gas_heat_transfer; fitted on the bench rig: 0.42 s)")
    gas_heat_capacity_ratio: float = _f(1.4, "1", "Heat capacity ratio of the gas (nitrogen 1.4; "
                                        "gas_heat_transfer)", gt=1.0)

    @model_validator(mode="after")
    def _consistent(self) -> "CircuitParameters":
        problems = consistency_problems(self.to_array())
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def to_array(self) -> np.ndarray:
        """Parameters as the physics kernels' float64 array (layout.PARAMETER_NAMES order)."""
        return np.array([getattr(self, n) for n in PARAMETER_NAMES], dtype=np.float64)

    @property
    def gas_precharge_volume(self) -> float:
        """V0 = A1 L (m3)."""
        return 0.25 * math.pi * self.bore_diameter**2 * self.gas_chamber_length


# Ranges of the choices the paper leaves open (issue 13), for the sensitivity study and the
# paper-configuration fit (scenarios/sensitivity/unstated.yaml, docs/sensitivity.md).
# name -> (low, high, why); the defaults above stay the nominal.
UNSTATED_RANGES: dict[str, tuple[float, float, str]] = {
    "end_stop_stiffness": (5.0e6, 1.0e8, "N/m; reasoned: an elastomer bump stop (~5e6) to a metal stop on an oil cushion (~1e8)"),
    "end_stop_damping": (5.0e3, 6.0e4, "N s/m; reasoned: 0.1-1.5 of critical for the 20 kg wheel on 2e7 N/m (2 sqrt(k m) = 4.0e4)"),
    "pipe_loss_outflow": (0.5, 2.0, "1; source: sharp-edged pipe entrance 0.5 and exit 1.0 (White, Fluid Mechanics, table 6.5), plus fittings up to ~1"),
    "pipe_loss_inflow": (0.3, 1.5, "1; source: as pipe_loss_outflow, rounded entrance 0.3 to sharp exit plus fittings"),
    "oil_bulk_modulus": (5.0e8, 1.8e9, "Pa; reasoned: air-free mineral oil 1.5-1.8 GPa; ~1 % entrained air at a few bar gives an effective 0.5-1 GPa"),
    "accumulator_b_gas_volume": (2.5e-4, 2.0e-3, "m3, the tensioner's spring (gas on the tension node); reasoned: 0.25-2 L accumulators; rate n p A^2 / V_gas ~80-10 kN/m at 3 MPa"),
}


def parameter_table() -> list[dict[str, Any]]:
    """Name, default, unit and description of every parameter, in kernel order."""
    fields = CircuitParameters.model_fields
    rows = []
    for name in PARAMETER_NAMES:
        f = fields[name]
        row = {"name": name, "default": float(f.default), "unit": f.json_schema_extra["unit"],
               "description": f.description, "type": "Boolean" if f.annotation is bool else "Real"}
        for meta in f.metadata:  # annotated_types bounds: Gt, Ge, Le
            for bound in ("gt", "ge", "le"):
                if hasattr(meta, bound):
                    row[bound] = float(getattr(meta, bound))
        rows.append(row)
    return rows
