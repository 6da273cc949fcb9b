"""`cosim run`, `cosim steps`, `cosim schema` through cosim.cli.main: exit codes and messages.

Bad input must give exit 2 and a message naming the file and the YAML line (counted
here from the text each test writes); a run that fails gives exit 1 and keeps what it
wrote; an existing output folder is never overwritten. The FMU checks use the project's
real FMU (built once into a temp folder) and a copy whose modelDescription.xml offers
only model exchange. Units for the runs are the stand-ins of test_run_fakes.py.
"""
from __future__ import annotations

import json
import re
import shutil
import textwrap
import zipfile
from pathlib import Path

import jsonschema
import pytest

import cosim.run
from cosim.cli import main
from test_run_fakes import fake_units


@pytest.fixture(scope="module")
def built_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from fmus.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("fmu"))


@pytest.fixture(scope="module")
def me_only_fmu(built_fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The real FMU with its <CoSimulation> element turned into <ModelExchange>."""
    dst = tmp_path_factory.mktemp("me") / "me_only.fmu"
    with zipfile.ZipFile(built_fmu) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text, n = re.subn(r"<CoSimulation\b[^>]*?modelIdentifier=\"(\w+)\"[^>]*/>",
                                  r'<ModelExchange modelIdentifier="\1"/>', text)
                assert n == 1
                data = text.encode()
            zout.writestr(item, data)
    return dst


def write(d: Path, text: str, name: str = "case.yaml") -> Path:
    p = d / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def run_cli(args: list[str], capsys: pytest.CaptureFixture) -> tuple[int, str, str]:
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture()
def fakes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Build the stand-in units instead of the FMU and the PyBullet chassis."""
    monkeypatch.setattr(cosim.run, "build_units", lambda scenario: fake_units(scenario, c=3000.0))


ROAD_MODE = "events: [{time_s: 0, mode: road}]\n"  # the valve inputs' source (every input needs one)

BAD = {
    "malformed": ("master:\n  end_time_s: 1\n  macro_step_s: [1e-3\nroad: {type: step}\n", {3, 4}, "malformed YAML"),
    "wrong_type": ("master:\n  end_time_s: soon\nroad: {type: step}\n", {2}, "valid number"),
    "unknown_field": ("master:\n  end_time_s: 1\n  macrostep_s: 1e-3\nroad: {type: step}\n", {3},
                      "unknown field 'macrostep_s' (did you mean 'macro_step_s'?)"),
    "negative_step": ("master:\n  end_time_s: 1\n  macro_step_s: -1e-3\nroad: {type: step}\n", {3}, "greater than 0"),
    "unknown_road": ("master: {end_time_s: 1}\nroad: {type: ramp}\n", {2}, "trapezoid"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenarios_exit_2_with_file_and_line(case: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    text, lines, what = BAD[case]
    p = write(tmp_path, text)
    code, out, err = run_cli(["run", str(p), "--out", str(tmp_path / "out"), "--no-progress"], capsys)
    assert code == 2, err
    assert str(p) in err and what in err
    assert any(f"line {n}:" in err for n in lines), err
    assert not (tmp_path / "out").exists()  # nothing written for bad input


def test_several_problems_all_reported(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, """\
        master:
          end_time_s: -1
          macro_step_s: 0
          extrapolation: spline
        road: {type: step, height_m: tall}
        speed_kmh: fast
        colour: red
        """)
    code, _, err = run_cli(["run", str(p), "--no-progress"], capsys)
    assert code == 2
    assert "6 problem(s)" in err
    for n in (2, 3, 4, 5, 6, 7):
        assert f"line {n}:" in err, err


def test_missing_fmu_named_with_resolved_path_and_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "cases").mkdir()
    p = write(tmp_path / "cases", """\
        units:
          hydraulics:
            path: ../fmus/nothere.fmu
        master: {end_time_s: 1}
        road: {type: flat}
        """)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2
    assert "line 3:" in err and "FMU file not found" in err
    assert str((tmp_path / "fmus" / "nothere.fmu").resolve()) in err


def test_model_exchange_only_fmu_is_refused(me_only_fmu: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, f"""\
        master: {{end_time_s: 1}}
        road: {{type: flat}}
        units:
          hydraulics: {{path: {me_only_fmu}}}
        """)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2
    assert "line 4:" in err and "not a co-simulation FMU" in err and "model exchange" in err


def test_not_an_fmu_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "x.fmu").write_text("not a zip")
    p = write(tmp_path, "master: {end_time_s: 1}\nroad: {type: flat}\nunits: {hydraulics: {path: x.fmu}}\n")
    code, _, err = run_cli(["run", str(p), "--no-progress"], capsys)
    assert code == 2 and "not an FMU" in err and "line 3:" in err


def test_unknown_variables_in_connections(built_fmu: Path, fakes: None, tmp_path: Path,
                                          capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, f"""\
        master: {{end_time_s: 0.1}}
        road: {{type: flat}}
        units:
          hydraulics: {{path: {built_fmu}}}
        connections:
          - default
          - from: chassis.hull.zz
            to: hydraulics.valve_a.command
          - from: hydraulics.cylinder[1..6].forc
            to: chassis.wheel[1..6].contact_force
        """)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2, err
    assert "line 7:" in err and "hull.zz" in err and "closest: hull.z" in err
    assert "line 9:" in err and "cylinder[1].forc" in err
    assert "line 10:" in err and "is an output" in err


def test_run_ok_writes_outputs_and_never_overwrites(built_fmu: Path, fakes: None, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, f"""\
        master: {{end_time_s: 0.5, macro_step_s: 1.0e-3}}
        road: {{type: trapezoid, start_x_m: 1.3}}
        units:
          hydraulics: {{path: {built_fmu}}}
        events: [{{time_s: 0, mode: road}}]
        """)
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    code, stdout, err = run_cli(["run", str(p), "--out", str(out), "--no-progress"], capsys)
    assert code == 0, err
    assert "not empty; writing into the new subfolder" in err
    assert (out / "mine.txt").read_text() == "keep me"
    sub = [d for d in out.iterdir() if d.is_dir()]
    assert len(sub) == 1 and str(sub[0]) in err
    d = json.loads((sub[0] / "summary.json").read_text())
    assert d["status"] == "ok" and d["simulated_time_s"] == pytest.approx(0.5)
    assert (sub[0] / "timeseries.parquet").exists() and (sub[0] / "bounce_acceleration.png").exists()
    assert "EF" in stdout


def test_run_failure_exits_1_and_keeps_partial_results(built_fmu: Path, monkeypatch: pytest.MonkeyPatch,
                                                       tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    monkeypatch.setattr(cosim.run, "build_units", lambda sc: fake_units(sc, fail_at_time_s=0.2005))
    p = write(tmp_path, f"master: {{end_time_s: 1.0}}\nroad: {{type: flat}}\nunits: {{hydraulics: {{path: {built_fmu}}}}}\n"
             + ROAD_MODE)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress", "--no-plots"], capsys)
    assert code == 1
    assert "fake chassis failure" in err and "partial results kept" in err
    import pandas as pd

    assert len(pd.read_parquet(tmp_path / "o" / "timeseries.parquet")) == 201


def test_schema_command_prints_valid_json_schema(capsys: pytest.CaptureFixture) -> None:
    code, out, _ = run_cli(["schema"], capsys)
    assert code == 0
    schema = json.loads(out)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert {"units", "connections", "master", "road", "speed_kmh", "events", "outputs"} <= set(schema["properties"])


@pytest.mark.parametrize("argv,what", [
    (["--macro-steps", "1e-3,-1e-3"], "--macro-steps: -1e-3 must be a positive"),
    (["--macro-steps", "1e-3,abc"], "'abc' is not a number"),
    (["--macro-steps", "1e-3", "--algorithms", "jacobi,rk4"], "unknown algorithm 'rk4'"),
    (["--macro-steps", "1e-3", "--extrapolations", "cubic"], "unknown extrapolation 'cubic'"),
])
def test_steps_bad_arguments_exit_2(argv: list[str], what: str, fakes: None, built_fmu: Path, tmp_path: Path,
                                    capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, f"master: {{end_time_s: 0.1}}\nroad: {{type: flat}}\nunits: {{hydraulics: {{path: {built_fmu}}}}}\n"
             + ROAD_MODE)
    code, _, err = run_cli(["steps", str(p), *argv, "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2 and what in err, err


def test_steps_cli_writes_csv_table_and_plots(fakes: None, built_fmu: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, f"""\
        master: {{end_time_s: 1.0}}
        road: {{type: trapezoid, start_x_m: 1.5}}
        units: {{hydraulics: {{path: {built_fmu}}}}}
        events: [{{time_s: 0, mode: road}}]
        """)
    out = tmp_path / "study"
    code, stdout, err = run_cli(["steps", str(p), "--macro-steps", "1e-3,4e-3", "--algorithms", "jacobi,gauss-seidel",
                                 "--out", str(out), "--no-progress"], capsys)
    assert code == 0, err
    import pandas as pd

    df = pd.read_csv(out / "steps.csv")
    assert {"algorithm", "extrapolation", "macro_step_s", "error", "ef", "wall_time_s", "status"} <= set(df.columns)
    assert len(df) == 4 and set(df["status"]) == {"ok"}
    assert (out / "error_vs_step.png").exists() and (out / "error_vs_cost.png").exists()
    assert "| algorithm |" in (out / "steps.md").read_text()
    shutil.rmtree(out)


@pytest.mark.parametrize("item,what", [
    ("master.macro_step_s=-1", "greater than 0"),
    ("master.macrostep=1", "unknown field 'macrostep'"),
    ("nonsense", "write KEY=VALUE"),
])
def test_run_bad_set_exits_2(item: str, what: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, "master: {end_time_s: 1}\nroad: {type: flat}\n")
    code, _, err = run_cli(["run", str(p), "--set", item, "--out", str(tmp_path / "o"), "--no-progress"], capsys)
    assert code == 2 and what in err, err
    assert not (tmp_path / "o").exists()


def test_ctrl_c_keeps_partial_results_and_exits_130(built_fmu: Path, monkeypatch: pytest.MonkeyPatch,
                                                     tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """Ctrl-C at t = 0.25 s: the rows up to then are on disk, summary.json says interrupted."""
    def units(sc):
        u = fake_units(sc)
        step = u["chassis"].step

        def interrupting(t, h):
            if t + h > 0.2505:
                raise KeyboardInterrupt
            step(t, h)

        u["chassis"].step = interrupting
        return u

    monkeypatch.setattr(cosim.run, "build_units", units)
    p = write(tmp_path, f"master: {{end_time_s: 1.0}}\nroad: {{type: flat}}\nunits: {{hydraulics: {{path: {built_fmu}}}}}\n"
             + ROAD_MODE)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress", "--no-plots"], capsys)
    assert code == 130 and "interrupted" in err
    import pandas as pd

    assert len(pd.read_parquet(tmp_path / "o" / "timeseries.parquet")) == 251
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "interrupted"


@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_signal_inside_a_unit_step_ends_the_run_interrupted(sig: str, built_fmu: Path, monkeypatch: pytest.MonkeyPatch,
                                                           tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A real SIGTERM / SIGINT delivered while a unit is inside its step, that unit turning
    any exception raised inside it into a failure as pythonfmu's C wrapper does (fmi2Fatal):
    the run must end `interrupted` at the next step boundary, not `failed`, with
    summary.json, scenario.json and the merged time series up to the signal's step."""
    import os
    import signal

    import pandas as pd

    from cosim.errors import UnitError

    def units(sc):
        u = fake_units(sc)
        step = u["chassis"].step

        def step_like_pythonfmu(t, h):
            try:
                if 0.2495 < t < 0.2505:
                    os.kill(os.getpid(), getattr(signal, sig))
                step(t, h)  # the handler runs in here, inside the unit's code
            except BaseException as exc:  # noqa: BLE001 - what pythonfmu's wrapper does
                raise UnitError(f"fmi2DoStep returned Fatal ({type(exc).__name__})", unit="chassis") from exc

        u["chassis"].step = step_like_pythonfmu
        return u

    monkeypatch.setattr(cosim.run, "build_units", units)
    p = write(tmp_path, f"master: {{end_time_s: 1.0}}\nroad: {{type: flat}}\nunits: {{hydraulics: {{path: {built_fmu}}}}}\n"
             + ROAD_MODE)
    code, _, err = run_cli(["run", str(p), "--out", str(tmp_path / "o"), "--no-progress", "--no-plots"], capsys)
    assert code == 130 and "interrupted" in err and "Fatal" not in err, err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert json.loads((tmp_path / "o" / "scenario.json").read_text())["master"]["end_time_s"] == 1.0
    assert not (tmp_path / "o" / "timeseries.parts").exists()  # merged into one file
    times = pd.read_parquet(tmp_path / "o" / "timeseries.parquet")["time"]
    assert times.iloc[-1] == pytest.approx(0.251)  # up to the end of the step the signal arrived in
    # the master counts the steps before the one whose observers raised (cosim/master.py)
    assert summary["simulated_time_s"] == pytest.approx(times.iloc[-1] - 1e-3)
    assert signal.getsignal(signal.SIGTERM) is not None  # handlers restored after the command


@pytest.mark.parametrize("value", ["[1", "*nowhere", "{a: [1, 2}"])
def test_run_bad_set_yaml_exits_2(value: str, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    p = write(tmp_path, "master: {end_time_s: 1}\nroad: {type: flat}\n")
    code, _, err = run_cli(["run", str(p), "--set", f"master.end_time_s={value}", "--out", str(tmp_path / "o")],
                           capsys)
    assert code == 2 and "not valid YAML" in err and "Traceback" not in err, err


@pytest.mark.parametrize("where", ["/proc/cosim-out", "a_file/below", "a_file"])
def test_run_unwritable_out_exits_2_before_running(where: str, fakes: None, built_fmu: Path, tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture) -> None:
    (tmp_path / "a_file").write_text("mine")
    target = where if where.startswith("/") else str(tmp_path / where)
    monkeypatch.setattr(cosim.run, "run_scenario", lambda *a, **k: pytest.fail("ran despite a bad --out"))
    p = write(tmp_path, f"master: {{end_time_s: 0.1}}\nroad: {{type: flat}}\nunits: {{hydraulics: {{path: {built_fmu}}}}}\n")
    code, _, err = run_cli(["run", str(p), "--out", target, "--no-progress"], capsys)
    assert code == 2 and f"--out {target}" in err and "Traceback" not in err, err
    assert (tmp_path / "a_file").read_text() == "mine"


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGINT"])
def test_real_run_signalled_mid_run_keeps_its_results(sig: str, tmp_path: Path) -> None:
    """`cosim run` of the shipped trapezoid (FMU + PyBullet) in its own process, signalled
    once the master loop streams rows (what `timeout` or a scheduler does): exit 130,
    summary.json says interrupted at the time the merged time series ends. 60 s simulated
    (~3 s of loop), so the signal lands well inside the loop (the 20 s run's loop is ~0.6 s)."""
    import signal
    import subprocess
    import sys
    import time

    import pandas as pd

    out = tmp_path / "o"
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(root / "scenarios" / "trapezoid.yaml"),
                             "--out", str(out), "--no-progress", "--no-plots", "--set", "master.end_time_s=60"],
                            cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not any((out / "timeseries.parts").glob("*")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(0.2)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted", summary["message"]
    assert 0 < summary["simulated_time_s"] < 60
    df = pd.read_parquet(out / "timeseries.parquet")
    # a fixed step counts the steps before the interrupted boundary (its row is written); a
    # variable step (the shipped trapezoid's adaptive) counts the step its last row closes
    variable = summary["master"]["algorithm"]["type"] == "adaptive"
    h = 0.0 if variable else summary["master"]["macro_step_s"]
    assert df["time"].iloc[-1] == pytest.approx(summary["simulated_time_s"] + h, abs=1e-12)
    assert (out / "scenario.json").exists() and "Traceback" not in err
