"""Observers against closed forms: the crest factor of a sine is sqrt(2), so EF of four
whole-period sines is 4 * 2 = 8; BD is taken from the value at the window start."""
from __future__ import annotations

import math

import pytest

from cosim.master import Master, System
from cosim.observers import InterfaceEnergy, RideMetrics, crest_factor
from cosim.errors import BadInput
from cosim.units.base import UnitBase, VariableInfo


class SineHull(UnitBase):
    """Outputs hull.* as sines of time (s): bounce acceleration 3 sin(wt) (as its velocity
    -3/w cos(wt)), pitch acceleration 0.5 cos(wt) (rate 0.5/w sin(wt)); hull.z sits on a
    static offset of 0.05 m, the pitch on 0.02 rad."""

    W = 2 * math.pi

    def __init__(self):
        self.name = "chassis"
        self._t = 0.0

    def variables(self):
        return {n: VariableInfo(n, "output", "Real") for n in ("hull.vz", "hull.z", "hull.pitch_rate", "hull.pitch")}

    def set(self, values):
        pass

    def get(self, names):
        w, t = self.W, self._t
        vals = {
            "hull.vz": -3.0 / w * math.cos(w * t),
            "hull.z": 0.05 + 0.01 * math.sin(w * t),
            "hull.pitch_rate": 0.5 / w * math.sin(w * t),
            "hull.pitch": 0.02 + 0.001 * math.sin(2 * w * t),
        }
        return [vals[n] for n in names]

    def step(self, t, h):
        self._t = t + h


def _sine_run(h: float, **kw):
    ride = RideMetrics(unit="chassis", t_start_s=1.0, t_end_s=3.0, **kw)
    r = Master(System(units=[SineHull()]), macro_step=h, observers=[ride]).run(4.0)
    assert r.ok
    return ride.summary()


def test_ride_metrics_of_sines():
    """Against the closed form: the crest factor of a whole-period sine is sqrt(2), EF of four
    is 8; the bounce acceleration's 5 ms interval means peak at 3 sinc(pi f dt) cos(pi f dt)
    (the grid's intervals straddle the crest); BD from the value at the window start."""
    s = _sine_run(1e-3)
    for k in ("CF_BA", "CF_BD", "CF_AA", "CF_PA"):
        assert s[k] == pytest.approx(math.sqrt(2), rel=2e-3), k
    assert s["EF"] == pytest.approx(8.0, rel=4e-3)
    assert s["window_s"] == [pytest.approx(1.0), pytest.approx(3.0)]
    assert s["samples"] == 400 and s["sample_interval_s"] == 5e-3 and s["interpolated_points"] == 0
    assert s["bounce_reference_m"] == pytest.approx(0.05, abs=1e-9)
    x = math.pi * 1.0 * 5e-3
    assert s["peak_bounce_acc"] == pytest.approx(3.0 * math.sin(x) / x * math.cos(x), rel=1e-9)


def test_ride_metrics_do_not_depend_on_the_communication_step():
    """The same signals run at 1 ms and 2.5 ms give the same samples (the grid points are
    communication points: equal to rounding); at 3 ms (not dividing 5 ms) the grid points
    are interpolated between rows and agree to the interpolation error of a 3 ms chord."""
    a, b, c = _sine_run(1e-3), _sine_run(2.5e-3), _sine_run(3e-3)
    for k in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc"):
        assert b[k] == pytest.approx(a[k], rel=1e-9), k
        assert c[k] == pytest.approx(a[k], rel=2e-3), k
    # grid points j * 5 ms, j = 200..600: rows every 3 ms fall on those with j a multiple of 3 (134)
    assert c["interpolated_points"] == 401 - 134 and b["interpolated_points"] == 0


