"""Sensitivity indices through the real command path (cosim sensitivity on a dask
cluster, cases stored and read back) against functions whose indices are known in closed
form: Morris on a linear function (mu* = |coefficient| x range, sigma = 0) and Sobol' on
the Ishigami function (analytic S1 and ST)."""
from __future__ import annotations

import csv
import math

import pytest

from sens_runners import LINEAR
from study_files import run_cli, write_study

RANGES = {"x1": [0.0, 2.0], "x2": [1.0, 2.5], "x3": [-1.0, 1.0], "x4": [5.0, 9.0]}


def _indices(path):
    with path.open() as fh:
        return {(r["output"], r["parameter"]): r for r in csv.DictReader(fh)}


def test_morris_mu_star_of_a_linear_function_is_coefficient_times_range(tmp_path, dask_client, monkeypatch):
    """Elementary effects of y = 10 + sum c_i x_i are c_i (b_i - a_i) per full range,
    whatever the trajectory: mu* = |c_i| (b_i - a_i), mu = c_i (b_i - a_i), sigma = 0."""
    study = write_study(tmp_path, {
        "parameters": {n: {"range": r, "paths": {f"params.{n}": {}}} for n, r in RANGES.items()},
        "outputs": {"ride": {"variants": {"band": {}}}},
        "stages": [{"type": "morris", "name": "screening", "trajectories": 5, "levels": 4, "seed": 3,
                    "outputs": ["trapezoid.band.EF"]}]})
    out = tmp_path / "out"
    code = run_cli(monkeypatch, ["sensitivity", str(study), "--out", str(out), "--scheduler",
                                 dask_client.scheduler.address, "--runner", "sens_runners:linear_runner",
                                 "--no-progress"])
    assert code == 0
    idx = _indices(out / "screening" / "indices.csv")
    for n, (lo, hi) in RANGES.items():
        row = idx[("trapezoid.band.EF", n)]
        assert float(row["mu_star"]) == pytest.approx(abs(LINEAR[n]) * (hi - lo), rel=1e-9, abs=1e-12)
        assert float(row["mu"]) == pytest.approx(LINEAR[n] * (hi - lo), rel=1e-9, abs=1e-12)
        assert float(row["sigma"]) == pytest.approx(0.0, abs=1e-9)
    # ranked by mu*: x1 (6), x2 (3), x4 (2), x3 (0)
    order = sorted((int(r["rank"]), p) for (o, p), r in idx.items())
    assert [p for _, p in order] == ["x1", "x2", "x4", "x3"]
    assert (out / "screening" / "plots" / "trapezoid.band.EF.png").stat().st_size > 0
    assert "| trapezoid.band.EF | x1 (6) | x2 (3) | x4 (2) |" in (out / "screening" / "report.md").read_text()


ISHIGAMI_S1 = {"x1": 0.3139, "x2": 0.4424, "x3": 0.0}
ISHIGAMI_ST = {"x1": 0.5576, "x2": 0.4424, "x3": 0.2437}


def _ishigami(tmp_path, client, monkeypatch, samples: int) -> dict:
    pi = math.pi
    study = write_study(tmp_path, {
        "parameters": {n: {"range": [-pi, pi], "paths": {f"params.{n}": {}}} for n in ("x1", "x2", "x3")},
        "outputs": {"ride": {}},
        "stages": [{"type": "sobol", "name": "variance", "samples": samples, "seed": 1,
                    "parameters": ["x1", "x2", "x3"], "outputs": ["*.EF"]}]})
    out = tmp_path / "out"
    code = run_cli(monkeypatch, ["sensitivity", str(study), "--out", str(out), "--scheduler",
                                 client.scheduler.address, "--runner", "sens_runners:ishigami_runner",
                                 "--no-progress"])
    assert code == 0
    assert (out / "variance" / "plots" / "trapezoid.base.EF.png").stat().st_size > 0
    idx = _indices(out / "variance" / "indices.csv")
    return {n: {k: float(v) for k, v in idx[("trapezoid.base.EF", n)].items() if k.startswith("S")}
            for n in ISHIGAMI_S1}


def test_sobol_indices_of_the_ishigami_function_match_the_analytic_values(tmp_path, dask_client, monkeypatch):
    """Ishigami (a = 7, b = 0.1) on [-pi, pi]^3: S1 = 0.314, 0.442, 0; ST = 0.558, 0.442,
    0.244 (Saltelli et al., Global Sensitivity Analysis: The Primer, 2008). With N = 128
    (640 runs) each estimate lies within 1.5x its bootstrap 95 % half-width (+0.02) of the
    analytic value, and those half-widths are small enough (< 0.25) to tell the
    parameters apart (outputs shuffled between points give ST of about 1 each)."""
    got = _ishigami(tmp_path, dask_client, monkeypatch, 128)
    for n in ISHIGAMI_S1:
        g = got[n]
        assert g["S1_conf"] < 0.25 and g["ST_conf"] < 0.25
        assert abs(g["S1"] - ISHIGAMI_S1[n]) <= 1.5 * g["S1_conf"] + 0.02
        assert abs(g["ST"] - ISHIGAMI_ST[n]) <= 1.5 * g["ST_conf"] + 0.02


@pytest.mark.slow
def test_sobol_indices_of_the_ishigami_function_to_three_hundredths(tmp_path, dask_client, monkeypatch):
    """As above with N = 1024 (5120 runs): every index within 0.03 of the analytic value."""
    got = _ishigami(tmp_path, dask_client, monkeypatch, 1024)
    for n in ISHIGAMI_S1:
        assert got[n]["S1"] == pytest.approx(ISHIGAMI_S1[n], abs=0.03)
        assert got[n]["ST"] == pytest.approx(ISHIGAMI_ST[n], abs=0.03)
