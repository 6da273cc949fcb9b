"""The whole shipped pipe-diameter sweep (both barriers, 14 cases of 20 s) on the
shared LocalCluster: every case ok, and each row's EF and crest factors equal the
paper's formula (CF = max|s| / rms(s), EF = sum of CF^2) recomputed from the case's
recorded time series over the run's window, on the metric's grid written again in numpy
(tests/cosim/grid_ef.py). Slow: about 2 minutes on 2 cores."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pytest

from cosim.sweep import expand_file, read_results, run_sweep
from cosim.sweep.runner import prepare_cases, run_scenario_case, scenario_known_keys

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/cosim: the metric written again
from grid_ef import grid_crest_factors  # noqa: E402

SWEEP = Path(__file__).resolve().parents[3] / "scenarios" / "sweeps" / "pipe-diameter.yaml"


@pytest.mark.slow
def test_whole_diameter_sweep_runs_and_its_ef_matches_the_series(tmp_path, dask_client):
    spec, cases = expand_file(SWEEP, known_keys=scenario_known_keys)
    cases = prepare_cases(cases, where=str(SWEEP))
    out = run_sweep(cases, tmp_path, swept_paths=spec.swept_paths(), runner=run_scenario_case, client=dask_client,
                    progress=False)
    assert len(out.rows) == 14
    rows = read_results(tmp_path)
    assert [r["status"] for r in rows] == ["ok"] * 14
    for r in rows:
        folder = tmp_path / "cases" / r["case"]
        summary = json.loads((folder / "summary.json").read_text())
        t0, t1 = summary["ride_window_s"]
        df = pd.read_parquet(folder / "timeseries.parquet")
        ref = grid_crest_factors(df, (t0, t1), dt=summary["ride_sample_s"])
        for name in ("CF_BA", "CF_BD", "CF_AA", "CF_PA", "EF"):
            assert float(r[name]) == pytest.approx(ref[name], rel=1e-9), (r["case"], name)
