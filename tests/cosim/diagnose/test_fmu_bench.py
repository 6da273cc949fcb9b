"""`cosim bench`: the paper's single-cylinder bench through the real FMU (fmpy).

Checked against what does not come from the FMU: Table 2's LuGre values and the paper's
pipe-loss formula (section 3.2.3) coded here in numpy, and the polytropic gas law
p0 (V0/V)^n. Mirror samples about a stroke end (same displacement, opposite velocity)
separate the parts: their mean is the static gas spring, their difference the friction
reversal (steady LuGre sliding: 2 (g(v) + sigma2 v)) plus the pipe's damping.
Round trips through `cosim diagnose`: the FMU's own bench data with sensor noise is
diagnosed `none`; with the FMU's gas_heat_transfer switched on it is diagnosed
`gas_heat_transfer` with the FMU's time constant inside the reported interval.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cosim.cli import main
from cosim.diagnose.dataset import load_dataset

TABLE2 = {"sigma2": 0.8, "fs": 400.0, "fc": 100.0, "vs": 0.02}  # paper Table 2
P0, V0, N_POLY, PATM, PT = 801325.0, 2.64e-4, 1.3, 101325.0, 101325.0
A1 = math.pi / 4 * 0.060**2
A2 = math.pi / 4 * (0.060**2 - 0.050**2)


def _pipe_dp(q, xi):
    """Paper 3.2.3: (xi + lambda l/d) rho Vc^2 / 2, lambda = 80/Re (laminar, Re < 2000)."""
    rho, mu, d, length = 870.0, 0.0087, 0.0075, 0.5
    vc = abs(q) / (math.pi / 4 * d * d)
    re = rho * vc * d / mu
    assert re < 1900  # the mirror samples here are laminar (the law's blend band is not)
    return (xi + 80.0 / re * length / d) * rho * vc * vc / 2


def _g(v):
    return TABLE2["fc"] + (TABLE2["fs"] - TABLE2["fc"]) * math.exp(-((v / TABLE2["vs"]) ** 2))


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "b"
    code = main(["bench", "--frequency", "0.5", "--amplitude", "0.015", "0.030", "0.045", "--duration", "6",
                 "--out", str(out), "--quiet"])
    assert code == 0
    return out


def test_bench_writes_the_bench_format_and_the_figures(bench):
    ds = load_dataset(bench)  # what `cosim diagnose` reads, unchanged
    assert [r.excitation.amplitude_m for r in ds.runs] == [0.015, 0.030, 0.045]
    assert all(r.excitation.frequency_hz == 0.5 and r.n == 6001 for r in ds.runs)
    assert ds.experiment.friction.static_force_n == TABLE2["fs"]
    for png in ("fig8_friction.png", "fig9_force.png"):
        assert (bench / png).stat().st_size > 20_000
    summary = json.loads((bench / "bench.json").read_text())
    assert [r["amplitude_m"] for r in summary["runs"]] == [0.015, 0.030, 0.045]


def test_gas_pressure_is_the_polytropic_law(bench):
    for r in load_dataset(bench).runs:
        expected = P0 * (V0 / (V0 - A1 * r.x)) ** N_POLY
        np.testing.assert_allclose(r.p_gas, expected, rtol=1e-6)


def test_stroke_end_jumps_are_the_friction_reversal(bench):
    """At mirror samples t_r -+ d around each stroke end the gas spring cancels: the jump
    F(t_r - d) - F(t_r + d) that bench.json reports is 2 (g(v) + sigma2 v) (Table 2's
    steady LuGre sliding) plus the pipe's damping in both directions (paper formula)."""
    summary = json.loads((bench / "bench.json").read_text())
    d = summary["jump_offset_s"]
    ds = load_dataset(bench)
    checked = 0
    for run, entry in zip(ds.runs, summary["runs"]):
        m = int(round(d / ds.h))
        for j in entry["stroke_end_jumps"]:
            c = int(round(j["time_s"] / ds.h))
            assert run.x[c - m] == pytest.approx(run.x[c + m], abs=1e-12)  # mirror images
            v = abs(run.v[c - m])
            q = A2 * v  # oil drawn in on compression, pushed out on extension
            sign = 1.0 if j["end"] == "top" else -1.0
            expected = sign * (2 * (_g(v) + TABLE2["sigma2"] * v) + (_pipe_dp(q, 0.5) + _pipe_dp(q, 1.0)) * A2)
            assert j["jump_n"] == pytest.approx(expected, rel=0.01)
            assert abs(j["jump_n"]) > 200.0  # the friction is the physics here
            checked += 1
    assert checked >= 12  # two periods x two ends x three amplitudes


