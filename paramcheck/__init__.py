"""Base of the frozen parameter models (fmus.params, chassis.params): finite numbers inside
each field's declared bounds (gt / ge / lt / le), refused with the field, its valid range
and the value. Without this pydantic passes inf (and NaN where a field has no bound) and
takes true as 1.0, which reached the FMU as fmi2Fatal with no field named.
"""
from __future__ import annotations

import math
import numbers
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationInfo, field_validator
from pydantic_core import PydanticCustomError

__all__ = ["CheckedParameters", "valid_range"]


def valid_range(model: type[BaseModel], name: str) -> tuple[float, bool, float, bool]:
    """(low, low included, high, high included) of a field's declared bounds (inf: none)."""
    lo, lo_in, hi, hi_in = -math.inf, False, math.inf, False
    for meta in model.model_fields[name].metadata:
        for attr, is_low, incl in (("gt", True, False), ("ge", True, True), ("lt", False, False), ("le", False, True)):
            b = getattr(meta, attr, None)
            if b is not None and is_low:
                lo, lo_in = float(b), incl
            elif b is not None:
                hi, hi_in = float(b), incl
    return lo, lo_in, hi, hi_in


def _range_text(lo: float, lo_in: bool, hi: float, hi_in: bool) -> str:
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


class CheckedParameters(BaseModel):
    """Frozen, extra fields forbidden, every number finite and inside its field's bounds."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    @field_validator("*", mode="before")
    @classmethod
    def _finite_in_range(cls, value: Any, info: ValidationInfo) -> Any:
        field = cls.model_fields[info.field_name]
        numeric = field.annotation in (float, int, float | None)
        if not numeric or value is None or isinstance(value, str):
            return value  # pydantic's own checks (types, tuples, literals) apply
        lo, lo_in, hi, hi_in = valid_range(cls, info.field_name)
        unit = (field.json_schema_extra or {}).get("unit", "") if isinstance(field.json_schema_extra, dict) else ""
        where = f"valid: a finite number in {_range_text(lo, lo_in, hi, hi_in)}" + (f" {unit}" if unit else "")
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise PydanticCustomError("number_type", "{msg}", {"msg": f"{value!r} is not a number; {where}"})
        v = float(value)
        inside = math.isfinite(v) and (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)
        if not inside:
            raise PydanticCustomError("out_of_range", "{msg}", {"msg": f"{v:g} is out of range; {where}"})
        return value
