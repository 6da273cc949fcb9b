"""The base of every YAML spec model (scenario sections, unit types, algorithms).

:class:`SpecModel`: frozen pydantic model, unknown keys refused (``extra="forbid"``),
fields by name or alias, and numbers strict where YAML is loose: NaN and infinities are
refused in every float field (``.inf`` is never a valid time, speed or gain here), and
``true``/``false`` are not numbers (pydantic would read ``speed_kmh: true`` as 1.0).
Algorithms and unit types declare their spec on this base (cosim.algorithms.registry,
cosim.units.registry), so the scenario schema is built from theirs.
"""
from __future__ import annotations

import types
import typing
from functools import lru_cache
from typing import Any, Union

from pydantic import BaseModel, ConfigDict, model_validator

__all__ = ["SpecModel", "BooleanNotNumber", "is_number_annotation"]


@lru_cache(maxsize=None)
def is_number_annotation(tp: Any) -> bool:
    """Whether an annotation takes numbers but not booleans (int, float, their Optional,
    tuples and lists of them)."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return is_number_annotation(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return bool(args) and all(is_number_annotation(a) for a in args)
    if origin in (tuple, list):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        return bool(args) and all(is_number_annotation(a) for a in args)
    return tp in (int, float)


class BooleanNotNumber:
    """A YAML true/false written where a number belongs: pydantic then refuses it at its field."""

    __slots__ = ("value",)

    def __init__(self, value: bool) -> None:
        self.value = value

    def __repr__(self) -> str:
        return "true" if self.value else "false"


def _mark(v: Any) -> Any:
    if isinstance(v, bool):
        return BooleanNotNumber(v)
    if isinstance(v, (list, tuple)) and any(isinstance(x, bool) for x in v):
        return type(v)(BooleanNotNumber(x) if isinstance(x, bool) else x for x in v)
    return v


class SpecModel(BaseModel):
    """Frozen, extra='forbid', finite numbers, no booleans as numbers (module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_boolean_numbers(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out = None
        for name, f in cls.model_fields.items():
            if not is_number_annotation(f.annotation):
                continue
            for key in (name, f.alias):
                if key is not None and key in data:
                    v = _mark(data[key])
                    if v is not data[key]:
                        out = dict(data) if out is None else out
                        out[key] = v
        return data if out is None else out
