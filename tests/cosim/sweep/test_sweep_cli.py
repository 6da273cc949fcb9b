"""`cosim sweep` end to end through the CLI dispatcher, on the shared cluster via
--scheduler (an existing cluster, used as it is), with a fake case runner."""
from __future__ import annotations

import csv

import pytest
import yaml

from cosim import cli
from fake_runners import analytic_ef, base_scenario

D = "units.hydraulics.parameters.pipe_diameter"


@pytest.fixture
def sweep_file(tmp_path):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    path = tmp_path / "sweeps" / "d.yaml"
    path.parent.mkdir()
    path.write_text(yaml.safe_dump({"scenarios": {"trapezoid": "../base.yaml"},
                                    "set": {"units.hydraulics.parameters.pipe_length": 1.5},
                                    "grid": {D: [0.003, 0.006]}}, sort_keys=False))
    return path


def _main(monkeypatch, argv):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["cosim.commands.sweep"])
    return cli.main(argv)


def test_cli_sweep_on_an_existing_scheduler_then_resume(tmp_path, sweep_file, dask_client, monkeypatch, capsys):
    out = tmp_path / "res"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:echo_runner", "--no-progress", "--set", "master.end_time=3"]
    workers_before = set(dask_client.scheduler_info()["workers"])
    assert _main(monkeypatch, argv) == 0
    assert set(dask_client.scheduler_info()["workers"]) == workers_before  # cluster left as it was
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r[D]) for r in rows] != [] and sorted(float(r[D]) for r in rows) == [0.003, 0.006]
    for r in rows:
        assert float(r["EF"]) == analytic_ef(float(r[D]), 1.5)  # the sweep's `set` reached the case
        scen = yaml.safe_load((out / "cases" / r["case"] / "scenario.yaml").read_text())
        assert scen["master"]["end_time"] == 3  # --set reached it too
    assert (out / "plots" / "EF.png").stat().st_size > 0
    assert _main(monkeypatch, argv) == 2  # results exist: refuse without --resume
    assert "--resume" in capsys.readouterr().err
    assert _main(monkeypatch, argv + ["--resume"]) == 0
    assert "2 case(s) already done, skipped" in capsys.readouterr().err
    assert len(list(csv.DictReader((out / "sweep.csv").open()))) == 2


def test_cli_failed_case_gives_exit_1(tmp_path, sweep_file, dask_client, monkeypatch, capsys):
    argv = ["sweep", str(sweep_file), "--out", str(tmp_path / "r"), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:fail_on_3mm_runner", "--no-progress"]
    assert _main(monkeypatch, argv) == 1
    err = capsys.readouterr().err
    assert "1 ok, 1 failed" in err and "pipe too narrow" in err


def test_cli_bad_path_is_exit_2_with_choices(tmp_path, monkeypatch, capsys):
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"scenarios": {"t": "base.yaml"}, "grid": {"units.hydraulics.parameter.d": [1]}}))
    assert _main(monkeypatch, ["sweep", str(bad), "--runner", "fake_runners:echo_runner"]) == 2
    err = capsys.readouterr().err
    assert "grid.units.hydraulics.parameter.d" in err and "valid choices there: fmu, parameters" in err
