"""run_scenario with the project's real hydropneumatic FMU (the chassis is the stand-in hull).

Checks against: Newton's law at rest (six cylinder forces carry the hull's weight once
the hull has settled on flat ground, standing still), conservation of the circuit's oil
volume (``oil.volume_total``) over a run with valve switching, and the builtin-FMU
cache (one build per source digest).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.run import builtin_fmu_path, run_scenario
from cosim.scenario import load_scenario, scenario_from_dict
from test_run_fakes import MASS, G, FakeChassis

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The builtin FMU, built through the scenario layer's cache into a temp cache folder."""
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    try:
        p = builtin_fmu_path()
        again = builtin_fmu_path()
        assert again == p and p.stat().st_mtime == again.stat().st_mtime
        yield p
    finally:
        mp.undo()


def units(fmu: Path, scenario, **chassis) -> dict:
    from cosim.units.fmu import FMUUnit

    return {"hydraulics": FMUUnit(fmu, name="hydraulics", parameters=dict(scenario.units.hydraulics.parameters)),
            "chassis": FakeChassis(speed_m_per_s=scenario.speed_kmh / 3.6, x_static_m=0.0, **chassis)}


def test_hull_weight_is_carried_at_rest(fmu: Path) -> None:
    """Standing on flat ground in road mode: sum of cylinder forces -> M g (fake hull: no wheel mass)."""
    sc = scenario_from_dict({
        "master": {"end_time_s": 2.0, "macro_step_s": 1e-3, "algorithm": "gauss-seidel"},
        "road": {"type": "flat"}, "speed_kmh": 0.0,
        "units": {"hydraulics": {"path": str(fmu), "parameters": {"pipe_diameter": 0.006}}},
        "events": [{"time_s": 0.0, "mode": "road"}],
        "outputs": {"variables": ["chassis.hull.*", "hydraulics.cylinder[1..6].force"]}})
    cols = ["time"] + [f"hydraulics.cylinder[{i}].force" for i in range(1, 7)]
    s = run_scenario(sc, None, units=units(fmu, sc), keep_series=cols)
    assert s.status == "ok", s.message
    last = [np.mean(s.series[c][-200:]) for c in cols[1:]]
    assert sum(last) == pytest.approx(MASS * G, rel=0.01)
    assert s.breakdowns == []


def test_oil_volume_is_conserved_through_a_mode_schedule(fmu: Path) -> None:
    """road -> lift -> hold wheels -> hold: the circuit's total oil volume stays put (the FMU's conserved output)."""
    sc = scenario_from_dict({
        "master": {"end_time_s": 1.5, "macro_step_s": 1e-3, "algorithm": "gauss-seidel"},
        "road": {"type": "flat"}, "speed_kmh": 0.0,
        "units": {"hydraulics": {"path": str(fmu)}},
        "events": [{"time_s": 0.0, "mode": "road"}, {"time_s": 0.3, "mode": "lift"},
                   {"time_s": 0.9, "mode": "hold_wheels"}, {"time_s": 1.2, "mode": "hold"}],
        "outputs": {"variables": ["chassis.hull.*", "hydraulics.oil.volume_total", "hydraulics.valve_a.command"]}})
    s = run_scenario(sc, None, units=units(fmu, sc), keep_series=["time", "hydraulics.oil.volume_total",
                                                                   "hydraulics.valve_a.command"])
    assert s.status == "ok", s.message
    v = np.asarray(s.series["hydraulics.oil.volume_total"])
    assert np.all(np.isfinite(v)) and np.ptp(v) <= 1e-6 * abs(v[0])
    a = np.asarray(s.series["hydraulics.valve_a.command"], dtype=bool)
    t = np.asarray(s.series["time"])
    assert not a[t <= 0.3].any() and a[(t > 0.301) & (t <= 0.9)].all() and not a[t > 0.901].any()


def test_shipped_scenarios_reference_real_variables(fmu: Path) -> None:
    """Every shipped file's connections, events, outputs and FMU parameters exist in the real units."""
    from chassis import TrackedChassis
    from cosim.scenario import check_scenario
    from cosim.units.fmu import read_fmu_variables

    ch = TrackedChassis(track="band")
    try:
        chassis_vars = {v.name: v for v in ch.variables()}
    finally:
        ch.close()
    for name in ("trapezoid.yaml", "step.yaml", "rail.yaml", "mode-switch.yaml"):
        check_scenario(load_scenario(SCENARIOS / name),
                       {"hydraulics": read_fmu_variables(fmu), "chassis": chassis_vars})
