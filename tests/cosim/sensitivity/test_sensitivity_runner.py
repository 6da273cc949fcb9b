"""The co-simulation case runner of cosim sensitivity against an ordinary `cosim run` of the
same scenario (its recorded parquet series, computed independently): the physics is the
same run (EF bit-identical at the default evaluation), EF recomputed from the series over
the same window agrees to rounding, and the per-case metrics the paper's statements read
(peak oil flow, stop overlaps) are those of the recorded series."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from cosim.run import run_scenario
from cosim.scenario import scenario_from_dict
from cosim.sensitivity.runner import run_sensitivity_case
from cosim.sweep import Case
from cosim.sweep.runner import prepare_cases

ROOT = Path(__file__).resolve().parents[3]


def test_the_sensitivity_runner_is_the_same_run_as_cosim_run(tmp_path):
    data = yaml.safe_load((ROOT / "scenarios" / "trapezoid.yaml").read_text())
    data["master"]["end_time_s"] = 1.2
    data["outputs"]["ride_window_s"] = [0.4, None]
    case = prepare_cases([Case("trapezoid", {}, data, ROOT / "scenarios" / "trapezoid.yaml", "c")], where="t")[0]
    ref = run_scenario(scenario_from_dict(case.data), tmp_path / "ref", plots=False)
    assert ref.status == "ok"
    df = pd.read_parquet(tmp_path / "ref" / "timeseries.parquet")
    with_ev = {**case.data, "evaluation": {"window_start_s": 0.4, "output_interval_s": data["outputs"]["ride_sample_s"]}}
    plain = run_sensitivity_case(case.data, tmp_path)
    again = run_sensitivity_case(with_ev, tmp_path)
    assert plain["EF"] == ref.EF and plain["CF_BA"] == ref.CF_BA  # the same physics, bit for bit
    assert again["EF"] == pytest.approx(ref.EF, rel=1e-12)  # recomputed from the kept series
    assert again["peak_bounce_acc"] == pytest.approx(ref.peak_bounce_acc, rel=1e-12)
    flows = df[[f"hydraulics.cylinder[{i}].oil_flow" for i in range(1, 7)]].abs().to_numpy()
    assert plain["peak_oil_flow"] == pytest.approx(float(flows.max()), rel=1e-12)
    x = df[[f"chassis.cylinder[{i}].displacement" for i in range(1, 7)]].to_numpy()
    L, stroke, top_gas = 0.085, 0.155, 0.010  # the scenario's L and the FMU's stroke and top-stop gas column
    assert plain["top_overlap_m"] == pytest.approx(list(x.max(axis=0) - (L - top_gas)), abs=1e-12)
    assert plain["bottom_overlap_m"] == pytest.approx(list(-(stroke - L) - x.min(axis=0)), abs=1e-12)
    # no stop was reached at rest: every overlap is a clearance, as the FMU's end_stop flags say
    flags = df[[f"hydraulics.cylinder[{i}].end_stop" for i in range(1, 7)]].to_numpy()
    assert not flags.any() and max(plain["top_overlap_m"] + plain["bottom_overlap_m"]) < 0
    # a coarser metric grid (10 ms interval means, each the mean of two 5 ms ones) lowers the crest factors of a noisy signal, never raises peaks
    coarse = run_sensitivity_case({**case.data, "evaluation": {"output_interval_s": 0.01}}, tmp_path)
    assert coarse["peak_bounce_acc"] <= ref.peak_bounce_acc + 1e-15
    assert np.isfinite(coarse["EF"])