def test_ride_metrics_of_a_series_equal_the_observer():
    """ride_metrics_of_series on the rows an observer saw gives the observer's numbers."""
    from cosim.observers import MemoryRecorder
    from cosim.observers.ride import ride_metrics_of_series

    ride = RideMetrics(unit="chassis", t_start_s=0.5, sample_interval_s=2e-3)
    rec = MemoryRecorder()
    Master(System(units=[SineHull()]), macro_step=1e-3, observers=[ride, rec]).run(2.0)
    f = rec.frame()
    got = ride_metrics_of_series(f["time"], f["chassis.hull.vz"], f["chassis.hull.pitch_rate"], f["chassis.hull.z"],
                                 f["chassis.hull.pitch"], sample_interval_s=2e-3, window_s=(0.5, None))
    assert got == ride.summary()
    with pytest.raises(BadInput, match="sample_interval_s"):
        RideMetrics(sample_interval_s=0.0)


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


def _irregular_times(rng, n):
    """n + 1 row times (s) of whole 0.25 ms ticks, 1 to 8 ticks apart: some on the 5 ms grid, some between."""
    import numpy as np

    return np.concatenate(([0], np.cumsum(rng.integers(1, 9, size=n)))) * 2.5e-4


def _feed(rows, info, by_row, by_block, rng, max_block):
    """Start both observers; rows one by one to by_row, in blocks of random sizes (1 to max_block) to by_block."""
    for ob in (by_row, by_block):
        ob.start(info)
    for n, r in enumerate(rows.tolist()):
        by_row.observe(n, r[0], r)
    i = 0
    while i < len(rows):
        k = int(rng.integers(1, max_block))
        by_block.observe_block(rows[i:i + k])
        i += k


@pytest.mark.parametrize("seed", range(6))
def test_breakdowns_on_a_grid_take_blocks_as_they_take_rows(seed):
    """Breakdowns with a sample grid: fed in blocks of random sizes (the compiled loop's way)
    they find the same events as fed row by row (the reference: ``observe``), on irregular
    row times (whole ticks of 0.25 ms, some rows on the 5 ms grid, some between) with the
    end_stop flags switching often."""
    from types import SimpleNamespace

    import numpy as np

    from cosim.observers import Breakdowns

    rng = np.random.default_rng(seed)
    t = _irregular_times(rng, 3000)
    flags = np.zeros((len(t), 2))
    for c in range(2):
        state = 0
        for i in range(1, len(t)):
            if rng.random() < 0.03:
                state = int(rng.integers(-1, 2))
            flags[i, c] = state
    rows = np.column_stack([t, flags])
    info = SimpleNamespace(columns=["time", "h.cylinder[1].end_stop", "h.cylinder[2].end_stop"], start_time_s=0.0)
    by_row, by_block = (Breakdowns(unit="h", cylinders=[1, 2], sample_interval_s=5e-3) for _ in range(2))
    _feed(rows, info, by_row, by_block, rng, 400)
    for ob in (by_row, by_block):
        ob.finish(None)
    assert len(by_row.events) > 10
    assert by_block.events == by_row.events


@pytest.mark.parametrize("seed", range(6))
def test_ride_metrics_take_blocks_as_they_take_rows(seed):
    """RideMetrics fed in blocks of random sizes (the compiled loop's) give the same summary,
    to the bit, as fed row by row (the reference: ``add``): irregular row times, some rows on
    the 5 ms grid and some between (interpolated), a window starting and ending between rows."""
    from types import SimpleNamespace

    import numpy as np

    rng = np.random.default_rng(seed)
    t = _irregular_times(rng, 4000)
    sig = np.cumsum(rng.normal(size=(len(t), 4)), axis=0) * 1e-3
    rows = np.column_stack([t, sig])
    names = ["time", "c.hull.vz", "c.hull.z", "c.hull.pitch_rate", "c.hull.pitch"]
    info = SimpleNamespace(columns=names, start_time_s=0.0)
    by_row, by_block = (RideMetrics(unit="c", t_start_s=0.0123, t_end_s=float(t[-1]) - 0.0371) for _ in range(2))
    _feed(rows, info, by_row, by_block, rng, 500)
    a, b = by_row.summary(), by_block.summary()
    assert a["samples"] > 100 and a["interpolated_points"] > 10
    assert a == b
