"""A case that kills every worker it runs on ends as KilledWorker in its row, the
cluster keeps going and every other case finishes (own cluster: it kills workers)."""
from __future__ import annotations

import dask
import distributed  # noqa: F401 - loads the distributed.* config defaults
import pytest
import yaml

from cosim.sweep import expand, local_client, parse_sweep, read_results, run_sweep
from fake_runners import always_die_on_3mm_runner, base_scenario


@pytest.mark.slow
def test_a_case_that_always_kills_its_worker_is_recorded(tmp_path):
    spec = parse_sweep(yaml.safe_dump({"scenarios": {"t": "t.yaml"},
                                       "grid": {"units.hydraulics.parameters.pipe_diameter": [0.0015, 0.003, 0.006]}}))
    cases = expand(spec, {"t": base_scenario()})
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        client = local_client(2)
    try:
        out = run_sweep(cases, tmp_path / "out", swept_paths=spec.swept_paths(), runner=always_die_on_3mm_runner,
                        client=client, progress=False)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    rows = {float(r["units.hydraulics.parameters.pipe_diameter"]): r["status"] for r in read_results(tmp_path / "out")}
    assert rows[0.0015] == "ok" and rows[0.006] == "ok"
    assert rows[0.003].startswith("KilledWorker")
    assert len(out.failed) == 1
