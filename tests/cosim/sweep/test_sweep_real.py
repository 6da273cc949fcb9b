"""A sweep of the real co-simulation (run_scenario on the shipped trapezoid and step
scenarios, short end time) on the shared LocalCluster: every case ok, and each row and
time series identical to running that case alone in this process (the distribution
must not change a result)."""
from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
import yaml

from cosim.sweep import expand, parse_sweep, read_results, run_sweep
from cosim.sweep.runner import prepare_cases, run_scenario_case, scenario_known_keys

SCEN = Path(__file__).resolve().parents[3] / "scenarios"
METRICS = ["EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc", "breakdowns"]


def _cases(end_time: float, diameters: list[float]):
    spec = parse_sweep(yaml.safe_dump({
        "scenarios": {"trapezoid": "trapezoid.yaml", "step": "step.yaml"},
        "set": {"master.end_time_s": end_time},
        "grid": {"units.hydraulics.parameters.pipe_diameter": diameters}}))
    sources = {n: SCEN / f"{n}.yaml" for n in ("trapezoid", "step")}
    bases = {n: yaml.safe_load(p.read_text()) for n, p in sources.items()}
    cases = expand(spec, bases, sources=sources, known_keys=scenario_known_keys)
    return spec, prepare_cases(cases, where="test")


@pytest.mark.parametrize(("end_time", "diameters"), [
    pytest.param(0.3, [0.006], id="short"),
    pytest.param(3.0, [0.0015, 0.006, 0.012], id="long", marks=pytest.mark.slow),
])
def test_real_sweep_equals_each_case_alone(tmp_path, dask_client, end_time, diameters):
    spec, cases = _cases(end_time, diameters)
    out = run_sweep(cases, tmp_path / "sweep", swept_paths=spec.swept_paths(), runner=run_scenario_case,
                    client=dask_client, progress=False)
    assert [r["status"] for r in out.rows] == ["ok"] * len(cases), [r["status"] for r in out.rows]
    rows = {r["case"]: r for r in read_results(tmp_path / "sweep")}
    from cosim.sweep import ResultStore, run_case

    store = ResultStore(tmp_path / "alone", spec.swept_paths(), resume=False)
    for case in cases:
        alone = run_case(case.case_id, case.data, run_scenario_case)
        expected = store.row(case, alone)
        for m in METRICS:
            assert rows[case.case_id][m] == expected[m], (case.case_id, m)
        (tmp_path / "a").mkdir(exist_ok=True)
        ts = tmp_path / "a" / f"{case.case_id}.parquet"
        ts.write_bytes(alone["files"]["timeseries.parquet"])
        pd.testing.assert_frame_equal(
            pd.read_parquet(tmp_path / "sweep" / "cases" / case.case_id / "timeseries.parquet"), pd.read_parquet(ts))
