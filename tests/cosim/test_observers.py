"""Observers against closed forms: the crest factor of a sine is sqrt(2), so EF of four
whole-period sines is 4 * 2 = 8; BD is taken from the value at the window start."""
from __future__ import annotations

import math

import pytest

from cosim.master import Master, System
from cosim.observers import InterfaceEnergy, RideMetrics, crest_factor
from cosim.units.base import UnitBase, VariableInfo


class SineHull(UnitBase):
    """Outputs hull.* as sines of time (s); hull.z sits on a static offset of 0.05 m."""

    def __init__(self):
        self.name = "chassis"
        self._t = 0.0

    def variables(self):
        return {n: VariableInfo(n, "output", "Real") for n in ("hull.az", "hull.z", "hull.pitch_acc", "hull.pitch")}

    def set(self, values):
        pass

    def get(self, names):
        w = 2 * math.pi
        vals = {
            "hull.az": 3.0 * math.sin(w * self._t),
            "hull.z": 0.05 + 0.01 * math.sin(w * self._t),
            "hull.pitch_acc": 0.5 * math.cos(w * self._t),
            "hull.pitch": 0.02 + 0.001 * math.sin(2 * w * self._t),
        }
        return [vals[n] for n in names]

    def step(self, t, h):
        self._t = t + h


def test_ride_metrics_of_sines():
    ride = RideMetrics(unit="chassis", t_start_s=1.0, t_end_s=3.0)
    r = Master(System(units=[SineHull()]), macro_step=1e-3, observers=[ride]).run(4.0)
    assert r.ok
    s = ride.summary()
    for k in ("CF_BA", "CF_BD", "CF_AA", "CF_PA"):
        assert s[k] == pytest.approx(math.sqrt(2), rel=2e-3), k
    assert s["EF"] == pytest.approx(8.0, rel=4e-3)
    assert s["window_s"] == [pytest.approx(1.0), pytest.approx(3.0)]
    assert s["bounce_reference_m"] == pytest.approx(0.05, abs=1e-9)
    assert s["peak_bounce_acc"] == pytest.approx(3.0, rel=1e-6)


def test_crest_factor_helper():
    assert crest_factor([1, -1, 1, -1]) == 1.0
    assert math.isnan(crest_factor([]))


def test_interface_energy_observer_reports_port(tmp_path):
    """Reads the master's port columns: the final total equals the energy the run's
    coupling created (= total energy change of the undamped two-mass system)."""
    from cosim_analytic import PARAMS, build_system
    from cosim.observers import MemoryRecorder
    from cosim.units.scripted import two_mass_energy

    system, _, _ = build_system()
    en, rec = InterfaceEnergy(), MemoryRecorder()
    Master(system, macro_step=2e-3, measure_energy=True, observers=[en, rec]).run(2.0)
    f = rec.frame()
    e0 = two_mass_energy(PARAMS, *f.iloc[0][["mass1.position", "mass1.velocity", "mass2.position", "mass2.velocity"]])
    e1 = two_mass_energy(PARAMS, *f.iloc[-1][["mass1.position", "mass1.velocity", "mass2.position", "mass2.velocity"]])
    port = en.summary()["mass1.force"]
    assert port["total_J"] == pytest.approx(e1 - e0, rel=0.05)
    assert port["peak_abs_total_J"] >= abs(port["total_J"])