def test_slow_loop_midline_is_the_static_gas_spring(tmp_path):
    """At 0.05 Hz, once the friction has reversed (d > 0.8 s: the bristles need ~0.2 mm of
    travel), it follows its steady curve within the bristle lag g dg/dt / (sigma0 |v|) <
    0.6 N, so the mean of mirror samples about the stroke end, F(t_r - d) and F(t_r + d)
    (same x, opposite v), is the static gas spring (p0 (V0/V)^n - p_atm) A1 - (p_t - p_atm)
    A2 plus the pipe's asymmetric part, over the whole half stroke."""
    out = tmp_path / "slow"
    assert main(["bench", "--frequency", "0.05", "--amplitude", "0.045", "--duration", "30", "--out", str(out),
                 "--quiet"]) == 0
    run = load_dataset(out).runs[0]
    c = int(round(25.0 / (run.t[1] - run.t[0])))  # the top end: ramp 20 s + a quarter period
    assert abs(run.v[c]) < 1e-3
    worst = 0.0
    for m in range(800, 4600, 200):
        x = run.x[c - m]
        assert x == pytest.approx(run.x[c + m], abs=1e-12)
        q = A2 * abs(run.v[c - m])
        mean = 0.5 * (run.force[c - m] + run.force[c + m])
        gas = (P0 * (V0 / (V0 - A1 * x)) ** N_POLY - PATM) * A1 - (PT - PATM) * A2
        worst = max(worst, abs(mean - gas - 0.5 * (_pipe_dp(q, 0.5) - _pipe_dp(q, 1.0)) * A2))
    assert worst < 0.6  # N, against a gas force changing by ~1800 N over the half stroke
    assert run.force[c - 800] - run.force[c - 4400] > 1500.0


def test_sliding_friction_from_the_signals_is_table2_lugre(bench):
    """The paper's reconstruction F - (p_gas - p_atm) A1 + (p_oil - p_atm) A2 in steady
    sliding equals the Stribeck curve of Table 2: sign(v) g(v) + sigma2 v."""
    for r in load_dataset(bench).runs:
        ff = r.force - (r.p_gas - PATM) * A1 + (r.p_oil - PATM) * A2
        sliding = (r.t > 2.0) & (np.abs(r.v) > 0.04)  # 2 vs: the bristles follow g(v) within 1 N
        expected = np.sign(r.v) * np.array([_g(abs(v)) for v in r.v]) + TABLE2["sigma2"] * r.v
        assert sliding.sum() > 1000
        assert np.max(np.abs(ff - expected)[sliding]) < 1.0


