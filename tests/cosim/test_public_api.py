"""The public API (cosim.simulate, cosim.load_scenario, cosim.check): what a notebook user types.

Checks against: the analytic bounce frequency of the stand-in hull on six linear springs
(omega = sqrt(6 k / M), test_run_fakes), which only comes out of the returned DataFrame if
the time series is the run's; the overrides given (the end time, the recorded columns);
the import cost (a fresh interpreter importing cosim loads none of its heavy parts).
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.errors import RunFailed, ScenarioError
from test_run_fakes import K, MASS, fake_units

FLAT = {"master": {"end_time_s": 2.0, "macro_step_s": 1e-3, "algorithm": "gauss-seidel"}, "road": {"type": "flat"},
        "events": [{"time_s": 0.0, "mode": "road"}]}


def test_import_cosim_is_cheap() -> None:
    code = ("import sys, cosim\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('pandas', 'pybullet', 'pydantic', 'fmpy', 'numpy')"
            " or m.startswith('cosim.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[2])
    assert out.stdout.strip() == "[]"


def test_simulate_returns_the_time_series_of_the_run() -> None:
    """A dict scenario with ready-made units: the DataFrame's hull bounce has the analytic frequency."""
    sc = cosim.scenario_from_dict(FLAT)
    res = cosim.simulate(FLAT, units=fake_units(sc, z0_m=0.01), set={"outputs.variables": ["chassis.hull.z"]})
    assert res.ok and res.status == "ok" and res.summary["status"] == "ok"
    df = res.timeseries
    assert df.index.name == "time" and list(df.columns) == ["chassis.hull.z"]
    t, z = df.index.to_numpy(), df["chassis.hull.z"].to_numpy()
    s = np.sign(z - z.mean())
    idx = np.where(np.diff(s) != 0)[0]
    tc = t[idx] - (z[idx] - z.mean()) * (t[idx + 1] - t[idx]) / (z[idx + 1] - z[idx])
    assert 2 * math.pi / (2 * np.mean(np.diff(tc))) == pytest.approx(math.sqrt(6 * K / MASS), rel=5e-3)


def test_overrides_and_files(tmp_path: Path) -> None:
    sc = cosim.load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "trapezoid.yaml")
    sc = sc.with_overrides({"master.end_time_s": 0.25})
    res = cosim.simulate(sc, units=fake_units(sc), out_dir=tmp_path / "o",
                         set={"master.algorithm": "gauss-seidel", "master.macro_step_s": 5e-4})
    assert res.timeseries.index[-1] == pytest.approx(0.25) and len(res.timeseries) == 501
    assert (tmp_path / "o" / "summary.json").exists() and (tmp_path / "o" / "timeseries.parquet").exists()


def test_bad_input_raises_before_running_and_a_failed_run_says_so() -> None:
    with pytest.raises(ScenarioError, match="end_time_s"):
        cosim.simulate({**FLAT, "master": {"end_time_s": -1}})
    sc = cosim.scenario_from_dict(FLAT)
    res = cosim.simulate(sc, units=fake_units(sc, fail_at_time_s=0.1005))
    assert not res.ok and len(res.timeseries) == 101
    with pytest.raises(RunFailed, match="fake chassis failure"):
        res.raise_for_status()


def test_check_resolves_without_running() -> None:
    sc = cosim.scenario_from_dict(FLAT)
    res = cosim.check(sc)  # the builtin FMU and the PyBullet chassis built, not stepped
    targets = {t for _, t, *_ in res.connections}
    assert "hydraulics.cylinder[6].velocity" in targets and "chassis.tension.force" in targets
    assert [(u, v) for _, u, v, _ in res.events][:1] == [("hydraulics", "valve_a.command")]
