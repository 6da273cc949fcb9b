"""Sweeps on a real dask LocalCluster (2 processes, shared by the module): rows and
folders written as cases finish, failures recorded, --resume, worker death retried,
and results identical to running each case by itself in this process.

The fake runners stand in for run_scenario; what is checked is the machinery: each
row must carry the values the sweep file asked for and the summary that case alone
produces when run directly.
"""
from __future__ import annotations

import csv
import json
import os
import time

import pytest
import yaml

from cosim.errors import BadInput
from cosim.sweep import expand, parse_sweep, read_results, run_case, run_sweep
from fake_runners import (analytic_ef, base_scenario, die_once_runner, echo_runner, fail_on_3mm_runner,
                          stamp_runner)

D = "units.hydraulics.parameters.pipe_diameter"
LEN = "units.hydraulics.parameters.pipe_length"
DIAMETERS = [0.0015, 0.003, 0.006]


def _cases(diameters=DIAMETERS, lengths=(0.5,), extra=None):
    spec = parse_sweep(yaml.safe_dump({"scenarios": {"trapezoid": "t.yaml", "step": "s.yaml"},
                                       "grid": {D: list(diameters), LEN: list(lengths)}}, sort_keys=False))
    base = base_scenario()
    if extra:
        base.update(extra)
    return spec, expand(spec, {"trapezoid": base, "step": base})


def _sweep(tmp_path, runner, cases, spec, client, **kw):
    return run_sweep(cases, tmp_path / "out", swept_paths=spec.swept_paths(), runner=runner, client=client,
                     progress=False, **kw)


def test_small_sweep_writes_one_row_and_folder_per_case(tmp_path, dask_client):
    spec, cases = _cases()
    seen_on_disk = []

    def on_row(row):  # the row is on disk when it is reported: written as each case finishes
        seen_on_disk.append(row["case"] in {r["case"] for r in read_results(tmp_path / "out")})

    out = _sweep(tmp_path, echo_runner, cases, spec, dask_client, on_row=on_row)
    assert seen_on_disk == [True] * 6
    with (tmp_path / "out" / "sweep.csv").open() as fh:
        reader = csv.DictReader(fh)
        header, rows = reader.fieldnames, list(reader)
    assert header == [D, LEN, "scenario", "EF", "CF_BA", "CF_BD", "CF_AA", "CF_PA", "peak_bounce_acc",
                      "breakdowns", "wall_time_s", "status", "case"]
    assert sorted((r["scenario"], float(r[D])) for r in rows) == sorted(
        (s, d) for s in ("trapezoid", "step") for d in DIAMETERS)
    for r in rows:
        assert r["status"] == "ok"
        assert float(r["EF"]) == analytic_ef(float(r[D]), float(r[LEN]))  # repr floats read back exactly
        assert json.loads(r["breakdowns"]) == [{"cylinder": 4, "t": 12.21, "stop": 1}]
        assert float(r["wall_time_s"]) >= 0.0
        folder = tmp_path / "out" / "cases" / r["case"]
        assert json.loads((folder / "trace.txt").read_text())["pipe_diameter"] == float(r[D])
        assert yaml.safe_load((folder / "scenario.yaml").read_text())["units"]["hydraulics"]["parameters"][
            "pipe_diameter"] == float(r[D])
        assert json.loads((folder / "case.json").read_text())["status"] == "ok"
    pids = {json.loads((tmp_path / "out" / "cases" / r["case"] / "case.json").read_text())["summary"]["pid"]
            for r in rows}
    assert os.getpid() not in pids  # the cases ran in the worker processes, not here
    assert len(out.rows) == 6 and not out.skipped


def test_a_raising_case_is_recorded_and_the_rest_finish(tmp_path, dask_client):
    spec, cases = _cases()
    out = _sweep(tmp_path, fail_on_3mm_runner, cases, spec, dask_client)
    rows = read_results(tmp_path / "out")
    assert len(rows) == 6
    bad = [r for r in rows if r["status"] != "ok"]
    assert sorted(r["scenario"] for r in bad) == ["step", "trapezoid"]
    assert all(float(r[D]) == 0.003 for r in bad)
    assert all(r["status"] == "ValueError: pipe too narrow for this test | second line" for r in bad)
    assert all(r["EF"] == "" for r in bad)
    assert "Traceback" in (tmp_path / "out" / "cases" / bad[0]["case"] / "error.txt").read_text()
    assert len(out.failed) == 2


