"""End to end: `cosim run` / `cosim steps` on the shipped scenarios with the real FMU and chassis.

Checks against: the weight (everything resting on the ground: hull, six wheel assemblies
and the track's top run with idler and sprocket hung on the hull) and the track's
pretension (its runs can only pull the end wheels up into the hull, by at most T each);
the crossing's geometry (a wheel on the barrier's top stands its height above a wheel on
the ground, less its extra tyre-band sag; the hull follows it less the cylinder's extra
compression, which the stroke to the top stop bounds); the forward speed the scenario
asks for (1 km/h); (slow) a second, numpy, computation of EF from the written series and
the hull's height once every wheel is past the barrier.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from chassis.params import ChassisParameters
from chassis.road import Road
from cosim.cli import main
from cosim.scenario import load_scenario
from fmus.params import CircuitParameters

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory):
    mp = pytest.MonkeyPatch()
    mp.setenv("COSIM_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    yield
    mp.undo()


def _cols(df: pd.DataFrame, pattern: str) -> np.ndarray:
    return df[[pattern.format(i) for i in range(1, 7)]].to_numpy()


def test_trapezoid_static_loads_and_first_wheel_on_the_barrier(cache: None, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture) -> None:
    """The shipped trapezoid scenario through `cosim run` up to the front wheel standing on
    the barrier's top (5.2 s): static loads against the weight and the pretension, the rise
    there against the barrier's height and the stroke, the speed, the files."""
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / "trapezoid.yaml"), "--out", str(out), "--no-progress",
                 "--set", "master.end_time_s=5.2"])
    err = capsys.readouterr().err
    assert code == 0, err
    d = json.loads((out / "summary.json").read_text())
    assert d["status"] == "ok" and d["track"] == "band" and d["simulated_time_s"] == pytest.approx(5.2)
    sc = load_scenario(SCENARIOS / "trapezoid.yaml")
    cp = ChassisParameters(**sc.units.chassis.parameters.model_dump(exclude={"speed_m_per_s"}))
    hp = CircuitParameters(**sc.units.hydraulics.parameters)
    g = cp.gravity_m_per_s2
    df = pd.read_parquet(out / "timeseries.parquet")
    h = d["master"]["macro_step_s"]  # the adaptive master's base tick: every row on its grid
    assert len(df) == d["steps"] + 1 and df["time"].iloc[-1] == pytest.approx(5.2, abs=1e-12)
    k = df["time"] / h
    assert (k - k.round()).abs().max() < 1e-6

    # at rest before the track meets the barrier (its front run does at ~2.2 s)
    rest = df[(df["time"] > 0.5) & (df["time"] < 1.8)]
    ground = _cols(rest, "chassis.wheel[{}].contact_force").mean(axis=0)
    cyl = _cols(rest, "hydraulics.cylinder[{}].force").mean(axis=0)
    wheel_w = cp.wheel_assembly_mass_kg * g
    top_run = (cp.shoe_mass_kg / cp.sprocket_pitch_m * abs(cp.idler_x_m - cp.sprocket_x_m)
               + cp.idler_mass_kg + cp.sprocket_mass_kg) * g  # hangs on the hull at idler and sprocket
    assert ground.sum() == pytest.approx(cp.hull_mass_kg * g + 6 * wheel_w + top_run, rel=1e-3)
    # the inner wheels' band is straight: each carries its cylinder's force and its own weight
    assert ground[1:5] == pytest.approx(cyl[1:5] + wheel_w, rel=5e-3)
    # the cylinders carry the hull and the top run, plus the runs' pull on the end wheels
    tension = cp.band_tension_per_tension_force * rest["hydraulics.tension.force"].mean()
    pull = cyl.sum() - cp.hull_mass_kg * g - top_run
    assert 0.0 < pull <= 2 * tension, (pull, tension)
    end_pull = cyl[[0, 5]] + wheel_w - ground[[0, 5]]  # each end wheel: one run pulls it up
    assert np.all(end_pull > 0) and np.all(end_pull <= tension), (end_pull, tension)
    assert end_pull.sum() == pytest.approx(pull, rel=5e-3)

    # the front wheel on the barrier's top: find the row where its centre is over the top's middle
    road = Road(kind="trapezoid", obstacle_start_m=sc.road.start_x_m, height_m=sc.road.height_m)
    px, pz = road.profile()
    top_mid = 0.5 * (px[pz == pz.max()].min() + px[pz == pz.max()].max())
    th, q1 = df["chassis.hull.pitch"], df["chassis.cylinder[1].displacement"]
    wz_rel = cp.wheel_centre_z_m + q1  # wheel centre below the hull's centre of mass (hull frame)
    wheel_x = df["chassis.hull.x"] + cp.wheel_x_m[0] * np.cos(th) - wz_rel * np.sin(th)
    k = int((wheel_x - top_mid).abs().idxmin())
    assert abs(wheel_x[k] - top_mid) < 0.02 and df["chassis.wheel[1].contact_force"][k] > 0
    wheel_z = df["chassis.hull.z"] + cp.wheel_x_m[0] * np.sin(th) + wz_rel * np.cos(th)
    k0 = rest.index[0]
    sag_change = (df["chassis.wheel[1].contact_force"][k] - ground[0]) / cp.band_contact_stiffness_n_per_m
    # wheel centres stand wheel radius + band above the surface under them, on the ground or on top
    assert wheel_z[k] - wheel_z[k0] == pytest.approx(sc.road.height_m - sag_change, abs=2e-3)
    # the hull above that wheel rises by the barrier less the cylinder's extra compression,
    # which the stroke bounds: at most to the top stop (gas column top_stop_gas_length left)
    rise = df["chassis.hull.z"][k] + cp.wheel_x_m[0] * np.sin(th[k])
    squeeze = q1[k] - q1[k0]
    x_top = hp.gas_chamber_length - hp.top_stop_gas_length
    assert 0.0 < squeeze <= x_top - q1[k0]
    assert rise == pytest.approx(sc.road.height_m - sag_change - squeeze * math.cos(th[k]), abs=3e-3)

    dx = df["chassis.hull.x"].iloc[-1] - df["chassis.hull.x"][k0]
    assert dx == pytest.approx(sc.speed_kmh / 3.6 * (5.2 - df["time"][k0]), rel=0.02)
    for png in ("bounce_acceleration.png", "pitch.png", "strokes.png", "oil_flows.png", "forces.png"):
        assert (out / png).stat().st_size > 1000


