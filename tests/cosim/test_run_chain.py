"""The chain track (90 rigid shoes, idler on the tension cylinder) co-simulated with the
hydropneumatic FMU, at rest on flat ground (1 s).

Checks against: a closed-form model of the tensioner written here (the idler's cylinder
on an isolated node with accumulator B: oil conserved, polytropic gas, compressible
oil), evaluated at the idler displacement the chain reports; the idler's equilibrium (two
runs pull it back against the cylinder's push, wrapped by about 180 deg); the weight (the
cylinders carry the hull and what hangs on it, the runs can only pull the end wheels up,
by at most the track tension each) and each wheel's own equilibrium on its shoes.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from chassis.params import ChassisParameters
from cosim.run import run_scenario
from cosim.scenario import scenario_from_dict
from fmus.params import CircuitParameters

WINDOW_S = (0.6, 1.0)


def _tensioner_force(x: float, p: CircuitParameters) -> float:
    """Tension cylinder force (N) at idler displacement x (m, pushed in positive), valves C
    and D shut: the oil of the tension chamber and accumulator B is what it was at x = 0,
    both at tension_initial_pressure; quasi-static (no flow through the port)."""
    area = math.pi / 4 * p.tension_bore_diameter**2
    k, pref = p.oil_bulk_modulus, p.tank_pressure

    def oil(pressure: float, xt: float) -> float:  # m3 at the reference pressure
        chamber = (p.tension_volume - area * xt) * (1 + (pressure - pref) / k)
        gas = p.accumulator_b_gas_volume * (p.accumulator_b_precharge / pressure) ** (1 / p.gas_polytropic_index)
        acc = p.accumulator_dead_volume * (1 + (p.accumulator_b_precharge - pref) / k) + p.accumulator_b_gas_volume - gas
        return chamber + acc

    total = oil(p.tension_initial_pressure, 0.0)
    pressure = brentq(lambda q: oil(q, x) - total, 1.01 * p.accumulator_b_precharge, 1e8)
    return (pressure - p.ambient_pressure) * area


def test_chain_track_at_rest_tension_and_wheel_loads() -> None:
    hyd = {"pipe_diameter": 0.006, "pipe_length": 0.5, "gas_chamber_length": 0.085}
    sc = scenario_from_dict({
        "name": "chain-rest",
        "units": {"hydraulics": {"type": "fmu", "path": "builtin", "parameters": hyd},
                  "chassis": {"type": "pybullet", "track": "chain", "parameters": {"static_compression_m": 0.0195}}},
        "master": {"algorithm": "gauss-seidel", "macro_step_s": 1e-3, "end_time_s": WINDOW_S[1]},
        "road": {"type": "flat"},
        "speed_kmh": 0.0,
        # every valve shut, the pump off (their start values): the tension node is closed on accumulator B
        "hold": [f"hydraulics.{v}.command" for v in ("valve_a", "valve_b", "valve_c", "valve_d", "pump")],
    })
    names = (["time", "chassis.tension.displacement", "chassis.track.tension", "hydraulics.tension.force"]
             + [f"chassis.wheel[{i}].contact_force" for i in range(1, 7)]
             + [f"hydraulics.cylinder[{i}].force" for i in range(1, 7)])
    s = run_scenario(sc, None, keep_series=names)
    assert s.status == "ok", s.message
    t = np.asarray(s.series["time"])
    w = (t >= WINDOW_S[0]) & (t <= WINDOW_S[1])
    mean = {n: float(np.mean(np.asarray(s.series[n])[w])) for n in names[1:]}
    hp = CircuitParameters(**hyd)
    cp = ChassisParameters(static_compression_m=0.0195)
    g = cp.gravity_m_per_s2

    # the FMU's tensioner follows its spring law at the displacement the chain gives it
    force = mean["hydraulics.tension.force"]
    assert force == pytest.approx(_tensioner_force(mean["chassis.tension.displacement"], hp), rel=5e-3)
    assert abs(mean["chassis.tension.displacement"]) > 1e-3  # the idler did move: the law is tested off x = 0
    # the chain holds the idler against it with both runs. The top run leaves it level, the
    # front run dips to wheel 1 by some angle a; along the idler's (horizontal) slide
    # F = T (1 + cos a), and the chain reports T' = |resultant of the shoe forces| / 2 =
    # T cos(a / 2), so T' / (F / 2) = 1 / cos(a / 2): 1 for a straight wrap, 1.13 at a = 55 deg
    tension = mean["chassis.track.tension"]
    assert 1.0 <= tension / (force / 2) <= 1.13, (tension, force)

    # the cylinders carry the hull and what hangs on it (top run, idler, sprocket), plus the
    # runs' pull on the two end wheels (at most the track tension each)
    cyl = np.array([mean[f"hydraulics.cylinder[{i}].force"] for i in range(1, 7)])
    hung = (cp.shoe_mass_kg / cp.sprocket_pitch_m * abs(cp.idler_x_m - cp.sprocket_x_m)
            + cp.idler_mass_kg + cp.sprocket_mass_kg) * g
    pull = cyl.sum() - cp.hull_mass_kg * g - hung
    assert 0.0 < pull <= 2 * tension, (pull, tension)
    # each wheel stands on its shoes: their forces hold its cylinder's push and its weight
    # (magnitudes: at least the vertical balance, at the end wheels the run's pull on top)
    contact = np.array([mean[f"chassis.wheel[{i}].contact_force"] for i in range(1, 7)])
    carried = cyl + cp.wheel_assembly_mass_kg * g
    assert np.all(contact >= 0.97 * carried), (contact, carried)
    assert contact[1:5] == pytest.approx(carried[1:5], rel=0.05)
    assert contact.sum() <= carried.sum() + 2 * tension
