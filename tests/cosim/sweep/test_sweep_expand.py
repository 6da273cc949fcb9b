"""Sweep files and their expansion: grid and list, dotted paths, bad paths rejected
with the valid choices. Checked against hand-written expectations of the file's values."""
from __future__ import annotations

import pytest
import yaml

from cosim.errors import ScenarioError
from cosim.sweep import expand, expand_file, get_path, parse_sweep
from fake_runners import base_scenario

D = "units.hydraulics.parameters.pipe_diameter"
LEN = "units.hydraulics.parameters.pipe_length"
GCL = "units.hydraulics.parameters.gas_chamber_length"


def _spec(body: dict):
    return parse_sweep(yaml.safe_dump(body, sort_keys=False), where="s.yaml")


def test_grid_is_the_cartesian_product_per_base_last_path_fastest():
    spec = _spec({"scenarios": {"trapezoid": "t.yaml", "step": "s.yaml"},
                  "set": {GCL: 0.04},
                  "grid": {D: [0.0015, 0.006], LEN: [0.1, 1.0, 2.0]}})
    bases = {"trapezoid": base_scenario(), "step": base_scenario()}
    cases = expand(spec, bases)
    expected = [(s, d, l) for s in ("trapezoid", "step") for d in (0.0015, 0.006) for l in (0.1, 1.0, 2.0)]
    assert [(c.scenario, c.values[D], c.values[LEN]) for c in cases] == expected
    for c, (_, d, l) in zip(cases, expected):
        p = c.data["units"]["hydraulics"]["parameters"]
        assert (p["pipe_diameter"], p["pipe_length"], p["gas_chamber_length"]) == (d, l, 0.04)
        assert c.data["master"] == {"end_time_s": 20.0, "macro_step_s": 0.001}  # untouched fields stay
    assert bases["trapezoid"] == base_scenario()  # the base is not modified
    assert len({c.case_id for c in cases}) == 12
    assert cases[0].case_id == "trapezoid__pipe_diameter=0.0015__pipe_length=0.1"


def test_list_of_cases_keeps_order_and_values():
    spec = _spec({"scenarios": {"a": "a.yaml"},
                  "cases": [{D: 0.003, GCL: 0.05}, {D: 0.012, GCL: 0.11}]})
    cases = expand(spec, {"a": base_scenario()})
    got = [(get_path(c.data, D), get_path(c.data, GCL)) for c in cases]
    assert got == [(0.003, 0.05), (0.012, 0.11)]
    assert spec.swept_paths() == [D, GCL]


def test_list_index_segments_address_list_items():
    base = base_scenario()
    base["events"] = [{"t": 1.0, "valve": "a"}, {"t": 2.0, "valve": "b"}]
    spec = _spec({"scenarios": {"a": "a.yaml"}, "grid": {"events.1.t": [3.0, 4.0]}})
    cases = expand(spec, {"a": base})
    assert [c.data["events"][1]["t"] for c in cases] == [3.0, 4.0]
    assert all(c.data["events"][0]["t"] == 1.0 for c in cases)


@pytest.mark.parametrize(
    ("path", "fragments"),
    [
        ("units.hydraulics.parameters.pipe_diamter", ["'pipe_diamter'", "gas_chamber_length", "pipe_diameter", "pipe_length"]),
        ("units.hydrolics.parameters.pipe_diameter", ["'hydrolics'", "valid choices there: hydraulics, chassis"]),
        ("untis.hydraulics", ["the scenario top level", "units, road, master"]),
        ("master.end_time_s.x", ["is a value (20.0)"]),
    ],
)
def test_bad_paths_are_rejected_with_the_valid_choices(path, fragments):
    spec = _spec({"scenarios": {"trapezoid": "t.yaml"}, "grid": {path: [1.0]}})
    with pytest.raises(ScenarioError) as info:
        expand(spec, {"trapezoid": base_scenario()}, where="s.yaml")
    (problem,) = info.value.problems
    assert problem.location == f"grid.{path}"
    assert "trapezoid" in problem.message
    for frag in fragments:
        assert frag in problem.message
    assert str(info.value).startswith("s.yaml: 1 problem")


def test_bad_index_and_bad_set_path_both_reported():
    base = base_scenario()
    base["events"] = [{"t": 1.0}]
    spec = _spec({"scenarios": {"a": "a.yaml"}, "set": {"road.hieght": 0.2}, "grid": {"events.3.t": [1.0]}})
    with pytest.raises(ScenarioError) as info:
        expand(spec, {"a": base})
    locs = {p.location: p.message for p in info.value.problems}
    assert set(locs) == {"set.road.hieght", "grid.events.3.t"}
    assert "valid choices there: type" in locs["set.road.hieght"]
    assert "index 0..0" in locs["grid.events.3.t"]