def _ef(df: pd.DataFrame, t0: float) -> float:
    """The paper's EF (section 5.1) from the series on the metric's 5 ms grid (tests/cosim/grid_ef.py)."""
    from grid_ef import grid_crest_factors

    return grid_crest_factors(df, (t0, None))["EF"]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "final_rise_m"), [("trapezoid.yaml", 0.0), ("step.yaml", 0.2)])
def test_full_barrier_crossing(name: str, final_rise_m: float, cache: None, tmp_path: Path,
                               capsys: pytest.CaptureFixture) -> None:
    """The whole 20 s crossing: status ok, EF equal to a numpy computation from the written
    series (the 5 ms grid metric written again in tests/cosim/grid_ef.py), and once every
    wheel is past the barrier (trapezoid: back on the ground; step:
    all on the 200 mm plateau) the hull at rest that far above its start."""
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / name), "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    d = json.loads((out / "summary.json").read_text())
    assert d["status"] == "ok", d["message"]
    df = pd.read_parquet(out / "timeseries.parquet")
    assert d["EF"] == pytest.approx(_ef(df, d["ride_window_s"][0]), rel=1e-9)
    end = df[df["time"] > df["time"].iloc[-1] - 0.5]
    assert end["chassis.hull.z"].mean() == pytest.approx(final_rise_m, abs=5e-3)
    assert abs(end["chassis.hull.pitch"]).max() < 5e-3


@pytest.mark.slow
def test_step_study_on_a_short_trapezoid(cache: None, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "steps"
    code = main(["steps", str(SCENARIOS / "trapezoid.yaml"), "--macro-steps", "1e-3,2e-3",
                 "--algorithms", "jacobi,gauss-seidel", "--end-time", "3.0", "--out", str(out), "--no-progress"])
    assert code == 0, capsys.readouterr().err
    df = pd.read_csv(out / "steps.csv")
    assert len(df) == 4 and set(df["status"]) <= {"ok", "diverged"}, df[["algorithm", "status"]]  # never failed
    gs = df[df["algorithm"] == "gauss-seidel"].set_index("macro_step_s")
    assert set(gs["status"]) == {"ok"}  # stable at 1 and 2 ms (README's step study)
    assert 0 < gs.loc[1e-3, "error"] < gs.loc[2e-3, "error"]  # the error falls with the step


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
