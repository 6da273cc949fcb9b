"""Connection validation: each error names both ends and says what would be valid."""
from __future__ import annotations

import pytest

from cosim.connections import Connection, connect, validate_connections
from cosim.errors import ConnectionError
from cosim.units.base import VariableInfo as V

UNITS = {
    "chassis": {
        **{f"cylinder[{i}].displacement": V(f"cylinder[{i}].displacement", "output", "Real", "m") for i in range(1, 7)},
        **{f"cylinder[{i}].velocity": V(f"cylinder[{i}].velocity", "output", "Real", "m/s") for i in range(1, 7)},
        **{f"cylinder[{i}].force": V(f"cylinder[{i}].force", "input", "Real", "N") for i in range(1, 7)},
        "hull.z": V("hull.z", "output", "Real", "m"),
    },
    "hydraulics": {
        **{f"cylinder[{i}].displacement": V(f"cylinder[{i}].displacement", "input", "Real", "m") for i in range(1, 7)},
        **{f"cylinder[{i}].velocity": V(f"cylinder[{i}].velocity", "input", "Real", "m/s") for i in range(1, 7)},
        **{f"cylinder[{i}].force": V(f"cylinder[{i}].force", "output", "Real", "N") for i in range(1, 7)},
        "force_kn": V("force_kn", "output", "Real", "kN"),
        "valve_a.command": V("valve_a.command", "input", "Boolean", None),
        "cylinder[1].end_stop": V("cylinder[1].end_stop", "output", "Integer", None),
        "pipe_diameter": V("pipe_diameter", "parameter", "Real", "m"),
    },
}


def test_index_pattern_gives_six_connections():
    conns = connect("hydraulics.cylinder[{i}].force", "chassis.cylinder[{i}].force", index={"i": range(1, 7)})
    assert [c.target for c in conns] == [f"chassis.cylinder[{i}].force" for i in range(1, 7)]
    assert validate_connections(conns, UNITS) == conns


def test_unknown_variable_suggests_closest():
    with pytest.raises(ConnectionError) as e:
        validate_connections(connect("hydraulics.cylinder[1].forc", "chassis.cylinder[1].force"), UNITS)
    msg = str(e.value)
    assert "hydraulics.cylinder[1].forc" in msg and "chassis.cylinder[1].force" in msg
    assert "closest: cylinder[1].force" in msg


def test_unknown_unit_suggests_closest():
    with pytest.raises(ConnectionError, match="unit 'hydraulic' does not exist; closest: hydraulics"):
        validate_connections(connect("hydraulic.cylinder[1].force", "chassis.cylinder[1].force"), UNITS)


def test_two_drivers_on_one_input_names_both():
    conns = connect("hydraulics.cylinder[1].force", "chassis.cylinder[1].force") + connect(
        "hydraulics.cylinder[2].force", "chassis.cylinder[1].force"
    )
    with pytest.raises(ConnectionError) as e:
        validate_connections(conns, UNITS)
    msg = str(e.value)
    assert "two drivers" in msg and "hydraulics.cylinder[1].force" in msg and "hydraulics.cylinder[2].force" in msg


@pytest.mark.parametrize(
    "src,dst,what",
    [
        ("chassis.cylinder[1].force", "hydraulics.cylinder[1].force", "not an output"),
        ("hydraulics.cylinder[1].force", "chassis.hull.z", "not an input"),
        ("chassis.hull.z", "hydraulics.pipe_diameter", "parameter, not an input"),
    ],
)
def test_wrong_causality(src, dst, what):
    with pytest.raises(ConnectionError) as e:
        validate_connections(connect(src, dst), UNITS)
    assert what in str(e.value) and src in str(e.value) and dst in str(e.value)


def test_unit_mismatch_needs_gain():
    with pytest.raises(ConnectionError) as e:
        validate_connections(connect("hydraulics.force_kn", "chassis.cylinder[1].force"), UNITS)
    msg = str(e.value)
    assert "unit mismatch" in msg and "'kN'" in msg and "'N'" in msg and "hydraulics.force_kn" in msg
    ok = connect("hydraulics.force_kn", "chassis.cylinder[1].force", gain=1000.0)
    assert validate_connections(ok, UNITS) == ok


def test_type_mismatch_and_integer_to_real_allowed():
    with pytest.raises(ConnectionError, match="type mismatch"):
        validate_connections(connect("chassis.hull.z", "hydraulics.valve_a.command"), UNITS)
    validate_connections(connect("hydraulics.cylinder[1].end_stop", "chassis.cylinder[2].force", gain=1.0), {
        **UNITS,
        "chassis": {**UNITS["chassis"], "cylinder[2].force": V("cylinder[2].force", "input", "Real", None)},
    })


def test_pattern_onto_one_target_is_refused():
    with pytest.raises(ConnectionError, match="several sources onto one input"):
        connect("hydraulics.cylinder[{i}].force", "chassis.cylinder[1].force", index={"i": [1, 2]})


def test_malformed_reference():
    with pytest.raises(ConnectionError, match="not 'unit.variable'"):
        validate_connections([Connection("hydraulics", "chassis.cylinder[1].force")], UNITS)


def test_non_finite_gain_is_refused():
    with pytest.raises(ConnectionError, match="finite"):
        validate_connections(connect("hydraulics.force_kn", "chassis.cylinder[1].force", gain=float("inf")), UNITS)
