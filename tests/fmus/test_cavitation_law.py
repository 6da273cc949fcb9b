"""The cavitation law as a parameter (issue 13): the default clamps an oil chamber at the
cavitation pressure (a cavity forms, the project's law); a negative cavitation pressure
lets the oil take tension below zero absolute, the paper's uncavitating model. Checked
against the incompressible pipe law (domain-notes section 2) on a suction stroke through a
1.5 mm pipe: without the clamp the chamber must fall to the pressure that drives the
stroke's flow A2 v through the pipe, far below zero absolute."""
from __future__ import annotations

import math

import pytest

from fmus.params import CircuitParameters
from fmus.physics import components as C
from fmus.physics import layout as L
from fmus.physics.circuit import Circuit

P = CircuitParameters()
A2 = math.pi / 4 * (P.bore_diameter**2 - P.rod_diameter**2)


def _suction_min_pressure(**overrides) -> float:
    """Lowest oil pressure of cylinder 1 over a constant-speed compression (suction) stroke."""
    c = Circuit(P.model_copy(update={"pipe_diameter": 1.5e-3, **overrides}).to_array())
    h, v = 1e-3, 0.2
    for iv, cmd in enumerate((0, 1, 0, 0)):  # road mode: valve B joins the line to the tank
        c.set_input(L.IN_VALVE + iv, cmd)
    for i in range(L.N_CYL):
        c.set_input(L.IN_X + i, -0.03)
    c.initialize()
    pmin = math.inf
    for n in range(300):
        for i in range(L.N_CYL):
            c.set_input(L.IN_X + i, -0.03 + v * n * h)
            c.set_input(L.IN_V + i, v)
        c.step(h)
        pmin = min(pmin, float(c.outputs()[L.OC_P_OIL]))
    return pmin


def test_the_default_clamps_and_a_negative_cavitation_pressure_lets_the_oil_take_tension():
    assert _suction_min_pressure() == pytest.approx(P.cavitation_pressure)
    p = _suction_min_pressure(cavitation_pressure=-1.0e9)
    # the pressure that pulls the stroke's flow A2 v in through the pipe from the tank (the
    # chamber's oil expands by |p| / K at that pressure: the flow as oil at tank pressure is less)
    q = A2 * 0.2 * (1.0 + p / P.oil_bulk_modulus)
    lo, hi = -5e8, P.tank_pressure
    for _ in range(200):  # bisection on the pipe law: flow(p_tank - p) = q
        mid = 0.5 * (lo + hi)
        flow, _ = C.pipe_flow(mid - P.tank_pressure, P.oil_density, P.oil_viscosity, 1.5e-3, P.pipe_length,
                              P.pipe_loss_outflow, P.pipe_loss_inflow, P.reynolds_critical, P.reynolds_blend)
        lo, hi = (mid, hi) if abs(flow) >= q else (lo, mid)
    assert p < 0.0
    assert p == pytest.approx(0.5 * (lo + hi), rel=0.01)
    with pytest.raises(ValueError):  # bounded all the same
        CircuitParameters(cavitation_pressure=-1e11)
