"""Scenario schema and loading: every problem located, paths relative to the file.

Checks against: the YAML text written in each test (line numbers counted from it), the
valve table of domain-notes section 3 (restated here as sets of open valves), the FMU
variable names of docs/architecture.md, and jsonschema's own meta-schema.
"""
from __future__ import annotations

import json
import os
import textwrap
from pathlib import Path

import jsonschema
import pytest
import yaml

from cosim.errors import ScenarioError
from cosim.scenario import (
    MODE_VALVES,
    _Loader,
    Scenario,
    VariableDesc,
    check_scenario,
    expand_connections,
    expand_outputs,
    expand_pattern,
    load_scenario,
    scenario_from_dict,
    scenario_json_schema,
)

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SHIPPED = ["trapezoid.yaml", "step.yaml", "rail.yaml", "mode-switch.yaml"]

MINIMAL = """\
master:
  macro_step_s: 1.0e-3
  end_time_s: 1.0
road:
  type: trapezoid
"""


def dd(text: str) -> str:
    return textwrap.dedent(text)


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text), encoding="utf-8")
    return p


def problems_of(path: Path) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    return info.value


def fake_variables() -> dict[str, dict[str, VariableDesc]]:
    """Variables as docs/architecture.md lists them (hydraulic FMU, chassis outputs)."""
    hyd: dict[str, VariableDesc] = {}
    chs: dict[str, VariableDesc] = {}
    for i in range(1, 7):
        for v in ("displacement", "velocity"):
            hyd[f"cylinder[{i}].{v}"] = VariableDesc("input")
            chs[f"cylinder[{i}].{v}"] = VariableDesc("output")
        for v in ("force", "p_gas", "p_oil", "oil_flow"):
            hyd[f"cylinder[{i}].{v}"] = VariableDesc("output")
        hyd[f"cylinder[{i}].end_stop"] = VariableDesc("output", "Integer")
        chs[f"cylinder[{i}].force"] = VariableDesc("input")
        chs[f"wheel[{i}].contact_force"] = VariableDesc("output")
    for v in ("displacement", "velocity"):
        hyd[f"tension.{v}"] = VariableDesc("input")
        chs[f"tension.{v}"] = VariableDesc("output")
    hyd["tension.force"] = VariableDesc("output")
    chs["tension.force"] = VariableDesc("input")
    for v in ("a", "b", "c", "d"):
        hyd[f"valve_{v}.command"] = VariableDesc("input", "Boolean")
    hyd["pump.command"] = VariableDesc("input", "Boolean")
    for v in ("oil.volume_total", "tension.pressure", "accumulator_a.pressure", "accumulator_b.pressure",
              "line.pressure", "pump.pressure"):
        hyd[v] = VariableDesc("output")
    for p in ("pipe_diameter", "pipe_length", "gas_chamber_length"):
        hyd[p] = VariableDesc("parameter")
    for v in ("x", "vx", "z", "vz", "az", "pitch", "pitch_rate", "pitch_acc"):
        chs[f"hull.{v}"] = VariableDesc("output")
    chs["track.tension"] = VariableDesc("output")
    return {"hydraulics": hyd, "chassis": chs}


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenarios_validate(name: str) -> None:
    """Each shipped file loads, passes the reference check, and obeys the JSON Schema."""
    sc = load_scenario(SCENARIOS / name)
    check_scenario(sc, fake_variables())
    data = yaml.load((SCENARIOS / name).read_text(), Loader=_Loader)  # the loader the scenario layer uses
    jsonschema.validate(data, scenario_json_schema())


def test_per_cylinder_file_obeys_the_json_schema_and_names_seven_units() -> None:
    """The per-cylinder case: six instances of one FMU entry and the chassis; the editors' JSON Schema accepts it."""
    sc = load_scenario(SCENARIOS / "per-cylinder.yaml")
    assert sc.unit_names() == [f"strut{i}" for i in range(1, 7)] + ["chassis"]
    assert sc.stepping_order()[0] == "chassis" and sc.chassis_names() == ["chassis"]
    data = yaml.load((SCENARIOS / "per-cylinder.yaml").read_text(), Loader=_Loader)
    jsonschema.validate(data, scenario_json_schema())


