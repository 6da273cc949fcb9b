"""run_scenario with stand-in units (test_run_fakes.py): wiring, outputs, metrics, failures.

Checks against: the analytic bounce frequency of the fake hull on six linear springs
(omega = sqrt(6 k / M)), which only comes out if the default connections carry the
right variables with the right signs; crest factors recomputed with numpy from the
written time series (an independent computation of the paper's EF, section 5.1); the
valve table of domain-notes section 3; the event timing rule (first communication point
>= the event time); the fake's scripted failure time.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cosim.plots import RUN_PLOTS
from cosim.run import SUMMARY_FILE, TIMESERIES_FILE, choose_out_dir, run_scenario
from cosim.scenario import scenario_from_dict
from test_run_fakes import INERTIA, K, MASS, WHEEL_X, fake_units

OUTPUTS = ["chassis.hull.*", "chassis.cylinder[1..6].displacement", "hydraulics.cylinder[1..6].force",
           "hydraulics.cylinder[1..6].oil_flow", "hydraulics.cylinder[1..6].end_stop"]


def scenario(**over) -> object:
    data = {"master": {"end_time_s": 2.0, "macro_step_s": 1e-3, "algorithm": "gauss-seidel"},
            "road": {"type": "flat"}, "outputs": {"variables": OUTPUTS},
            "events": [{"time_s": 0.0, "mode": "road"}]}  # every input has a source: the valves from the mode
    for k, v in over.items():
        data[k] = v
    return scenario_from_dict(data)


def zero_crossing_period(t: np.ndarray, y: np.ndarray) -> float:
    s = np.sign(y - y.mean())
    idx = np.where(np.diff(s) != 0)[0]
    # linear interpolation of each crossing
    tc = t[idx] - (y[idx] - y.mean()) * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return 2 * float(np.mean(np.diff(tc)))


def test_bounce_and_pitch_frequencies_match_the_analytic_ones(tmp_path: Path) -> None:
    """Undamped hull on six springs: bounce sqrt(6k/M), pitch sqrt(k sum a^2 / J) (rad/s)."""
    sc = scenario()
    s = run_scenario(sc, tmp_path / "bounce", units=fake_units(sc, z0_m=0.01), plots=False)
    assert s.status == "ok", s.message
    df = pd.read_parquet(tmp_path / "bounce" / TIMESERIES_FILE)
    w = 2 * math.pi / zero_crossing_period(df["time"].to_numpy(), df["chassis.hull.z"].to_numpy())
    assert w == pytest.approx(math.sqrt(6 * K / MASS), rel=5e-3)
    s = run_scenario(sc, tmp_path / "pitch", units=fake_units(sc, pitch0_rad=0.005), plots=False)
    df = pd.read_parquet(tmp_path / "pitch" / TIMESERIES_FILE)
    w = 2 * math.pi / zero_crossing_period(df["time"].to_numpy(), df["chassis.hull.pitch"].to_numpy())
    assert w == pytest.approx(math.sqrt(K * sum(a * a for a in WHEEL_X) / INERTIA), rel=5e-3)


def test_summary_and_files(tmp_path: Path) -> None:
    """summary.json has the brief's keys; EF equals the crest factors recomputed from the series
    on the 5 ms grid (velocity differences, displacements at the grid points)."""
    sc = scenario(road={"type": "trapezoid", "start_x_m": 0.0}, master={"end_time_s": 3.0, "macro_step_s": 1e-3})
    out = tmp_path / "run"
    s = run_scenario(sc, out, units=fake_units(sc, c=3000.0))
    assert s.ok
    d = json.loads((out / SUMMARY_FILE).read_text())
    for key in ("EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "breakdowns", "simulated_time_s",
                "wall_time_s", "real_time_factor", "track", "master", "status"):
        assert key in d, key
    assert d["track"] == "band" and d["master"]["algorithm"]["type"] == "jacobi"
    assert d["simulated_time_s"] == pytest.approx(3.0)
    assert d["real_time_factor"] == pytest.approx(d["simulated_time_s"] / d["wall_time_s"])
    df = pd.read_parquet(out / TIMESERIES_FILE)
    assert len(df) == 3001 and df["time"].iloc[-1] == pytest.approx(3.0)

    def cf(x: np.ndarray) -> float:
        return float(np.max(np.abs(x)) / np.sqrt(np.mean(x * x)))

    # the metric's samples (cosim.observers.ride): every 5th row of the 1 ms run is a point of the
    # 5 ms grid; accelerations the velocity differences over 5 ms, displacements from the first point
    g = df.iloc[::5]
    assert g["time"].iloc[1] == pytest.approx(5e-3) and d["ride_sample_s"] == 5e-3
    ba = np.diff(g["chassis.hull.vz"].to_numpy()) / 5e-3
    aa = np.diff(g["chassis.hull.pitch_rate"].to_numpy()) / 5e-3
    bd = (g["chassis.hull.z"] - g["chassis.hull.z"].iloc[0]).to_numpy()[1:]
    pa = (g["chassis.hull.pitch"] - g["chassis.hull.pitch"].iloc[0]).to_numpy()[1:]
    ef = cf(ba) ** 2 + cf(bd) ** 2 + cf(aa) ** 2 + cf(pa) ** 2
    assert d["EF"] == pytest.approx(ef, rel=1e-9)
    assert d["CF_BA"] == pytest.approx(cf(ba), rel=1e-9)
    assert d["peak_bounce_acc"] == pytest.approx(np.max(np.abs(ba)), rel=1e-12)
    assert sorted(d["files"]["plots"]) == sorted(RUN_PLOTS)
    for p in RUN_PLOTS:
        assert (out / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_decimation_keeps_every_nth_row_and_the_last(tmp_path: Path) -> None:
    sc = scenario(master={"end_time_s": 1.0, "macro_step_s": 1e-3}, outputs={"variables": OUTPUTS, "decimation": 7})
    run_scenario(sc, tmp_path, units=fake_units(sc), plots=False)
    t = pd.read_parquet(tmp_path / TIMESERIES_FILE)["time"].to_numpy()
    assert np.allclose(t[:-1], np.arange(0, 1000, 7) * 1e-3) and t[-1] == pytest.approx(1.0)


def test_mode_events_reach_the_fmu_inputs_at_the_right_step(tmp_path: Path) -> None:
    """Domain notes 3: road = B open; lift = A, C open with the pump; hold = all closed."""
    sc = scenario(master={"end_time_s": 1.0, "macro_step_s": 1e-2},
                  events=[{"time_s": 0.0, "mode": "road"}, {"time_s": 0.305, "mode": "lift"},
                          {"time_s": 0.6, "mode": "hold"}, {"time_s": 0.8, "set": {"hydraulics.valve_d.command": True}}])
    units = fake_units(sc)
    run_scenario(sc, None, units=units)
    log = units["hydraulics"].command_log
    times = [round(t, 9) for t, _ in log]
    assert times == [0.0, 0.31, 0.6, 0.8]  # first communication point >= each event time
    open_at = [{k.split(".")[0] for k, v in c.items() if v} for _, c in log]
    assert open_at == [{"valve_b"}, {"valve_a", "valve_c", "pump"}, set(), {"valve_d"}]


def test_breakdowns_are_reported(tmp_path: Path) -> None:
    """A 0.176 m trapezoid under the fake (wheels follow the road) pushes each cylinder past the 0.08 m top stop."""
    sc = scenario(road={"type": "trapezoid", "start_x_m": 1.5}, master={"end_time_s": 4.0, "macro_step_s": 2e-3})
    s = run_scenario(sc, None, units=fake_units(sc, c=3000.0))
    cyl = sorted({b["cylinder"] for b in s.breakdowns})
    assert cyl == [1, 2] and all(b["stop"] == "top" for b in s.breakdowns)
    # the front wheel reaches the obstacle first (x_i = hull.x + a_i)
    first = min(s.breakdowns, key=lambda b: b["start_s"])
    assert first["cylinder"] == 1


def test_unit_failure_keeps_partial_results(tmp_path: Path) -> None:
    sc = scenario(master={"end_time_s": 2.0, "macro_step_s": 1e-3})
    s = run_scenario(sc, tmp_path, units=fake_units(sc, fail_at_time_s=0.3005), plots=False)
    assert s.status == "failed" and "fake chassis failure" in s.message
    assert s.simulated_time_s == pytest.approx(0.3)
    df = pd.read_parquet(tmp_path / TIMESERIES_FILE)
    assert len(df) == 301 and df["time"].iloc[-1] == pytest.approx(0.3)
    assert json.loads((tmp_path / SUMMARY_FILE).read_text())["status"] == "failed"


def test_divergence_is_detected_not_a_crash(tmp_path: Path) -> None:
    """Explicit coupling of stiff springs (k = 1e8 N/m, h = 10 ms, h*omega >> 2) must blow up: caught and named."""
    sc = scenario(master={"end_time_s": 2.0, "macro_step_s": 1e-2, "algorithm": "jacobi"})
    s = run_scenario(sc, tmp_path, units=fake_units(sc, k=1e8, z0_m=1e-3), plots=False)
    assert s.status == "diverged"
    assert "diverged" in s.message and s.simulated_time_s < 2.0


def test_choose_out_dir_never_overwrites(tmp_path: Path) -> None:
    assert choose_out_dir(tmp_path / "new", default=tmp_path / "x") == (tmp_path / "new", None)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "mine.txt").write_text("keep")
    d, note = choose_out_dir(tmp_path / "full", default=tmp_path / "x")
    assert d.parent == tmp_path / "full" and not d.exists() and str(d) in note
    d.mkdir()
    d2, _ = choose_out_dir(tmp_path / "full", default=tmp_path / "x")
    assert d2 != d


def test_breakdown_chatter_is_merged_into_episodes() -> None:
    """Contacts 10 ms apart are one episode; a contact 1 s later, or at the other stop, is another."""
    from cosim.run import breakdown_episodes

    def ev(cyl, stop, t0, t1):
        return {"cylinder": cyl, "stop": stop, "value": 1 if stop == "top" else -1, "start_s": t0, "end_s": t1,
                "duration_s": t1 - t0}

    events = [ev(2, "bottom", 4.0 + 0.01 * k, 4.002 + 0.01 * k) for k in range(20)]
    events += [ev(2, "bottom", 6.0, 6.1), ev(2, "top", 4.05, 4.06), ev(4, "top", 5.0, 5.0 + 0.3)]
    eps = breakdown_episodes(events)
    assert [(e["cylinder"], e["stop"], e["contacts"]) for e in eps] == [
        (2, "bottom", 20), (2, "top", 1), (4, "top", 1), (2, "bottom", 1)]
    assert eps[0]["start_s"] == 4.0 and eps[0]["end_s"] == pytest.approx(4.192)
    assert eps[0]["time_at_stop_s"] == pytest.approx(20 * 0.002)
