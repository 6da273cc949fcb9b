"""Parameter validation of both frozen parameter models (fmus.params, chassis.params).

Checked against each model's JSON schema (the bounds a user or the FMU manifest sees):
every number must be finite and inside them; a refusal names the field and the range.
"""
from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from chassis.params import ChassisParameters
from fmus.params import CircuitParameters

MODELS = [CircuitParameters, ChassisParameters]


def _numeric_fields(model):
    """(name, schema) of every plain number field (floats, ints, optional floats)."""
    props = model.model_json_schema()["properties"]
    out = []
    for name, sch in props.items():
        types = {sch.get("type")} | {a.get("type") for a in sch.get("anyOf", [])}
        if types & {"number", "integer"} and "items" not in sch and "prefixItems" not in sch:
            out.append((name, next((a for a in sch.get("anyOf", []) if a.get("type") in ("number", "integer")), sch)))
    return out


CASES = [(m, n, s) for m in MODELS for n, s in _numeric_fields(m)]


def _refused(model, name, value):
    with pytest.raises(ValidationError) as info:
        model(**{name: value})
    errs = info.value.errors()
    assert [e["loc"] for e in errs] == [(name,)], errs  # the field is named
    return errs[0]["msg"]


@pytest.mark.parametrize(("model", "name", "schema"), CASES, ids=[f"{m.__name__}.{n}" for m, n, _ in CASES])
def test_non_finite_and_out_of_bounds_values_are_refused_with_the_range(model, name, schema):
    for bad in (math.nan, math.inf, -math.inf):
        assert "valid: a finite number in" in _refused(model, name, bad)
    low = schema.get("exclusiveMinimum", schema.get("minimum"))
    high = schema.get("exclusiveMaximum", schema.get("maximum"))
    if low is not None:
        below = low if "exclusiveMinimum" in schema else low - max(1.0, abs(low))
        msg = _refused(model, name, below)
        bracket = "(" if "exclusiveMinimum" in schema else "["
        assert f"in {bracket}{low:g}, " in msg, msg
        if schema.get("type") == "number" and low == 0 and "exclusiveMinimum" in schema:
            assert _refused(model, name, -1e-3)  # negative as well as zero
    if high is not None:
        above = high if "exclusiveMaximum" in schema else high + max(1.0, abs(high))
        assert f"{high:g}{']' if 'maximum' in schema else ')'}" in _refused(model, name, above)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, 0.0, True])
def test_pipe_diameter_refusals_name_field_range_and_unit(bad):
    msg = _refused(CircuitParameters, "pipe_diameter", bad)
    assert msg.endswith("valid: a finite number in (0, inf) m"), msg


def test_defaults_and_ordinary_values_pass():
    """The defaults validate, and values inside the bounds are kept as given."""
    assert CircuitParameters().pipe_diameter == 7.5e-3
    assert CircuitParameters(pipe_diameter=0.003, reynolds_blend=0.5).reynolds_blend == 0.5
    assert ChassisParameters(idler_x_m=-0.3, hull_pitch_inertia_kgm2=None).idler_x_m == -0.3
    with pytest.raises(ValidationError, match="wheel_x_m.5"):  # tuple items: finite too
        ChassisParameters(wheel_x_m=(1.4, 0.84, 0.28, -0.28, -0.84, math.nan))
