"""The circuit's interface: every input and output with its slot, type, unit and meaning.

One table used by the FMU slave (to register variables), the builder (units and
model-structure dependencies) and the docs. Names follow FMI structured naming; signs:
compression positive, pressures absolute, oil flow positive into the chamber.
"""
from __future__ import annotations

from typing import NamedTuple

from . import layout as L

__all__ = ["Port", "INPUTS", "OUTPUTS", "consistency_problems"]


class Port(NamedTuple):
    """One interface variable.

    name: FMI name; index: slot in the inputs/outputs array; kind: Real|Integer|Boolean;
    unit: SI unit ('' for none); description: meaning and sign; depends: names of inputs
    it depends on directly (direct feedthrough), empty if only through the state.
    """

    name: str
    index: int
    kind: str
    unit: str
    description: str
    depends: tuple = ()


def _inputs():
    rows = []
    for i in range(L.N_CYL):
        c = f"cylinder[{i + 1}]"
        rows.append(Port(f"{c}.displacement", L.IN_X + i, "Real", "m",
                         "Relative displacement, compression positive, 0 at gas pre-charge volume"))
        rows.append(Port(f"{c}.velocity", L.IN_V + i, "Real", "m/s",
                         "Relative velocity, compression positive"))
    rows.append(Port("tension.displacement", L.IN_XT, "Real", "m",
                     "Tension cylinder displacement, compression positive (idler pushed in)"))
    rows.append(Port("tension.velocity", L.IN_VT, "Real", "m/s", "Tension cylinder velocity"))
    for iv, letter in enumerate("abcd"):
        rows.append(Port(f"valve_{letter}.command", L.IN_VALVE + iv, "Boolean", "",
                         f"Valve {letter.upper()} commanded open (road mode: only B open)"))
    rows.append(Port("pump.command", L.IN_PUMP, "Boolean", "", "Pump on"))
    return tuple(rows)


def _outputs():
    rows = []
    for i in range(L.N_CYL):
        c = f"cylinder[{i + 1}]"
        b = i * L.OUT_CYL_STRIDE
        x, v = f"{c}.displacement", f"{c}.velocity"
        rows += [
            Port(f"{c}.force", b + L.OC_FORCE, "Real", "N",
                 "Force on the wheel, compression positive (gas - oil + friction + end stop)", (x, v)),
            Port(f"{c}.p_gas", b + L.OC_P_GAS, "Real", "Pa", "Gas pressure, absolute", (x,)),
            Port(f"{c}.p_oil", b + L.OC_P_OIL, "Real", "Pa", "Oil chamber pressure, absolute"),
            Port(f"{c}.oil_flow", b + L.OC_FLOW, "Real", "m3/s",
                 "Oil flow through the damping pipe, positive into the chamber"),
            Port(f"{c}.friction_force", b + L.OC_FRICTION, "Real", "N",
                 "LuGre seal friction, compression positive", (v,)),
            Port(f"{c}.stop_force", b + L.OC_STOP_FORCE, "Real", "N",
                 "End-stop contact force, compression positive", (x, v)),
            Port(f"{c}.end_stop", b + L.OC_STOP, "Integer", "",
                 "End stop in contact: +1 top (positive breakdown), -1 bottom (negative), 0 none", (x,)),
        ]
    rows += [
        Port("tension.force", L.OUT_TENSION_FORCE, "Real", "N",
             "Tension cylinder force, positive pushes the idler outward"),
        Port("tension.pressure", L.OUT_TENSION_PRESSURE, "Real", "Pa", "Tension node pressure, absolute"),
        Port("accumulator_a.pressure", L.OUT_ACC_A_PRESSURE, "Real", "Pa", "Accumulator A pressure, absolute"),
        Port("accumulator_b.pressure", L.OUT_ACC_B_PRESSURE, "Real", "Pa", "Accumulator B pressure, absolute"),
        Port("line.pressure", L.OUT_LINE_PRESSURE, "Real", "Pa", "Common line pressure, absolute"),
        Port("pump.pressure", L.OUT_PUMP_PRESSURE, "Real", "Pa", "Pump node pressure, absolute"),
    ]
    for iv, letter in enumerate("abcd"):
        rows.append(Port(f"valve_{letter}.opening", L.OUT_VALVE_OPENING + iv, "Real", "1",
                         f"Valve {letter.upper()} opening, 0 closed .. 1 open"))
    rows.append(Port("oil.volume_total", L.OUT_OIL_TOTAL, "Real", "m3",
                     "Oil in all volumes plus net oil returned to the tank: conserved"))
    return tuple(rows)


INPUTS = _inputs()
OUTPUTS = _outputs()


def consistency_problems(par) -> list:
    """Problems between parameters (array in layout order) that no single bound catches."""
    problems = []
    if par[L.P_ROD_DIAMETER] >= par[L.P_BORE_DIAMETER]:
        problems.append("rod_diameter must be smaller than bore_diameter")
    if not par[L.P_TOP_STOP_GAS_LENGTH] < par[L.P_GAS_CHAMBER_LENGTH] < par[L.P_STROKE]:
        problems.append("need top_stop_gas_length < gas_chamber_length < stroke")
    if par[L.P_LUGRE_COULOMB_FORCE] > par[L.P_LUGRE_STATIC_FORCE]:
        problems.append("lugre_coulomb_force must not exceed lugre_static_force")
    return problems
