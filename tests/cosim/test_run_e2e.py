"""End to end: `cosim run` / `cosim steps` on the shipped scenarios with the real FMU and chassis.

Checks against: the forward speed the scenario asks for (1 km/h = 1/3.6 m/s, the
hull's x must advance at it), the written files pandas and json read back, and (slow)
the geometry of the crossing: with a wheel on the 176 mm barrier the hull must rise by
a sizeable fraction of it and come back down after.
"""
from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from cosim.cli import main

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory):
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()


def test_trapezoid_short_run(cache: None, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / "trapezoid.yaml"), "--out", str(out), "--no-progress",
                 "--set", "master.end_time_s=1.0", "--set", "outputs.ride_window_s=[0.2, null]"])
    err = capsys.readouterr().err
    assert code == 0, err
    d = json.loads((out / "summary.json").read_text())
    assert d["status"] == "ok" and d["track"] == "band"
    assert d["simulated_time_s"] == pytest.approx(1.0) and d["real_time_factor"] > 0
    h = d["master"]["macro_step_s"]  # the adaptive master's base tick: every row on its grid
    df = pd.read_parquet(out / "timeseries.parquet")
    assert len(df) == d["steps"] + 1 and df["time"].iloc[-1] == 1.0
    k = df["time"] / h
    assert (k - k.round()).abs().max() < 1e-6
    half = df[df["time"] >= 0.5 - 1e-9].iloc[0]
    dx = df["chassis.hull.x"].iloc[-1] - half["chassis.hull.x"]
    assert dx == pytest.approx(0.5 / 3.6, rel=0.02)
    for png in ("bounce_acceleration.png", "pitch.png", "strokes.png", "oil_flows.png", "forces.png"):
        assert (out / png).stat().st_size > 1000


@pytest.mark.slow
@pytest.mark.parametrize("name", ["trapezoid.yaml", "step.yaml"])
def test_full_barrier_crossing(name: str, cache: None, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / name), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    d = json.loads((out / "summary.json").read_text())
    assert d["EF"] is not None and d["EF"] > 4  # each CF >= 1 for a non-constant signal
    df = pd.read_parquet(out / "timeseries.parquet")
    z = df["chassis.hull.z"] - df.loc[df["time"] >= 1.0, "chassis.hull.z"].iloc[0]
    height = 0.176 if name == "trapezoid.yaml" else 0.2
    assert z.max() > 0.25 * height


@pytest.mark.slow
def test_step_study_on_a_short_trapezoid(cache: None, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "steps"
    code = main(["steps", str(SCENARIOS / "trapezoid.yaml"), "--macro-steps", "1e-3,2e-3",
                 "--algorithms", "jacobi,gauss-seidel", "--end-time", "3.0", "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    df = pd.read_csv(out / "steps.csv")
    assert len(df) == 4 and set(df["status"]) <= {"ok", "diverged", "failed"}
    assert df.loc[df["status"] == "ok", "error"].notna().all()


@pytest.mark.slow
def test_linear_implicit_at_ten_times_jacobis_step(cache: None) -> None:
    """The master's accuracy target on the trapezoid, through the bottom-stop impact of wheel 2
    (~4.18 s): against gauss-seidel/linear at 0.25 ms (an independent, converged reference),
    linear-implicit/linear at 2.5 ms is at least as accurate as jacobi/constant at 0.25 ms (the
    chassis' physics step, jacobi's finest), while gauss-seidel/linear at 2.5 ms is not."""
    from cosim.scenario import load_scenario
    from cosim.step_study import run_study

    sc = load_scenario(SCENARIOS / "trapezoid.yaml").with_overrides(
        {"master.end_time_s": 4.5, "units.hydraulics.step_s": 2.5e-4})
    res = run_study(sc, macro_steps=[2.5e-4, 2.5e-3], algorithms=["jacobi", "gauss-seidel"],
                    extrapolations=["constant", "linear"], reference=("gauss-seidel", "linear", 2.5e-4))
    li = run_study(sc, macro_steps=[2.5e-3], algorithms=["linear-implicit"], extrapolations=["linear"],
                   reference=("gauss-seidel", "linear", 2.5e-4))
    row = {(r["algorithm"], r["extrapolation"], r["macro_step_s"]): r for r in res.rows + li.rows}
    assert res.grid_step_s == li.grid_step_s == 2.5e-3
    jc = row[("jacobi", "constant", 2.5e-4)]["error"]
    ours = row[("linear-implicit", "linear", 2.5e-3)]
    assert ours["status"] == "ok" and ours["error"] <= jc, (ours["error"], jc)
    gs = row[("gauss-seidel", "linear", 2.5e-3)]
    assert gs["status"] != "ok" or gs["error"] > 5 * jc
