"""Hostile and careless scenario files: bounded parsing, values that must not pass, located errors.

Each case must end in exit 2 (ScenarioError) naming the file, the line or field and what
is valid, within bounded memory (tracemalloc peak; the YAML alias bomb of the issue
expands to billions of nodes), never a traceback; a run's internal error keeps its
one-line message and leaves the traceback in the run folder. Checks against: the text each
test writes (lines counted there), the documented limits (cosim.scenario.loader), the
field rules stated in the schema.
"""
from __future__ import annotations

import json
import textwrap
import time
import tracemalloc
import zipfile
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.scenario import MAX_DEPTH, load_scenario, scenario_from_dict

MINIMAL = "master: {end_time_s: 1.0}\nroad: {type: flat}\n"


def write(d: Path, text: str, name: str = "s.yaml") -> Path:
    p = d / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def alias_bomb(levels: int = 7) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for k in range(1, levels + 1):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 9) + "]")
    return "description: x\n" + "\n".join(lines) + "\n" + MINIMAL


def located(path: Path) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return info.value


def test_alias_bomb_is_refused_fast_in_bounded_memory(tmp_path):
    """7 levels of 9 aliases (2 kB) stand for 9^8 = 43 million nodes: refused by the loader, < 20 MB, < 2 s."""
    p = write(tmp_path, alias_bomb())
    assert p.stat().st_size < 3000
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        err = located(p)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert time.perf_counter() - t0 < 2.0 and peak < 20e6, peak
    assert "too large" in str(err) and "aliases are expanded" in str(err) and str(p) in str(err)


@pytest.mark.parametrize("command", [["check"], ["run", "--no-progress"], ["steps", "--macro-steps", "1e-3"],
                                     ["export-ssp"]])
def test_every_command_reads_through_the_bounded_loader(command, tmp_path, capsys):
    p = write(tmp_path, alias_bomb())
    argv = [command[0], str(p), *command[1:]]
    if command[0] in ("run", "steps"):
        argv += ["--out", str(tmp_path / "o")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "too large" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_deep_nesting_is_refused_not_a_recursion_error(tmp_path):
    p = write(tmp_path, MINIMAL + "description: " + "[" * 3000 + "]" * 3000 + "\n")
    err = located(p)
    assert f"nested deeper than {MAX_DEPTH} levels" in str(err) and "line 3" in str(err)


def test_recursive_alias_is_refused(tmp_path):
    p = write(tmp_path, MINIMAL + "description: &x [*x]\n")
    assert "refers to the node that contains it" in str(located(p))


@pytest.mark.parametrize("where", ["outputs", "connections", "hold"])
def test_huge_index_ranges_are_bounded(where, tmp_path):
    body = {"outputs": "outputs: {variables: ['chassis.wheel[1..99999999].contact_force']}\n",
            "connections": "connections: [{from: 'chassis.hull.z', to: 'hydraulics.x[1..99999999]'}]\n",
            "hold": "hold: ['hydraulics.valve[1..99999999].command']\n"}[where]
    p = write(tmp_path, MINIMAL + body)
    tracemalloc.start()
    try:
        err = located(p)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20e6
    assert "99999999 indices; at most 1000" in str(err) and "line 3" in str(err)


@pytest.mark.parametrize("text,line,words", [
    ("master: {end_time_s: .inf}\nroad: {type: flat}\n", 1, ["master.end_time_s", "finite number"]),
    (MINIMAL + "events: [{time_s: .inf, mode: road}]\n", 3, ["events[0].time_s", "finite"]),
    (MINIMAL + "events: [{time_s: .nan, mode: road}]\n", 3, ["events[0].time_s", "finite"]),
    (MINIMAL + "events: [{time_s: 0, set: {chassis.tension.force: .nan}}]\n", 3, ["events[0].set", "finite"]),
    (MINIMAL + "events: [{time_s: 5.0, mode: road}]\n", 3, ["events[0].time_s", "after the run's end"]),
    (MINIMAL + "speed_kmh: .inf\n", 3, ["speed_kmh", "finite"]),
    (MINIMAL + "speed_kmh: true\n", 3, ["speed_kmh", "true/false is not a number"]),
    (MINIMAL + "outputs: {ride_window_s: [.nan, null]}\n", 3, ["ride_window_s", "finite"]),
    (MINIMAL + "units: {hydraulics: {parameters: {pipe_diameter: .nan}}}\n", 3, ["pipe_diameter", "finite"]),
    (MINIMAL + "units: {hydraulics: {parameters: {pipe_diameter: .inf}}}\n", 3, ["pipe_diameter", "finite"]),
    (MINIMAL + "master: {end_time_s: 1.0, macro_step_s: true}\n", 3, ["macro_step_s", "true/false"]),
])
def test_values_that_must_not_pass(text, line, words, tmp_path, capsys):
    p = write(tmp_path, text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert f"line {line}" in err and "Traceback" not in err and str(p) in err, err
    for w in words:
        assert w in err, (w, err)


def test_a_fraction_written_to_a_boolean_input_is_refused():
    from cosim.scenario import VariableDesc, check_scenario

    sc = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"}, "connections": [],
                             "units": {"chassis": {}, "hydraulics": {}},
                             "events": [{"time_s": 0, "set": {"hydraulics.pump.command": 0.5}}]})
    variables = {"hydraulics": {"pump.command": VariableDesc("input", "Boolean")}, "chassis": {}}
    with pytest.raises(ScenarioError, match=r"pump.command is a Boolean input: write true or false, not 0.5"):
        check_scenario(sc, variables)


