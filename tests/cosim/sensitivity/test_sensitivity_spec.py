"""The study file: bad input is exit 2 naming the file, line and field (and what would be
valid), before anything runs; what a parameter sets; the shipped ranges hold the defaults."""
from __future__ import annotations

import pytest
import yaml

from cosim.errors import ScenarioError
from cosim.sensitivity import parse_spec
from cosim.sensitivity.spec import Linear, Parameter, named_range
from study_files import run_cli, write_study

GOOD = {
    "parameters": {"x1": {"range": [0.0, 1.0], "paths": {"params.x1": {}}}},
    "outputs": {"ride": {}},
    "stages": [{"type": "morris", "name": "screening", "trajectories": 2, "levels": 4}],
}


def _err(text: str) -> str:
    with pytest.raises(ScenarioError) as ei:
        parse_spec(text, where="study.yaml")
    return str(ei.value)


def _yaml(**changes) -> str:
    d = {"scenarios": {"trapezoid": "t.yaml"}, **GOOD, **changes}
    return yaml.safe_dump(d, sort_keys=False)


def test_unknown_fields_bad_ranges_and_levels_are_located():
    text = _yaml(parameters={"x1": {"range": [2.0, 1.0], "paths": {"params.x1": {}}},
                             "x2": {"range": "chassis.no_such", "paths": {"params.x2": {}}},
                             "x3": {"range": [0, 1], "path": "params.x3"}},
                 stages=[{"type": "morris", "name": "s", "trajectories": 500, "levels": 5},
                         {"type": "fast", "name": "t"}])
    msg = _err(text)
    assert msg.startswith("study.yaml: ")
    lines = text.splitlines()
    line_of = {k: i + 1 for i, l in enumerate(lines) for k in ("x1:", "x2:", "x3:", "trajectories:", "levels:")
               if l.strip().startswith(k)}
    assert f"line {line_of['x1:'] + 1}: parameters.x1.range: range [2.0, 1.0]: need finite low < high" in msg
    assert "parameters.x2.range" in msg and "valid: track_pretension_n" in msg
    assert "parameters.x3.path: unknown field; valid fields: description, range, paths, choices" in msg
    assert f"line {line_of['trajectories:']}: stages.0.trajectories" in msg
    assert f"line {line_of['levels:']}: stages.0.levels: levels 5: Morris needs an even number" in msg
    assert "stages.1" in msg and "valid: morris, sobol, fit" in msg


def test_study_level_consistency_is_checked():
    msg = _err(_yaml(parameters={"a": {"range": [0, 1], "paths": {"params.x1": {}}},
                                 "b": {"range": [0, 1], "paths": {"params.x1": {}}}}))
    assert "both set params.x1" in msg
    msg = _err(_yaml(stages=[{"type": "sobol", "name": "v", "samples": 100, "parameters": ["x1"]}]))
    assert "power of 2" in msg
    msg = _err(_yaml(stages=[{"type": "sobol", "name": "v", "samples": 64, "after": "nope", "top": 2}]))
    assert "earlier Morris stage" in msg
    assert "not valid YAML" in _err("scenarios: [unclosed")