def test_trapezoid_is_the_papers_case() -> None:
    """Paper 5.2: 176 mm trapezoid at 1 km/h; ride-study nominal d = 6 mm, l = 0.5 m, L = 85 mm."""
    sc = load_scenario(SCENARIOS / "trapezoid.yaml")
    assert sc.road.type == "trapezoid" and sc.road.height_m == pytest.approx(0.176)
    assert sc.speed_kmh == pytest.approx(1.0)
    p = sc.units.hydraulics.parameters
    assert (p["pipe_diameter"], p["pipe_length"], p["gas_chamber_length"]) == pytest.approx((0.006, 0.5, 0.085))


def test_json_schema_is_valid_and_rejects_unknown_fields() -> None:
    schema = scenario_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    json.dumps(schema)
    bad = {"master": {"end_time_s": 1, "macro_step": 1e-3}, "road": {"type": "step"}}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    jsonschema.validate({"master": {"end_time_s": 1, "algorithm": "iterative"}, "road": {"type": "step"}}, schema)


def test_minimal_file_gets_defaults(tmp_path: Path) -> None:
    sc = load_scenario(write(tmp_path, MINIMAL))
    assert sc.connections == ["default"]
    assert sc.units.hydraulics.path == "builtin"
    assert sc.master.algorithm.type == "jacobi"
    assert sc.master.n_steps == 1000
    assert sc.display_name == "s"


def test_malformed_yaml_names_file_and_line(tmp_path: Path) -> None:
    p = write(tmp_path, """\
        master:
          macro_step_s: 1.0e-3
          end_time_s: [1.0
        road: {type: step}
        """)
    err = problems_of(p)
    assert str(p) in str(err)
    assert "malformed YAML" in str(err)
    assert err.problems[0].line in (3, 4)
    assert err.exit_code == 2


def test_every_problem_is_reported_with_its_line(tmp_path: Path) -> None:
    p = write(tmp_path, """\
        units:
          chassis:
            type: pybullet
            trak: chain
        master:
          algorithm: {type: iterative, rel_tol: -1}
          macro_step_s: -1.0e-3
          end_time_s: 2
          extrapolation: cubic
        road:
          type: trapezoid
          height_m: abc
        events:
          - {time_s: 0, mode: fly}
          - {time_s: 1}
        """)
    err = problems_of(p)
    by_line = {pr.line: pr for pr in err.problems}
    assert set(by_line) == {4, 6, 7, 9, 12, 14, 15}, err
    assert "did you mean 'track'" in by_line[4].message
    assert by_line[6].location == "master.algorithm.rel_tol"
    assert "greater than 0" in by_line[7].message and by_line[7].location == "master.macro_step_s"
    assert "'constant', 'linear' or 'quadratic'" in by_line[9].message
    assert by_line[12].location == "road.height_m"
    assert "road" in by_line[14].message and "lift" in by_line[14].message
    assert "exactly one of 'mode' or 'set'" in by_line[15].message
    assert f"{len(err.problems)} problem(s)" in str(err)


def test_missing_section_and_bad_algorithm(tmp_path: Path) -> None:
    p = write(tmp_path, """\
        master:
          algorithm: runge-kutta
          end_time_s: 1
        """)
    err = problems_of(p)
    msgs = {pr.location: pr for pr in err.problems}
    assert "road" in msgs and "required" in msgs["road"].message
    assert msgs["master.algorithm"].line == 2
    assert "jacobi, gauss-seidel, iterative" in msgs["master.algorithm"].message


def test_duplicate_keys_are_problems(tmp_path: Path) -> None:
    p = write(tmp_path, MINIMAL + "road:\n  type: step\n")
    err = problems_of(p)
    assert any("duplicate key" in pr.message and pr.line == 6 for pr in err.problems)


def test_step_longer_than_run_and_backwards_span(tmp_path: Path) -> None:
    p = write(tmp_path, """\
        master: {macro_step_s: 2.0, end_time_s: 1.0}
        road: {type: flat}
        """)
    assert "longer than the run" in str(problems_of(p))
    p = write(tmp_path, """\
        master: {start_time_s: 3.0, end_time_s: 1.0}
        road: {type: flat}
        """)
    assert "must be after start_time_s" in str(problems_of(p))


def test_fmu_path_is_relative_to_the_yaml_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    d = tmp_path / "cases"
    d.mkdir()
    p = write(d, MINIMAL + dd("units:\n  hydraulics: {path: ../fmus/h.fmu}\n"))
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scenario(os.path.relpath(p, elsewhere))
    assert sc.units.hydraulics.path == (tmp_path / "fmus" / "h.fmu").resolve()