@pytest.mark.parametrize("argv,needle", [
    (["--set", "gas_heat_transfr=true"], "gas_heat_transfer"),
    (["--set", "lugre_static_force=abc"], "lugre_static_force"),
    (["--sensor-noise", "nan"], "--sensor-noise"),
])
def test_bench_bad_input_exit_2(tmp_path, capsys, argv, needle):
    code = main(["bench", "--amplitude", "0.01", "--duration", "0.2", "--out", str(tmp_path / "o"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and needle in err and "Traceback" not in err


def test_bench_refuses_a_non_empty_folder(tmp_path, capsys):
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "mine.txt").write_text("keep")
    code = main(["bench", "--amplitude", "0.01", "--duration", "0.2", "--out", str(tmp_path / "o")])
    assert code == 2 and "--force" in capsys.readouterr().err
    assert (tmp_path / "o" / "mine.txt").read_text() == "keep"


# three runs of the bench's range (0.5-4 Hz), 6 s each: enough to separate the effects
ROUND_TRIP_RUNS = ((0.5, 0.030), (2.0, 0.015), (4.0, 0.006))


@pytest.fixture(scope="module")
def fmu():
    from cosim.run import builtin_fmu_path

    return builtin_fmu_path()


def _round_trip(fmu, folder, overrides):
    """FMU bench data with the bench's sensor noise, diagnosed by the real command.

    The FMU runs with 4 internal steps per 1 ms sample (max_internal_step 0.25 ms): at its
    default 1 ms its split gas-temperature update makes the effective time constant 0.1 %
    shorter, more than the diagnosis' interval is wide (measured: 0.4192 against 0.42).
    """
    from cosim.diagnose.fmu_bench import fmu_parameters, run_bench, write_bench_dataset

    over = {"max_internal_step": 2.5e-4, **overrides}
    runs = run_bench(fmu, ROUND_TRIP_RUNS, duration_s=6.0, parameters=over)
    write_bench_dataset(folder, runs, parameters=fmu_parameters(fmu, over), noise_scale=1.0, seed=11)
    out = folder.parent / f"{folder.name}.json"
    assert main(["diagnose", str(folder), "--json", str(out), "--quiet"]) == 0
    return json.loads(out.read_text())


def test_round_trip_fmu_bench_data_is_diagnosed_none(fmu, tmp_path):
    """The FMU is the paper's model: its own bench data, with sensor noise, needs no extension."""
    d = _round_trip(fmu, tmp_path / "none", {})
    assert d["cause"] == "none", [(c["name"], c["gain"], c["criterion"], c["heldout_z"]) for c in d["candidates"]]
    assert d["baseline"]["heldout_error"] < 1.1  # at the sensor noise (1.0)
    p = d["baseline"]["parameters"]
    for name, true in (("gas_precharge_pressure_pa", 801325.0), ("polytropic_index", 1.3)):
        lo, hi = p[name]["interval95"]
        assert lo <= true <= hi, (name, p[name])


def test_round_trip_fmu_gas_heat_transfer_is_found_with_its_time_constant(fmu, tmp_path):
    """gas_heat_transfer switched on in the FMU (its default tau = 0.42 s): the diagnosis
    names it and the FMU's time constant lies inside the reported 95 % interval."""
    from cosim.diagnose.fmu_bench import fmu_parameters

    tau = fmu_parameters(fmu)["gas_thermal_time_constant"]
    d = _round_trip(fmu, tmp_path / "heat", {"gas_heat_transfer": True})
    assert d["cause"] == "gas_heat_transfer"
    p = d["extended"]["parameters"]["gas_thermal_time_constant_s"]
    assert p["identifiable"]
    assert p["interval95"][0] <= tau <= p["interval95"][1], (p, tau)
    assert p["interval95"][1] / p["interval95"][0] < 1.05  # and the interval says something


def test_bench_options_noise_set_and_sample_rate(tmp_path):
    """--sensor-noise adds the bench's noise (force: 4 N) to the clean FMU outputs; --set
    reaches the FMU (a lower static friction lowers the stroke-end jump by twice the
    difference of g(v)); --sample-rate sets the FMU step and the CSV's sampling."""
    args = ["bench", "--amplitude", "0.03", "--duration", "3", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "clean")]) == 0
    assert main([*args, "--out", str(tmp_path / "noisy"), "--sensor-noise", "1", "--seed", "5"]) == 0
    assert main([*args, "--out", str(tmp_path / "fs300"), "--set", "lugre_static_force=300"]) == 0
    assert main([*args, "--out", str(tmp_path / "r500"), "--sample-rate", "500"]) == 0
    clean, noisy = (load_dataset(tmp_path / k).runs[0] for k in ("clean", "noisy"))
    assert np.std(noisy.force - clean.force) == pytest.approx(4.0, rel=0.1)
    assert np.std(noisy.p_gas - clean.p_gas) == pytest.approx(1500.0, rel=0.1)
    assert "noise added" in (tmp_path / "noisy" / "experiment.yaml").read_text()
    low = load_dataset(tmp_path / "fs300")
    assert low.experiment.friction.static_force_n == 300.0
    j0 = json.loads((tmp_path / "clean" / "bench.json").read_text())["runs"][0]["stroke_end_jumps"][0]
    j1 = json.loads((tmp_path / "fs300" / "bench.json").read_text())["runs"][0]["stroke_end_jumps"][0]
    drop = 2 * 100.0 * math.exp(-((j0["speed_m_s"] / TABLE2["vs"]) ** 2))  # 2 (Fs - Fs') exp(-(v/vs)^2)
    assert j0["jump_n"] - j1["jump_n"] == pytest.approx(drop, rel=0.02)
    r500 = load_dataset(tmp_path / "r500")
    assert r500.experiment.sample_rate_hz == 500.0 and r500.runs[0].n == 1501
