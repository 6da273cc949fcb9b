"""`cosim diagnose` refuses bad output paths and bad files with exit 2, before computing.

Each case runs the real CLI (cosim.cli.main) on a small synthetic data set and checks:
exit code 2, a message naming the path or file and the field, nothing overwritten. For
the output-path cases the diagnosis itself is replaced by a function that fails the test
if called: the path must be refused before any computation starts.
"""
from __future__ import annotations

import shutil

import pytest
import yaml

from cosim.cli import main
from cosim.diagnose.synthetic import write_dataset


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    write_dataset(d, seed=6, effect="none", runs=((2.0, 0.01), (0.5, 0.02)), duration_s=1.0)
    return d


@pytest.fixture()
def ds(good, tmp_path):
    d = tmp_path / "ds"
    shutil.copytree(good, d)
    return d


@pytest.fixture()
def no_compute(monkeypatch):
    def fail(*a, **k):
        raise AssertionError("the diagnosis started before the output path was checked")

    monkeypatch.setattr("cosim.diagnose.engine.diagnose", fail)


def _run(capsys, *argv):
    code = main(["diagnose", *map(str, argv), "--quiet"])
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


@pytest.mark.parametrize("case", ["missing_parent", "is_folder", "exists", "unwritable", "input_file"])
def test_json_path_checked_before_the_computation(ds, tmp_path, capsys, no_compute, case):
    before = None
    if case == "missing_parent":
        target = tmp_path / "nope" / "d.json"
    elif case == "is_folder":
        target = tmp_path / "out"
        target.mkdir()
    elif case == "exists":
        target = tmp_path / "d.json"
        target.write_text("{\"mine\": 1}")
        before = target.read_text()
    elif case == "unwritable":
        target = "/proc/d.json"  # /proc exists and takes no new files
    else:
        target = ds / "experiment.yaml"
        before = target.read_text()
    extra = ["--force"] if case == "input_file" else []
    code, err = _run(capsys, ds, "--json", target, *extra)
    assert code == 2, err
    assert "--json" in err and str(target) in err
    if before is not None:
        assert open(target).read() == before  # nothing overwritten
    if case == "exists":
        assert "--force" in err


@pytest.mark.parametrize("case", ["is_file", "not_empty", "dataset_folder"])
def test_report_folder_checked_before_the_computation(ds, tmp_path, capsys, no_compute, case):
    if case == "is_file":
        target = tmp_path / "rep"
        target.write_text("x")
    elif case == "not_empty":
        target = tmp_path / "rep"
        target.mkdir()
        (target / "report.md").write_text("my notes")
    else:
        target = ds
    extra = ["--force"] if case == "dataset_folder" else []
    code, err = _run(capsys, ds, "--report", target, *extra)
    assert code == 2, err
    assert "--report" in err and str(target) in err
    if case == "not_empty":
        assert (target / "report.md").read_text() == "my notes"


def test_experiment_yaml_that_is_a_folder(ds, capsys):
    (ds / "experiment.yaml").unlink()
    (ds / "experiment.yaml").mkdir()
    code, err = _run(capsys, ds)
    assert code == 2 and "experiment.yaml" in err and "folder" in err


def test_run_file_that_is_a_folder(ds, capsys):
    f = ds / "run02_0.5Hz_20mm.csv"
    f.unlink()
    f.mkdir()
    code, err = _run(capsys, ds)
    assert code == 2 and "run02_0.5Hz_20mm.csv" in err and "folder" in err


@pytest.mark.parametrize("which", ["experiment.yaml", "run01_2Hz_10mm.csv"])
def test_non_utf8_byte_names_the_file_and_line(ds, capsys, which):
    f = ds / which
    lines = f.read_bytes().split(b"\n")
    lines[3] = lines[3] + b"\xff\xfe"
    f.write_bytes(b"\n".join(lines))
    code, err = _run(capsys, ds)
    assert code == 2, err
    assert which in err and "UTF-8" in err and "line 4" in err


def test_declared_sample_rate_must_match_the_time_column(ds, capsys):
    exp = yaml.safe_load((ds / "experiment.yaml").read_text())
    exp["sample_rate_hz"] = 1005.0  # the data are sampled at 1000 Hz
    (ds / "experiment.yaml").write_text(yaml.safe_dump(exp))
    code, err = _run(capsys, ds)
    assert code == 2
    assert "sample_rate_hz" in err and "1005" in err and "1000 Hz" in err and "experiment.yaml" in err


@pytest.mark.parametrize("mutation,field", [
    (lambda e: e["runs"][0].update(file="../elsewhere.csv"), "runs.0.file"),
    (lambda e: e["runs"][1].update(file=e["runs"][0]["file"]), "runs.1.file"),
    (lambda e: e["cylinder"].update(rod_m=0.07), "cylinder"),
    (lambda e: e["gas"].update(precharge_volume_m3=1.0e-3), "precharge_volume_m3"),
    (lambda e: e["oil"].update(tank_pressure_pa=float("inf")), "oil.tank_pressure_pa"),
    (lambda e: e["friction"].update(static_force_n=0.0), "friction.static_force_n"),
])
def test_implausible_experiment_values_name_the_field(ds, capsys, mutation, field):
    exp = yaml.safe_load((ds / "experiment.yaml").read_text())
    mutation(exp)
    (ds / "experiment.yaml").write_text(yaml.safe_dump(exp))
    code, err = _run(capsys, ds)
    assert code == 2, err
    assert field in err and "experiment.yaml" in err


def test_yaml_alias_bomb_is_refused_quickly(ds, capsys):
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
    for k in range(1, 8):
        bomb += f"{'abcdefgh'[k]}: &{'abcdefgh'[k]} [" + ", ".join([f"*{'abcdefgh'[k - 1]}"] * 10) + "]\n"
    (ds / "experiment.yaml").write_text(bomb)
    code, err = _run(capsys, ds)
    assert code == 2 and "too large" in err and "experiment.yaml" in err


def test_jobs_2_gives_the_same_diagnosis_as_jobs_1(good, tmp_path):
    """--jobs fits the candidates in forked workers: the JSON is the same but for timing."""
    import json

    outs = []
    for jobs in (1, 2):
        out = tmp_path / f"d{jobs}.json"
        assert main(["diagnose", str(good), "--json", str(out), "--quiet", "--jobs", str(jobs)]) == 0
        d = json.loads(out.read_text())
        d.pop("wall_time_s")
        outs.append(d)
    assert outs[0] == outs[1]