def test_index_patterns() -> None:
    assert expand_pattern("a[1..3].b") == ["a[1].b", "a[2].b", "a[3].b"]
    assert expand_pattern("w[2,5].f") == ["w[2].f", "w[5].f"]
    assert expand_pattern("c[4].x") == ["c[4].x"]
    assert expand_pattern("m[1..2].n[1..2]") == ["m[1].n[1]", "m[1].n[2]", "m[2].n[1]", "m[2].n[2]"]
    with pytest.raises(ValueError):
        expand_pattern("a[3..1]")
    with pytest.raises(ValueError):
        expand_pattern("a[i].b")


def test_default_connections_are_the_papers_interface() -> None:
    """Paper 5.2 / architecture: every FMU kinematic input and every chassis force input driven once."""
    sc = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"}})
    conns = expand_connections(sc, fake_variables())
    targets = [t for _, t, *_ in conns]
    assert len(targets) == len(set(targets))
    want = {f"hydraulics.cylinder[{i}].{v}" for i in range(1, 7) for v in ("displacement", "velocity")}
    want |= {"hydraulics.tension.displacement", "hydraulics.tension.velocity", "chassis.tension.force"}
    want |= {f"chassis.cylinder[{i}].force" for i in range(1, 7)}
    assert set(targets) == want
    for s, t, g, o, _ in conns:  # same variable on both sides, same sign convention
        assert s.split(".", 1)[1] == t.split(".", 1)[1] and (g, o) == (1.0, 0.0)


def test_mode_table_matches_domain_notes() -> None:
    """Domain notes 3: road opens B; lift A, C; hold wheels C; hold tension none."""
    open_sets = {"road": {"b"}, "lift": {"a", "c"}, "hold_wheels": {"c"}, "hold_tension": set(), "hold": set()}
    for mode, want in open_sets.items():
        got = {k[6] for k, v in MODE_VALVES[mode].items() if k.startswith("valve_") and v}
        assert got == want, mode
    assert MODE_VALVES["lift"]["pump.command"] and not MODE_VALVES["road"]["pump.command"]


def test_unknown_connection_variable_located_with_closest_match(tmp_path: Path) -> None:
    p = write(tmp_path, MINIMAL + dd("""\
        connections:
          - default
          - from: chassis.hull.az
            to: hydraulics.cylinder[1].forse
          - from: hydraulics.cylinder[1..6].p_gass
            to: chassis.wheel[1..6].contact_force
        units:
          hydraulics:
            parameters: {pipe_diametre: 0.006}
        outputs:
          variables: [chassis.hull.*, chassis.hul.q*, hydraulics.nothing]
        events:
          - {time_s: 1.0, set: {hydraulics.valve_e.command: true}}
        """))
    sc = load_scenario(p)
    with pytest.raises(ScenarioError) as info:
        check_scenario(sc, fake_variables())
    probs = info.value.problems
    lines = {pr.line for pr in probs}
    assert {9, 10, 11, 14, 16, 18} <= lines, probs
    text = str(info.value)
    assert "cylinder[1].forse" in text and "closest: cylinder[1].force" in text
    assert "p_gass" in text and "cylinder[1].p_gas" in text
    assert "contact_force is an output" in text
    assert "pipe_diametre" in text and "pipe_diameter" in text
    assert "valve_e.command" in text
    assert "hydraulics.nothing" in text and "chassis.hul.q*" in text
    assert str(p) in text


def test_two_drivers_of_one_input(tmp_path: Path) -> None:
    """Two written connections into one input are refused (both named); a written one replaces the default's."""
    p = write(tmp_path, MINIMAL + dd("""\
        connections:
          - {from: chassis.hull.x, to: hydraulics.tension.displacement}
          - {from: chassis.hull.z, to: hydraulics.tension.displacement}
        """))
    with pytest.raises(ScenarioError) as info:
        check_scenario(load_scenario(p), fake_variables())
    pr = [p for p in info.value.problems if "one driver per input" in p.message]
    assert len(pr) == 1 and pr[0].line == 8 and "connections[0]" in pr[0].message and "chassis.hull.x" in pr[0].message
    p = write(tmp_path, MINIMAL + dd("""\
        connections:
          - default
          - {from: chassis.hull.z, to: hydraulics.tension.displacement}
        events: [{time_s: 0, mode: road}]
        """))
    conns = check_scenario(load_scenario(p), fake_variables()).connections
    drivers = [s for s, t, *_ in conns if t == "hydraulics.tension.displacement"]
    assert drivers == ["chassis.hull.z"]


