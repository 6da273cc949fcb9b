"""The paper-configuration fit through the real command path recovers a planted
configuration: an analytic stand-in vehicle (sens_runners.paper_runner) meets the paper's
three numbers (EF 21.25 / 11.34 at d = 1.5 mm, 4 m/s2 at L = 40 mm) only at known values
of its three parameters; the fit, given the ranges and not the plant, must find them and
write them into the paper scenarios."""
from __future__ import annotations

import json

import pytest
import yaml

from sens_runners import PLANTED
from study_files import run_cli, write_study

FIT_SET = {"statements": ["d15_trapezoid", "d15_step", "peak_acc_40", "breakdown_40"],
           "reasons": {"d15_trapezoid": "the paper's number"}}


def test_fit_recovers_a_planted_configuration_and_scores_the_held_out_statements(tmp_path, dask_client,
                                                                                 monkeypatch):
    study = write_study(tmp_path, {
        "parameters": {n: {"range": [0.0, 1.0], "paths": {f"params.{n}": {}}} for n in PLANTED},
        "outputs": {},
        "stages": [{"type": "fit", "name": "paper", "fit_set": "fit-set.yaml", "initial": 12, "rounds": 4,
                    "batch": 2, "seed": 5, "write": "paper"}]},
        barriers=("trapezoid", "step"), sweeps={"diameter": [0.0015, 0.006, 0.012], "chamber": [0.04, 0.085, 0.11]},
        fit_set=FIT_SET)
    out = tmp_path / "out"
    code = run_cli(monkeypatch, ["sensitivity", str(study), "--out", str(out), "--scheduler",
                                 dask_client.scheduler.address, "--runner", "sens_runners:paper_runner",
                                 "--no-progress"])
    assert code == 0
    res = json.loads((out / "paper" / "fit.json").read_text())
    best = res["best"]["point"]
    for n, v in PLANTED.items():
        assert best[n] == pytest.approx(v, abs=0.03), (n, best)
    assert res["best"]["objective"] < 1e-3
    # each fit statement reached by some point (the plant is admissible), the best exactly
    reach = res["reach"]
    assert set(reach) == set(FIT_SET["statements"]) and all(r["agreeing_points"] >= 1 for r in reach.values())
    assert reach["d15_trapezoid"]["smallest_abs_error"] < 0.01
    assert "points agreeing" in (out / "paper" / "fit.md").read_text()
    # the initial design alone (12 Latin hypercube points) is further off: the rounds did the work
    hist = json.loads((out / "paper" / "history.json").read_text())
    assert len(hist["rounds"]) == 5 and hist["rounds"][0]["tag"] == "initial"
    # held out: the statements outside the fit set, judged at the best point, scored apart
    fit = [v for v in res["verdicts"] if v["fit"]]
    held = [v for v in res["verdicts"] if not v["fit"]]
    assert sorted(v["key"] for v in fit) == sorted(FIT_SET["statements"]) and all(v["agrees"] for v in fit)
    assert {"d_trend_trapezoid", "d6_d12_step", "L_optimum_trapezoid"} <= {v["key"] for v in held}
    assert any("Held out" in line for line in res["scores"])
    # the paper scenarios carry the fitted values beside the nominal ones, and the sweeps point at them
    scen = yaml.safe_load((tmp_path / "paper" / "trapezoid.yaml").read_text())
    assert scen["params"]["a"] == pytest.approx(best["a"]) and scen["barrier"] == "trapezoid"
    sw = yaml.safe_load((tmp_path / "paper" / "sweeps" / "pipe-diameter.yaml").read_text())
    assert sw["scenarios"] == {"trapezoid": "../trapezoid.yaml", "step": "../step.yaml"}
    assert (tmp_path / "bases" / "trapezoid.yaml").exists()  # the nominal stays
    # and a comparison plan of those sweeps (cosim compare --run) that loads
    from cosim.sweep.plan import load_plan

    _plan, files = load_plan(tmp_path / "paper" / "paper-comparison.yaml")
    assert files == {"diameter": tmp_path / "paper" / "sweeps" / "pipe-diameter.yaml",
                     "chamber": tmp_path / "paper" / "sweeps" / "gas-chamber-length.yaml",
                     "fit_set": tmp_path / "fit-set.yaml"}