def test_a_bad_study_is_exit_2_naming_the_path_and_its_valid_choices(tmp_path, monkeypatch, capsys):
    study = write_study(tmp_path, {**GOOD, "parameters": {"x1": {"range": [0, 1], "paths": {"params.nope": {}}}}})
    assert run_cli(monkeypatch, ["sensitivity", str(study), "--out", str(tmp_path / "o"),
                                 "--runner", "sens_runners:linear_runner"]) == 2
    err = capsys.readouterr().err
    assert "parameters.x1" in err and "no 'nope' under params" in err and "valid choices there: a, b, c, x1" in err
    assert not (tmp_path / "o").exists()  # nothing written
    # the co-simulation runner knows the scenario schema: a chassis field the base leaves at its default is fine,
    # a misspelt one is named with the valid fields
    shipped = tmp_path.parent / "ship"
    shipped.mkdir(exist_ok=True)
    (shipped / "s.yaml").write_text(yaml.safe_dump({
        "scenarios": {"trapezoid": str((__import__("pathlib").Path(__file__).parents[3] / "scenarios" / "trapezoid.yaml"))},
        "parameters": {"p": {"range": "chassis.track_pretension_n"},
                       "q": {"range": [1, 2], "paths": {"units.chassis.parameters.shoe_mas_kg": {}}}},
        "outputs": {"ride": {}}, "stages": [{"type": "morris", "name": "m"}]}))
    assert run_cli(monkeypatch, ["sensitivity", str(shipped / "s.yaml"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "parameters.q" in err and "shoe_mass_kg" in err and "parameters.p" not in err


def test_the_case_limit_is_enforced_before_anything_runs(tmp_path, monkeypatch, capsys):
    study = write_study(tmp_path, {**GOOD, "limits": {"max_cases": 3}})
    assert run_cli(monkeypatch, ["sensitivity", str(study), "--out", str(tmp_path / "o"),
                                 "--runner", "sens_runners:linear_runner"]) == 2
    assert "limits.max_cases = 3" in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_a_parameter_sets_its_paths_by_a_linear_map_or_a_choice():
    wheels = Linear(scale=[2.5, 1.5, 0.5, -0.5, -1.5, -2.5])
    assert wheels.apply(0.56) == pytest.approx([1.40, 0.84, 0.28, -0.28, -0.84, -1.40])
    assert wheels.invert([1.40, 0.84, 0.28, -0.28, -0.84, -1.40]) == pytest.approx(0.56)
    p = Parameter(range=[2000, 6000], paths={"a": {}, "b": {"scale": 1018.59, "offset": 101325.0}})
    assert p.values(3000.0) == {"a": 3000.0, "b": pytest.approx(101325.0 + 3000 * 1018.59)}
    law = Parameter(choices={"clamp": {"c": 5e3}, "none": {"c": -1e9}})
    assert law.bounds() == (0.0, 1.0)
    assert [law.choice(x) for x in (0.0, 1 / 3, 2 / 3, 1.0)] == ["clamp", "clamp", "none", "none"]
    assert law.values(law.x_of("none")) == {"c": -1e9}
    named = Parameter(range="fmus.end_stop_stiffness")
    assert list(named.targets()) == ["units.hydraulics.parameters.end_stop_stiffness"]


def test_every_unstated_range_holds_its_default():
    """The nominal (the project's stated choice) lies inside each range it is varied over."""
    from chassis.params import UNSTATED_RANGES as CR, ChassisParameters
    from cosim.sensitivity.runner import EVALUATION_RANGES
    from fmus.params import UNSTATED_RANGES as FR, CircuitParameters

    cp, fp = ChassisParameters(), CircuitParameters()
    nominal = {"wheel_spacing_m": cp.wheel_x_m[0] - cp.wheel_x_m[1],
               "hull_pitch_inertia_kgm2": cp.pitch_inertia_kgm2}
    for name, (lo, hi, why) in CR.items():
        v = nominal.get(name, getattr(cp, name, None))
        assert lo <= v <= hi and why, name
    for name, (lo, hi, why) in FR.items():
        assert lo <= getattr(fp, name) <= hi and why, name
    for name, (lo, hi, why) in EVALUATION_RANGES.items():
        assert lo < hi and why
    assert named_range("chassis.track_pretension_n")[:2] == (2000.0, 6000.0)


def test_stage_outputs_that_match_nothing_are_refused(tmp_path, monkeypatch, capsys):
    study = write_study(tmp_path, {**GOOD, "stages": [{"type": "morris", "name": "m", "outputs": ["*.bnd.EF"]}]})
    assert run_cli(monkeypatch, ["sensitivity", str(study), "--dry-run", "--runner", "sens_runners:linear_runner"]) == 2
    err = capsys.readouterr().err
    assert "match no output" in err and "trapezoid.base.EF" in err


def test_a_fit_never_overwrites_a_scenario_it_did_not_write(tmp_path):
    from cosim.errors import BadInput
    from cosim.sensitivity import Study, load_spec
    from cosim.sensitivity.execute import write_paper_scenarios

    path = write_study(tmp_path, {**GOOD, "stages": [{"type": "fit", "name": "f", "fit_set": "fs.yaml",
                                                      "write": "paper"}]})
    (tmp_path / "fs.yaml").write_text("statements: [d15_trapezoid]\n")
    study = Study(load_spec(path), path, runner_name="x")
    st = study.spec.stages[0]
    (tmp_path / "paper").mkdir()
    mine = tmp_path / "paper" / "trapezoid.yaml"
    mine.write_text("name: my own\n")
    with pytest.raises(BadInput, match="was not written by a fit"):
        write_paper_scenarios(study, st, {"x1": 0.5}, ["d15_trapezoid"])
    assert mine.read_text() == "name: my own\n"
    mine.unlink()
    written = write_paper_scenarios(study, st, {"x1": 0.25}, ["d15_trapezoid"])
    assert yaml.safe_load(written[0].read_text())["params"]["x1"] == 0.25
    assert write_paper_scenarios(study, st, {"x1": 0.75}, ["d15_trapezoid"])  # its own earlier fit: replaced
    assert yaml.safe_load(mine.read_text())["params"]["x1"] == 0.75


def test_the_shipped_study_reads_its_numbers_as_yaml_1_2():
    """`-1.0e9` (no '+' in the exponent) is a number in a study file as in a scenario (YAML
    1.2); PyYAML's default 1.1 resolver would hand the FMU the string '-1.0e9'."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "scenarios" / "sensitivity" / "unstated.yaml").read_text()
    assert "-1.0e9" in text
    spec = parse_spec(text, where="unstated.yaml")
    law = spec.parameters["cavitation"]
    assert law.values(law.x_of("none")) == {"units.hydraulics.parameters.cavitation_pressure": -1.0e9}