def test_outputs_expand_globs_against_variables() -> None:
    sc = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"},
                             "outputs": {"variables": ["chassis.hull.pitch*", "hydraulics.cylinder[1..2].force"]}})
    assert expand_outputs(sc, fake_variables()) == [
        "chassis.hull.pitch", "chassis.hull.pitch_rate", "chassis.hull.pitch_acc",
        "hydraulics.cylinder[1].force", "hydraulics.cylinder[2].force"]


def test_with_overrides_revalidates() -> None:
    sc = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"}})
    s2 = sc.with_overrides({"master.macro_step_s": 1e-2, "master.algorithm": "iterative"})
    assert s2.master.macro_step_s == 1e-2 and s2.master.algorithm.type == "iterative"
    assert sc.master.macro_step_s == 1e-3  # frozen original untouched
    with pytest.raises(ScenarioError, match="greater than 0"):
        sc.with_overrides({"master.macro_step_s": -1.0})


def test_chassis_parameters_are_checked_by_the_chassis_model(tmp_path: Path) -> None:
    p = write(tmp_path, MINIMAL + dd("""\
        units:
          chassis:
            parameters:
              hull_mass_kg: -5
              hull_colour: red
              speed_m_per_s: 3
        """))
    err = problems_of(p)
    lines = {pr.line for pr in err.problems}
    assert {9, 10} <= lines, err
    assert "hull_colour" in str(err)


def test_scenario_models_forbid_extra_everywhere() -> None:
    """Every model in the schema forbids unknown keys (the brief's extra='forbid')."""
    defs = scenario_json_schema()["$defs"]
    for name, d in defs.items():
        if d.get("type") == "object" and "properties" in d:
            assert d.get("additionalProperties") is False, name
    assert Scenario.model_config["extra"] == "forbid"


def test_macro_step_must_be_a_multiple_of_the_chassis_step(tmp_path: Path) -> None:
    """The chassis advances in whole physics steps (chassis API): 1.5 ms on 1 ms is refused at the step's line."""
    p = write(tmp_path, """\
        master:
          end_time_s: 1
          macro_step_s: 1.5e-3
        road: {type: flat}
        """)
    err = problems_of(p)
    assert err.problems[0].line == 3 and err.problems[0].location == "master.macro_step_s"
    assert "whole multiple" in err.problems[0].message
    p = write(tmp_path, """\
        master: {end_time_s: 1, macro_step_s: 1.5e-3}
        road: {type: flat}
        units: {chassis: {parameters: {physics_step_s: 5.0e-4}}}
        """)
    assert load_scenario(p).master.macro_step_s == 1.5e-3


def test_feedthrough_names_units(tmp_path: Path) -> None:
    p = write(tmp_path, """\
        master: {end_time_s: 1, feedthrough: [hydraulics, pump]}
        road: {type: flat}
        """)
    err = problems_of(p)
    assert err.problems[0].line == 1 and "unknown unit 'pump'" in err.problems[0].message
    sc = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"}})
    assert sc.master.feedthrough == "auto"


def test_dotted_overrides_reach_units_by_name(tmp_path: Path) -> None:
    """`--set units.<name>.parameters.X` (sweeps, sensitivity, the CLI) for the paper's names, in a file that
    names them and in one that does not, and for an instance template (strut{i})."""
    sc = load_scenario(SCENARIOS / "trapezoid.yaml").with_overrides({
        "units.hydraulics.parameters.pipe_diameter": 0.008, "units.chassis.parameters.hull_mass_kg": 1300.0,
        "units.chassis.track": "chain"})
    assert sc.units.hydraulics.parameters["pipe_diameter"] == 0.008
    assert sc.units.chassis.parameters.hull_mass_kg == 1300.0 and sc.units["chassis"].track == "chain"
    assert sc.units.hydraulics.parameters["pipe_length"] == 0.5  # the rest of the entry kept
    bare = scenario_from_dict({"master": {"end_time_s": 1}, "road": {"type": "flat"}})
    sc = bare.with_overrides({"units.chassis.parameters.hull_mass_kg": 1100.0})
    assert sc.unit_names() == ["hydraulics", "chassis"] and sc.units.chassis.parameters.hull_mass_kg == 1100.0
    per = load_scenario(SCENARIOS / "per-cylinder.yaml").with_overrides({"units.strut{i}.parameters.damping": 4.0})
    assert [u.spec.parameters["damping"] for u in per.unit_instances()[:6]] == [4.0] * 6
    with pytest.raises(ScenarioError, match="unknown field 'trak'"):
        bare.with_overrides({"units.chassis.trak": "band"})