@pytest.mark.parametrize("value,words", [(0.0, "valid: a finite number in (0, inf) m"), (-0.006, "valid: a finite number in (0, inf) m")])
def test_nonpositive_pipe_diameter_of_our_fmu_is_named_before_instantiation(value, words, tmp_path, capsys):
    """fmus.params' rules for our FMU's parameters, located at the field (not 'ExitInitializationMode returned Fatal')."""
    sys_path = Path(__file__).resolve().parents[1] / "vendor"
    import sys

    sys.path.insert(0, str(sys_path))
    from vendor_fmus import isolated_build

    p = write(tmp_path, MINIMAL + f"units: {{hydraulics: {{path: {isolated_build('hydro')}, parameters: "
              f"{{pipe_diameter: {value}}}}}}}\nevents: [{{time_s: 0, mode: road}}]\n")
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "units.hydraulics.parameters.pipe_diameter" in err and words in err, err


def test_all_problems_of_all_units_in_one_pass(tmp_path, capsys):
    """A broken hydraulics unit (missing file) does not hide the chassis' unknown output."""
    p = write(tmp_path, MINIMAL + "units: {hydraulics: {path: nothere.fmu}}\n"
              "outputs: {variables: [chassis.hull.zz]}\n")
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "FMU file not found" in err
    assert "line 4" in err and "hull.zz" in err and "closest: hull.z" in err


def _zip(path: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            z.writestr(zipfile.ZipInfo(name), data)
    return path


def test_bad_fmu_archives_are_exit_2_naming_what_is_wrong(tmp_path, capsys):
    """Not FMI XML, no binary for this platform, an absolute entry: `cosim check` and `cosim fmu inspect`."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
    from vendor_fmus import build_one_strut

    good = build_one_strut(tmp_path)
    desc = zipfile.ZipFile(good).read("modelDescription.xml")
    cases = {
        "notfmi.fmu": ({"modelDescription.xml": b"<foo bar='1'/>"}, "not an FMI model description (root element <foo>"),
        "nobinary.fmu": ({"modelDescription.xml": desc}, "no binary for this platform (binaries/linux64/one_strut.so"),
        "absolute.fmu": ({"modelDescription.xml": desc, "/etc/evil": b"x"}, "'/etc/evil' is an absolute path"),
    }
    for name, (entries, words) in cases.items():
        fmu = _zip(tmp_path / name, entries)
        p = write(tmp_path, MINIMAL + f"units: {{hydraulics: {{path: {name}}}}}\n", name=f"{name}.yaml")
        assert main(["check", str(p)]) == 2
        err = capsys.readouterr().err
        assert words in err and "line 3" in err and "Traceback" not in err, err
        assert main(["fmu", "inspect", str(fmu)]) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err, err


def test_an_internal_error_keeps_one_line_and_writes_the_traceback_to_run_log(tmp_path):
    """An algorithm/unit bug (here a ZeroDivisionError in a step): status failed, one line naming run.log,
    whose traceback names the failing code; the partial results stay."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from test_run_fakes import fake_units

    from cosim.run import LOG_FILE, run_scenario

    sc = scenario_from_dict({"master": {"end_time_s": 0.5}, "road": {"type": "flat"},
                             "events": [{"time_s": 0, "mode": "road"}]})
    units = fake_units(sc)
    step = units["chassis"].step

    def broken(t, h):
        if t > 0.2:
            return 1 / 0
        return step(t, h)

    units["chassis"].step = broken
    s = run_scenario(sc, tmp_path / "o", units=units, plots=False)
    assert s.status == "failed" and "\n" not in s.message
    assert "internal error: ZeroDivisionError" in s.message and str(tmp_path / "o" / LOG_FILE) in s.message
    log = (tmp_path / "o" / LOG_FILE).read_text()
    assert "Traceback" in log and "ZeroDivisionError" in log and "in broken" in log
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["files"]["log"] == LOG_FILE
