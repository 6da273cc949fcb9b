"""`cosim sweep` end to end through the CLI dispatcher, on the shared cluster via
--scheduler (an existing cluster, used as it is), with a fake case runner."""
from __future__ import annotations

import csv

import pytest
import yaml

from cosim import cli
from cosim.sweep import read_results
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


@pytest.fixture
def no_plots(monkeypatch):
    """Skip the sweep's PNGs (seconds each) where a test does not look at them."""
    from cosim.sweep import plots

    monkeypatch.setattr(plots, "plot_sweep", lambda out_dir, swept: [])


def _main(monkeypatch, argv):
    monkeypatch.setattr(cli, "COMMAND_MODULES", ["cosim.commands.sweep"])
    return cli.main(argv)


def test_cli_sweep_on_an_existing_scheduler_then_resume(tmp_path, sweep_file, dask_client, monkeypatch, capsys):
    out = tmp_path / "res"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:echo_runner", "--no-progress", "--set", "master.end_time_s=3"]
    workers_before = set(dask_client.scheduler_info()["workers"])
    assert _main(monkeypatch, argv) == 0
    assert set(dask_client.scheduler_info()["workers"]) == workers_before  # cluster left as it was
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r[D]) for r in rows] != [] and sorted(float(r[D]) for r in rows) == [0.003, 0.006]
    for r in rows:
        assert float(r["EF"]) == analytic_ef(float(r[D]), 1.5)  # the sweep's `set` reached the case
        scen = yaml.safe_load((out / "cases" / r["case"] / "scenario.yaml").read_text())
        assert scen["master"]["end_time_s"] == 3  # --set reached it too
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


def test_cli_bad_path_is_exit_2_with_the_schema_choices(tmp_path, monkeypatch, capsys):
    """A misspelt path (default runner, so the schema's fields count) is refused before any
    case runs, with the valid choices: checked against the FMU unit's schema fields."""
    from cosim.scenario import FmuUnitSpec

    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"scenarios": {"t": "base.yaml"}, "grid": {"units.hydraulics.parameter.d": [1]}}))
    assert _main(monkeypatch, ["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "grid.units.hydraulics.parameter.d" in err and "Traceback" not in err
    choices = err.split("valid choices there: ")[1].split("\n")[0].split(", ")
    assert set(choices) == {f.alias or n for n, f in FmuUnitSpec.model_fields.items()}
    assert not (tmp_path / "o").exists()  # refused before the output folder is made


def _snapshot(folder):
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_resume_with_a_changed_definition_refuses_and_changes_nothing(no_plots, tmp_path, sweep_file, dask_client,
                                                                     monkeypatch, capsys):
    """--resume compares each done case's whole scenario, not only the columns: a changed
    `set` value (end time 1.5 -> 2.0 s), a changed base scenario and a changed input file
    are each refused with exit 2 naming the difference, and every file in the result
    folder stays byte-identical (sweep.yaml, provenance.txt, sweep.csv, the cases)."""
    data_file = tmp_path / "profile.csv"
    data_file.write_text("0,0\n1,0\n")
    base = base_scenario()
    base["description"] = str(data_file)  # an absolute path the case reads (digest recorded)
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    out = tmp_path / "res"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:echo_runner", "--no-progress", "--resume"]
    assert _main(monkeypatch, argv + ["--set", "master.end_time_s=1.5"]) == 0
    before = _snapshot(out)
    assert {str(p) for p in before} >= {"sweep.yaml", "provenance.txt", "sweep.csv"}
    capsys.readouterr()

    assert _main(monkeypatch, argv + ["--set", "master.end_time_s=2.0"]) == 2
    err = capsys.readouterr().err
    assert "master.end_time_s: 1.5 -> 2.0" in err and "Traceback" not in err
    assert _snapshot(out) == before

    base["road"]["height_m"] = 0.2  # the base scenario's content changed
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    assert _main(monkeypatch, argv + ["--set", "master.end_time_s=1.5"]) == 2
    assert "road.height_m: '<absent>' -> 0.2" in capsys.readouterr().err
    assert _snapshot(out) == before
    del base["road"]["height_m"]
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))

    data_file.write_text("0,0\n1,0.1\n")  # same scenario text, different file content
    assert _main(monkeypatch, argv + ["--set", "master.end_time_s=1.5"]) == 2
    assert f"input file(s) changed since: {data_file}" in capsys.readouterr().err
    assert _snapshot(out) == before

    data_file.write_text("0,0\n1,0\n")  # back as it was: the resume is accepted
    assert _main(monkeypatch, argv + ["--set", "master.end_time_s=1.5"]) == 0
    assert "2 case(s) already done, skipped" in capsys.readouterr().err


