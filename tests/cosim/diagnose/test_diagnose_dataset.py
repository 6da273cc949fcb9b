"""Bad data sets give clear errors (file, row, what is valid) and exit code 2.

Each test breaks one thing in a small synthetic data set written to tmp_path and checks
the message names the file and the offending line/field; a good set loads with the
acceleration estimate matching the analytic derivative of the shaker command.
"""
from __future__ import annotations

import shutil

import numpy as np
import pytest
import yaml

from cosim.diagnose.dataset import load_dataset
from cosim.diagnose.synthetic import excitation, write_dataset
from cosim.errors import ScenarioError


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    d = tmp_path_factory.mktemp("good")
    write_dataset(d, seed=6, effect="none", runs=((2.0, 0.01), (0.5, 0.02)), duration_s=2.0)
    return d


def _copy(good, tmp_path):
    d = tmp_path / "ds"
    shutil.copytree(good, d)
    return d


def _lines(path):
    return path.read_text().splitlines()


def test_good_dataset_loads_and_acceleration_is_the_derivative(good):
    ds = load_dataset(good)
    assert [r.order for r in ds.runs] == [1, 2]
    r = ds.runs[0]
    assert r.n == 2001 and ds.h == pytest.approx(1e-3)
    # against the analytic acceleration of the command (noise 2e-4 m/s on v)
    _, _, a = excitation(r.t, 2.0, 0.01, 1)
    inner = slice(50, -50)
    assert np.sqrt(np.mean((r.a - a)[inner] ** 2)) < 0.05 * np.sqrt(np.mean(a[inner] ** 2))


def test_missing_column_names_the_file_and_the_column(good, tmp_path):
    d = _copy(good, tmp_path)
    f = d / "run01_2Hz_10mm.csv"
    lines = _lines(f)
    lines = [",".join(x.split(",")[:5]) for x in lines]  # drop p_oil_pa
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "run01_2Hz_10mm.csv" in str(e.value) and "p_oil_pa" in str(e.value)


def test_wrong_unit_suffix_is_called_a_unit_problem(good, tmp_path):
    d = _copy(good, tmp_path)
    f = d / "run02_0.5Hz_20mm.csv"
    lines = _lines(f)
    lines[0] = lines[0].replace("displacement_m", "displacement_mm")
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    msg = str(e.value)
    assert "run02_0.5Hz_20mm.csv" in msg and "displacement_mm" in msg and "unit" in msg


def test_pressure_in_bar_is_rejected(good, tmp_path):
    d = _copy(good, tmp_path)
    f = d / "run01_2Hz_10mm.csv"
    data = np.loadtxt(f, delimiter=",", skiprows=1)
    data[:, 4] /= 1e5
    np.savetxt(f, data, delimiter=",", header="time_s,displacement_m,velocity_m_s,force_n,p_gas_pa,p_oil_pa", comments="")
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "p_gas_pa" in str(e.value) and "Pa" in str(e.value)


def test_nan_names_the_row(good, tmp_path):
    d = _copy(good, tmp_path)
    f = d / "run01_2Hz_10mm.csv"
    lines = _lines(f)
    parts = lines[101].split(",")
    parts[3] = "nan"
    lines[101] = ",".join(parts)
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "line 102" in str(e.value) and "force_n" in str(e.value)


def test_uneven_sampling_names_the_row(good, tmp_path):
    d = _copy(good, tmp_path)
    f = d / "run01_2Hz_10mm.csv"
    lines = _lines(f)
    del lines[500]  # file line 501 removed: the row now on line 501 jumps by 2 ms
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "line 501" in str(e.value) and "evenly sampled" in str(e.value)


def test_unknown_yaml_key_and_missing_run_file(good, tmp_path):
    d = _copy(good, tmp_path)
    exp = yaml.safe_load((d / "experiment.yaml").read_text())
    exp["gas"]["precharge_presure_pa"] = 1.0  # typo: extra keys are forbidden
    exp["runs"][1]["file"] = "nope.csv"
    (d / "experiment.yaml").write_text(yaml.safe_dump(exp))
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "gas.precharge_presure_pa" in str(e.value)
    exp["gas"].pop("precharge_presure_pa")
    (d / "experiment.yaml").write_text(yaml.safe_dump(exp))
    with pytest.raises(ScenarioError) as e:
        load_dataset(d)
    assert "nope.csv" in str(e.value)


def test_cli_exit_code_2_on_missing_experiment_yaml(good, tmp_path, capsys):
    """Through the real entry point: exit code 2, the file named, no traceback."""
    from cosim.cli import main

    d = _copy(good, tmp_path)
    (d / "experiment.yaml").unlink()
    assert main(["diagnose", str(d), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "experiment.yaml" in err and "not found" in err and "Traceback" not in err
