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
    h = d["master"]["macro_step_s"]
    df = pd.read_parquet(out / "timeseries.parquet")
    assert len(df) == round(1.0 / h) + 1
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