def test_a_path_through_a_list_an_earlier_set_value_made_is_reported():
    """`set: {units: []}` replaces the units by a list; a grid path under units.hydraulics
    then has no list index to address: a located problem (found by the sweep fuzzer, which
    got a raw int() ValueError), once for the grid path, not per case."""
    spec = _spec({"scenarios": {"a": "a.yaml"}, "set": {"units": []}, "grid": {D: [0.003, 0.006]}})
    with pytest.raises(ScenarioError) as info:
        expand(spec, {"a": base_scenario()}, where="s.yaml")
    (problem,) = info.value.problems
    assert problem.location == f"grid.{D}"
    assert "after set" in problem.message and "units is a list of 0" in problem.message


def test_known_keys_hook_admits_a_parameter_the_base_leaves_at_default():
    def known(base, parent):
        return ["lugre_sigma0"] if parent[-1:] == ("parameters",) else []

    ok = _spec({"scenarios": {"a": "a.yaml"}, "grid": {"units.hydraulics.parameters.lugre_sigma0": [1e6, 5e6]}})
    cases = expand(ok, {"a": base_scenario()}, known_keys=known)
    assert [c.data["units"]["hydraulics"]["parameters"]["lugre_sigma0"] for c in cases] == [1e6, 5e6]
    bad = _spec({"scenarios": {"a": "a.yaml"}, "grid": {"units.hydraulics.parameters.lugre_sigma": [1e6]}})
    with pytest.raises(ScenarioError) as info:
        expand(bad, {"a": base_scenario()}, known_keys=known)
    assert "lugre_sigma0" in info.value.problems[0].message  # the hook's names are among the choices


@pytest.mark.parametrize(
    ("text", "location", "fragment", "line"),
    [
        ("scenarios: {a: a.yaml}\ngrid: {x.y: [1]}\ngird: 3\n", "gird", "valid fields: description, scenarios", 3),
        ("scenarios: {a: a.yaml}\ngrid: {x.y: [1]}\ncases: [{x.y: 1}]\n", "", "exactly one of 'grid'", None),
        ("scenarios: {a: a.yaml}\ngrid:\n  x.y: []\n", "grid", "empty list", 2),
        ("scenarios: {a: a.yaml}\ngrid: {x..y: [1]}\n", "grid", "not a dotted path", 2),
        ("grid: {x.y: [1]}\n", "scenarios", "Field required", None),
        ("scenarios: {a: a.yaml}\ncases: [{x.y: 1}, {x.z: 2}]\n", "cases", "must set the same paths", 2),
        ("scenarios: {a: a.yaml}\nset: {x.y: 1}\ngrid: {x.y: [1, 2]}\n", "", "both set and swept", None),
        ("scenarios: [a.yaml]\ngrid: {x.y: [1]}\n", "scenarios", "valid dictionary", 1),
    ],
)
def test_sweep_file_errors_are_located(text, location, fragment, line):
    with pytest.raises(ScenarioError) as info:
        parse_sweep(text, where="bad.yaml")
    probs = info.value.problems
    match = [p for p in probs if p.location == location and fragment in p.message]
    assert match, probs
    if line is not None:
        assert match[0].line == line


def test_malformed_yaml_names_the_line():
    with pytest.raises(ScenarioError) as info:
        parse_sweep("scenarios: {a: a.yaml\ngrid: [\n", where="bad.yaml")
    assert info.value.problems[0].line is not None
    assert "not valid YAML" in info.value.problems[0].message


def test_expand_file_resolves_bases_relative_to_the_sweep_file(tmp_path):
    (tmp_path / "scen").mkdir()
    (tmp_path / "scen" / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
    (tmp_path / "sweeps").mkdir()
    sweep = tmp_path / "sweeps" / "d.yaml"
    sweep.write_text(yaml.safe_dump({"scenarios": {"t": "../scen/base.yaml"}, "grid": {D: [0.003, 0.006]}}))
    spec, cases = expand_file(sweep)
    assert [c.source for c in cases] == [(tmp_path / "scen" / "base.yaml").resolve()] * 2
    missing = tmp_path / "sweeps" / "m.yaml"
    missing.write_text(yaml.safe_dump({"scenarios": {"t": "../scen/nope.yaml"}, "grid": {D: [0.003]}}))
    with pytest.raises(ScenarioError) as info:
        expand_file(missing)
    assert info.value.problems[0].location == "scenarios.t"


def test_fake_base_is_a_valid_scenario():
    """The stand-in base of the sweep tests is a scenario the schema accepts, so the paths
    those tests sweep and assert on are real ones, not made-up names."""
    from cosim.scenario import scenario_from_dict

    sc = scenario_from_dict(base_scenario())
    assert sc.master.end_time_s == base_scenario()["master"]["end_time_s"]
    assert sc.units.hydraulics.parameters["pipe_diameter"] == 0.0075
