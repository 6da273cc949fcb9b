"""Resuming a study: finished cases are never run again (a study interrupted mid-way, and
one killed for real), results equal the uninterrupted ones; a folder of another study,
or of this one without --resume, is refused (exit 2) before anything is written."""
from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from study_files import run_cli, write_study

HERE = Path(__file__).resolve().parent


def _study(tmp_path, log: Path, *, sleep_s: float = 0.0, x1=(0.0, 2.0)) -> Path:
    return write_study(tmp_path, {
        "parameters": {"x1": {"range": list(x1), "paths": {"params.x1": {}}},
                       "x2": {"range": [1.0, 2.5], "paths": {"params.x2": {}}},
                       "x4": {"range": [5.0, 9.0], "paths": {"params.x4": {}}}},
        "outputs": {"ride": {}},
        "stages": [{"type": "morris", "name": "screening", "trajectories": 4, "levels": 4, "seed": 2}]},
        base_extra={"log_dir": str(log.parent), "sleep_s": sleep_s})


def _argv(study, out, client, *extra):
    return ["sensitivity", str(study), "--out", str(out), "--scheduler", client.scheduler.address,
            "--runner", "sens_runners:logging_runner", "--no-progress", *extra]


def _calls(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.exists() else 0


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_an_interrupted_study_resumes_without_recomputing_and_a_changed_one_is_refused(
        tmp_path, dask_client, monkeypatch, capsys):
    log = tmp_path / "calls.log"
    study = _study(tmp_path, log)
    out = tmp_path / "out"
    assert run_cli(monkeypatch, _argv(study, out, dask_client)) == 0
    n = _calls(log)
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    # 4 trajectories x (3 + 1) points; trajectories may share points, each run once
    assert n == len(rows) == len({r["case"] for r in rows}) and 10 <= n <= 16
    indices = (out / "screening" / "indices.csv").read_bytes()
    # interrupted after 9 cases: the rows (and folders) of the others were never written
    with (out / "sweep.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows[:9])
    for r in rows[9:]:
        for f in (out / "cases" / r["case"]).iterdir():
            f.unlink()
        (out / "cases" / r["case"]).rmdir()
    (out / "screening" / "indices.csv").unlink()
    assert run_cli(monkeypatch, _argv(study, out, dask_client)) == 2  # without --resume: refused
    assert "--resume" in capsys.readouterr().err
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--resume")) == 0
    assert _calls(log) == n + (n - 9)  # only the missing cases ran
    assert (out / "screening" / "indices.csv").read_bytes() == indices
    # the same study resumed again: nothing runs
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--resume")) == 0
    assert _calls(log) == 2 * n - 9
    # a changed range: refused before anything is written, naming what changed
    before = _snapshot(out)
    changed = _study(tmp_path, log, x1=(0.0, 3.0))
    assert run_cli(monkeypatch, _argv(changed, out, dask_client, "--resume")) == 2
    err = capsys.readouterr().err
    assert "parameters.x1" in err and "choose another --out" in err
    assert _snapshot(out) == before and _calls(log) == 2 * n - 9
    # a changed base scenario: refused too
    _study(tmp_path, log)
    base = tmp_path / "bases" / "trapezoid.yaml"
    data = yaml.safe_load(base.read_text())
    data["params"]["x3"] = 1.0
    base.write_text(yaml.safe_dump(data))
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--resume")) == 2
    assert "scenario trapezoid" in capsys.readouterr().err


@pytest.mark.slow
def test_a_killed_study_resumes_without_recomputing(tmp_path):
    """A real `cosim sensitivity` process killed (SIGKILL) mid-way; run again with --resume,
    the cases it had finished are not run again and the study completes. (Slow: two fresh
    processes with their own clusters; the default suite interrupts a study in process.)"""
    log = tmp_path / "calls.log"
    study = _study(tmp_path, log, sleep_s=0.3)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), os.environ.get("PYTHONPATH", "")])}
    argv = [sys.executable, "-m", "cosim.cli", "sensitivity", str(study), "--out", str(out), "--workers", "1",
            "--runner", "sens_runners:logging_runner", "--no-progress"]
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            csv_path = out / "sweep.csv"
            if csv_path.exists() and len(csv_path.read_text().splitlines()) >= 6:
                break
            time.sleep(0.1)
        assert proc.poll() is None, "the study finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    done = {r["case"] for r in csv.DictReader((out / "sweep.csv").open()) if r["status"] == "ok"}
    assert len(done) >= 5
    before = _calls(log)
    res = subprocess.run([*argv, "--resume"], env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) > len(done) and {r["case"] for r in rows} >= done
    assert _calls(log) - before == len(rows) - len(done)  # the finished ones were not run again
    assert (out / "screening" / "indices.csv").exists()


def test_only_runs_the_named_stage_and_a_later_resume_keeps_the_earlier_ones(tmp_path, dask_client, monkeypatch, capsys):
    """--only second: the first stage's cases are never run; then --resume --only first runs
    it, the second's indices unchanged (the same design and cases), and the index lists both."""
    log = tmp_path / "calls.log"
    study = write_study(tmp_path, {
        "parameters": {"x1": {"range": [0.0, 2.0], "paths": {"params.x1": {}}},
                       "x2": {"range": [1.0, 2.5], "paths": {"params.x2": {}}}},
        "outputs": {"ride": {}},
        "stages": [{"type": "morris", "name": "first", "trajectories": 3, "levels": 4, "seed": 5},
                   {"type": "morris", "name": "second", "trajectories": 3, "levels": 4, "seed": 6}]},
        base_extra={"log_dir": str(log.parent), "sleep_s": 0.0})
    out = tmp_path / "out"
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--only", "second")) == 0
    assert not (out / "first").exists() and (out / "second" / "indices.csv").exists()
    n_second = _calls(log)
    second = (out / "second" / "indices.csv").read_bytes()
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--only", "first", "--resume")) == 0
    assert (out / "first" / "indices.csv").exists() and (out / "second" / "indices.csv").read_bytes() == second
    assert _calls(log) > n_second  # the first stage's own points ran now
    index = (out / "report.md").read_text()
    assert "[first/report.md]" in index and "[second/report.md]" in index
    assert run_cli(monkeypatch, _argv(study, out, dask_client, "--only", "third", "--resume")) == 2
    assert "first, second" in capsys.readouterr().err