def test_resume_skips_done_cases_and_reruns_failed_ones(tmp_path, dask_client):
    spec, first = _cases(diameters=[0.0015, 0.003])
    _sweep(tmp_path, fail_on_3mm_runner, first, spec, dask_client)  # 0.003 fails, 0.0015 done
    ok_before = {r["case"]: r for r in read_results(tmp_path / "out") if r["status"] == "ok"}
    stamps = {c: (tmp_path / "out" / "cases" / c / "trace.txt").stat().st_mtime_ns for c in ok_before}
    spec, full = _cases(diameters=[0.0015, 0.003, 0.006])
    with pytest.raises(BadInput, match="--resume"):
        _sweep(tmp_path, stamp_runner, full, spec, dask_client)
    out = _sweep(tmp_path, stamp_runner, full, spec, dask_client, resume=True)
    assert sorted(out.skipped) == sorted(ok_before)
    assert sorted(r["case"] for r in out.rows) == sorted(c.case_id for c in full if c.case_id not in ok_before)
    rows = read_results(tmp_path / "out")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)  # failed rows replaced, none doubled
    assert {r["case"]: r for r in rows if r["case"] in ok_before} == ok_before
    for c, mtime in stamps.items():  # the skipped cases' folders were not rewritten
        assert (tmp_path / "out" / "cases" / c / "trace.txt").stat().st_mtime_ns == mtime
        assert not (tmp_path / "out" / "cases" / c / "stamp.txt").exists()
    again = _sweep(tmp_path, stamp_runner, full, spec, dask_client, resume=True)
    assert again.rows == [] and len(again.skipped) == 6


def test_resume_refuses_a_folder_of_another_sweep(tmp_path, dask_client):
    spec, cases = _cases(diameters=[0.006])
    _sweep(tmp_path, echo_runner, cases, spec, dask_client)
    other = parse_sweep(yaml.safe_dump({"scenarios": {"trapezoid": "t.yaml"}, "grid": {LEN: [1.0]}}))
    with pytest.raises(BadInput, match="another sweep"):
        run_sweep(expand(other, {"trapezoid": base_scenario()}), tmp_path / "out", swept_paths=other.swept_paths(),
                  runner=echo_runner, client=dask_client, resume=True, progress=False)


def test_results_identical_to_running_each_case_alone(tmp_path, dask_client):
    spec, cases = _cases(diameters=[0.0015, 0.0045, 0.012], lengths=[0.1, 2.0])
    _sweep(tmp_path, echo_runner, cases, spec, dask_client)
    rows = {r["case"]: r for r in read_results(tmp_path / "out")}
    assert len(rows) == len(cases) == 12
    from cosim.sweep import ResultStore

    alone_store = ResultStore(tmp_path / "alone", spec.swept_paths(), resume=False)
    for case in cases:
        alone = run_case(case.case_id, case.data, echo_runner)
        expected = alone_store.row(case, alone)
        got = dict(rows[case.case_id])
        for r in (expected, got):
            r.pop("wall_time_s")
        assert got == expected
        assert (tmp_path / "out" / "cases" / case.case_id / "trace.txt").read_bytes() == alone["files"]["trace.txt"]


def test_a_worker_that_dies_has_its_case_retried(tmp_path, dask_client):
    marker = tmp_path / "died.pid"
    spec, cases = _cases(diameters=[0.006], extra={"marker": str(marker)})
    cases = cases[:1]
    out = _sweep(tmp_path, die_once_runner, cases, spec, dask_client)
    (row,) = out.rows
    assert row["status"] == "ok", row
    dead_pid = int(marker.read_text())
    summary = json.loads((tmp_path / "out" / "cases" / row["case"] / "case.json").read_text())["summary"]
    assert summary["pid"] != dead_pid  # a second process ran it
    deadline = time.monotonic() + 20.0
    while _alive(dead_pid) and time.monotonic() < deadline:
        time.sleep(0.1)  # the nanny may not have reaped it yet on a busy machine
    assert not _alive(dead_pid)  # the first one is gone


def _alive(pid: int) -> bool:
    """True if the process exists and is not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
