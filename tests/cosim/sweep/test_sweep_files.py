"""The shipped sweeps (scenarios/sweeps/) expand to the paper's grids (section 5.3,
domain-notes section 6) on both barriers, and every case validates as a scenario."""
from __future__ import annotations

from pathlib import Path

import pytest

from cosim.sweep import expand_file, get_path
from cosim.sweep.runner import prepare_cases, scenario_known_keys

SWEEPS = Path(__file__).resolve().parents[3] / "scenarios" / "sweeps"
P = "units.hydraulics.parameters."

# (file, swept parameter, paper values in mm or m, fixed parameters) from the paper's text
PAPER = [
    ("pipe-diameter.yaml", "pipe_diameter", [1.5e-3, 3e-3, 4.5e-3, 6e-3, 7.5e-3, 9e-3, 12e-3],
     {"pipe_length": 0.5, "gas_chamber_length": 85e-3}),
    ("pipe-length.yaml", "pipe_length", [0.1, 0.5, 1.0, 1.5, 2.0],
     {"pipe_diameter": 6e-3, "gas_chamber_length": 85e-3}),
    ("gas-chamber-length.yaml", "gas_chamber_length",
     [40e-3, 50e-3, 60e-3, 70e-3, 80e-3, 85e-3, 90e-3, 100e-3, 110e-3],
     {"pipe_diameter": 6e-3, "pipe_length": 0.5}),
]


@pytest.mark.parametrize(("name", "param", "values", "fixed"), PAPER)
def test_shipped_sweep_matches_the_papers_grid(name, param, values, fixed):
    spec, cases = expand_file(SWEEPS / name, known_keys=scenario_known_keys)
    assert spec.swept_paths() == [P + param]
    cases = prepare_cases(cases, where=name)
    assert sorted({c.scenario for c in cases}) == ["step", "trapezoid"]
    for barrier in ("trapezoid", "step"):
        mine = [c for c in cases if c.scenario == barrier]
        assert [get_path(c.data, P + param) for c in mine] == pytest.approx(values, rel=1e-12)
        assert all(c.data["road"]["type"] == barrier for c in mine)
        for c in mine:
            for k, v in fixed.items():
                assert get_path(c.data, P + k) == pytest.approx(v, rel=1e-12)


def test_a_field_the_base_omits_is_created_when_the_schema_has_it():
    from cosim.errors import ScenarioError
    from cosim.sweep import expand, parse_sweep

    base = {"master": {"end_time_s": 1.0}, "road": {"type": "step"}}  # no units section at all
    spec = parse_sweep("scenarios: {s: s.yaml}\ngrid: {units.hydraulics.parameters.pipe_length: [0.1, 2.0]}\n")
    cases = prepare_cases(expand(spec, {"s": base}, known_keys=scenario_known_keys), where="w")
    assert [get_path(c.data, P + "pipe_length") for c in cases] == [0.1, 2.0]
    bad = parse_sweep("scenarios: {s: s.yaml}\ngrid: {units.hydraulics.parameters.pipe_lenght: [0.1]}\n")
    with pytest.raises(ScenarioError) as info:
        expand(bad, {"s": base}, known_keys=scenario_known_keys)
    msg = info.value.problems[0].message
    assert "pipe_lenght" in msg and "pipe_length" in msg and "gas_chamber_length" in msg  # FMU parameter names offered