def test_resume_with_other_swept_values_refuses_before_writing(no_plots, tmp_path, sweep_file, dask_client,
                                                               monkeypatch, capsys):
    """A sweep file whose grid no longer holds a case done in the folder is refused (its
    row would sit under a sweep.yaml that does not define it), the files unchanged."""
    out = tmp_path / "res"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:echo_runner", "--no-progress"]
    assert _main(monkeypatch, argv) == 0
    before = _snapshot(out)
    spec = yaml.safe_load(sweep_file.read_text())
    spec["grid"][D] = [0.003, 0.009]
    sweep_file.write_text(yaml.safe_dump(spec, sort_keys=False))
    capsys.readouterr()
    assert _main(monkeypatch, argv + ["--resume"]) == 2
    assert "pipe_diameter=0.006: done in sweep.csv but not a case of this sweep file" in capsys.readouterr().err
    assert _snapshot(out) == before


@pytest.mark.parametrize("value", ["[1", "{a: 1", "*nowhere", "&a [*a]"])
def test_bad_set_yaml_is_exit_2_naming_the_argument(tmp_path, sweep_file, monkeypatch, capsys, value):
    argv = ["sweep", str(sweep_file), "--out", str(tmp_path / "o"), "--runner", "fake_runners:echo_runner",
            "--set", f"master.end_time_s={value}"]
    assert _main(monkeypatch, argv) == 2
    err = capsys.readouterr().err
    assert f"--set 'master.end_time_s={value}'" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("where", ["/proc/cosim-out", "a_file/below"])
def test_unwritable_out_is_exit_2(tmp_path, sweep_file, monkeypatch, capsys, where):
    (tmp_path / "a_file").write_text("x")
    target = where if where.startswith("/") else str(tmp_path / where)
    argv = ["sweep", str(sweep_file), "--out", target, "--runner", "fake_runners:echo_runner"]
    assert _main(monkeypatch, argv) == 2
    err = capsys.readouterr().err
    assert f"--out {target}" in err and "Traceback" not in err


def test_sigterm_mid_sweep_keeps_the_rows_done_and_resume_completes(no_plots, tmp_path, sweep_file, dask_client,
                                                                    monkeypatch, capsys):
    """SIGTERM (what `timeout` sends) once a case is in sweep.csv: exit 130, every row on
    disk complete, and --resume runs only the cases that were not done."""
    import os
    import signal
    import threading
    import time

    spec = yaml.safe_load(sweep_file.read_text())
    spec["grid"][D] = [0.001, 0.002, 0.01, 0.015]  # 0.2, 0.4, 2 and 3 s on two workers
    sweep_file.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "res"
    argv = ["sweep", str(sweep_file), "--out", str(out), "--scheduler", dask_client.scheduler.address,
            "--runner", "fake_runners:slow_runner", "--no-progress"]

    def terminate_after_first_row():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(read_results(out)) < 1:
            time.sleep(0.02)
        os.kill(os.getpid(), signal.SIGTERM)

    killer = threading.Thread(target=terminate_after_first_row)
    killer.start()
    t0 = time.monotonic()
    code = _main(monkeypatch, argv)
    killer.join()
    assert code == 130 and time.monotonic() - t0 < 2.0  # did not wait for the 2 s and 3 s cases
    err = capsys.readouterr().err
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    done = read_results(out)
    assert 1 <= len(done) <= 2 and all(r["status"] == "ok" for r in done)
    assert _main(monkeypatch, argv + ["--resume"]) == 0
    assert f"{len(done)} case(s) already done, skipped" in capsys.readouterr().err
    rows = read_results(out)
    assert sorted(float(r[D]) for r in rows) == [0.001, 0.002, 0.01, 0.015]



@pytest.mark.slow
def test_timeout_terminating_the_whole_process_group(tmp_path, sweep_file):
    """What `timeout` does: SIGTERM to the command's whole process group, its own dask
    workers included. The client still ends with exit 130, no traceback, and the rows it
    had written intact; --resume then completes the sweep."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    spec = yaml.safe_load(sweep_file.read_text())
    spec["grid"][D] = [0.001, 0.002, 0.02, 0.03]
    sweep_file.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "res"
    here = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(here), os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "cosim.cli", "sweep", str(sweep_file), "--out", str(out), "--workers", "2",
            "--runner", "fake_runners:slow_runner", "--no-progress"]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and len(read_results(out)) < 1:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    done = read_results(out)
    assert 1 <= len(done) <= 2 and all(r["status"] == "ok" for r in done)
    again = subprocess.run(argv + ["--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert sorted(float(r[D]) for r in read_results(out)) == [0.001, 0.002, 0.02, 0.03]
