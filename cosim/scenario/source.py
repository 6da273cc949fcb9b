"""Where a scenario came from, and pydantic's errors turned into located problems.

:class:`SourceMap`: the file and the YAML line of each key path (a tuple of keys and
list indices, e.g. ``("units", "hydraulics", "path")``). :func:`format_location` writes a
key path as the user reads it (``units.hydraulics.path``, ``events[2].time_s``).
:func:`problems_from_validation` turns a pydantic ValidationError into
:class:`cosim.errors.Problem` s with lines, keeping only what names the user's file
(pydantic's union tags and internal names are dropped), with the valid fields and the
closest one for an unknown key.
"""
from __future__ import annotations

import difflib
import types
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any, Union

from pydantic import BaseModel, RootModel, ValidationError

from cosim.errors import Problem
from cosim.spec import BooleanNotNumber

__all__ = ["SourceMap", "format_location", "problems_from_validation", "located"]


@dataclass
class SourceMap:
    """Where a scenario came from: file and the YAML line of each key path."""

    path: str = "<dict>"
    lines: dict[tuple, int] = field(default_factory=dict)

    def line(self, loc: tuple) -> int | None:
        """Line of the deepest prefix of loc present in the file."""
        for n in range(len(loc), -1, -1):
            if loc[:n] in self.lines:
                return self.lines[loc[:n]]
        return None


def format_location(loc: tuple) -> str:
    """A key path as text: ``units.hydraulics.path``, ``events[2].time_s``."""
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def located(src: SourceMap, loc: tuple, message: str) -> Problem:
    """A Problem at key path loc with its line from src."""
    return Problem(format_location(loc), message, src.line(loc))


def _tag(model: Any) -> Any:
    f = model.model_fields.get("type") if isinstance(model, type) and issubclass(model, BaseModel) else None
    return f.default if f is not None else None


def _children(tp: Any, p: Any) -> list[Any]:
    """The annotations one step p (a key, index or union tag) below annotation tp."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _children(typing.get_args(tp)[0], p)
    if origin in (Union, types.UnionType):
        members = typing.get_args(tp)
        flat = []
        for m in members:
            inner = typing.get_args(m)[0] if typing.get_origin(m) is Annotated else m
            flat.append(inner)
        tagged = [m for m in flat if _tag(m) == p]
        if tagged:
            return tagged
        return [c for m in flat for c in _children(m, p)]
    if origin is dict:
        return [typing.get_args(tp)[1]] if not isinstance(p, int) else []
    if origin in (list, tuple):
        return list(typing.get_args(tp)) if isinstance(p, int) else []
    if isinstance(tp, type) and issubclass(tp, RootModel):
        return _children(tp.model_fields["root"].annotation, p)
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        if _tag(tp) == p:
            return [tp]
        for name, f in tp.model_fields.items():
            if p in (name, f.alias):
                return [f.annotation]
    return []


def _models(tp: Any) -> list[type[BaseModel]]:
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _models(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType):
        return [m for a in typing.get_args(tp) for m in _models(a)]
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return []


def _valid_keys(root: type[BaseModel], loc: tuple) -> list[str] | None:
    """Field names (aliases) allowed at the model that holds loc[-1], or None if unclear."""
    anns: list[Any] = [root]
    for p in loc[:-1]:
        anns = [c for a in anns for c in _children(a, p)]
        if not anns:
            return None
    models = {m for a in anns for m in _models(a)}
    if len(models) != 1:
        return None
    m = models.pop()
    return [f.alias or n for n, f in m.model_fields.items()]


def _file_loc(raw: tuple, data: Any, err_type: str) -> tuple:
    """The part of a pydantic error location that names keys/indices present in data.

    The rest are union tags or pydantic's internal names; a missing or unknown key's
    name (the last element) is kept for the message.
    """
    loc: tuple = ()
    node = data
    for i, p in enumerate(raw):
        if isinstance(node, dict) and p in node:
            loc, node = loc + (p,), node[p]
        elif isinstance(node, (list, tuple)) and isinstance(p, int) and 0 <= p < len(node):
            loc, node = loc + (p,), node[p]
        elif i == len(raw) - 1 and err_type in ("missing", "extra_forbidden"):
            loc = loc + (p,)
    return loc


def problems_from_validation(exc: ValidationError, src: SourceMap, data: Any,
                             root: type[BaseModel]) -> list[Problem]:
    """Every error of exc as a located Problem (see the module docstring); root: the model validated."""
    problems = []
    seen: set[tuple] = set()
    for err in exc.errors(include_url=False):
        raw = tuple(err["loc"])
        loc = _file_loc(raw, data, err["type"])
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        if not raw:  # a whole-scenario check names its field first: "master.macro_step_s = ..."
            head = tuple(msg.split(" ", 1)[0].split("."))
            loc = _file_loc(head, data, "value_error") or loc
        # A list entry of 'default' or a mapping: pydantic reports both union branches.
        if any(isinstance(p, str) and p.startswith("literal['default']") for p in raw) or (
                raw and "ConnectionSpec" in str(raw[-1]) and err["type"] == "model_type"):
            if isinstance(err.get("input"), dict) or loc in seen:
                continue
            seen.add(loc)
            problems.append(Problem(format_location(loc), "each entry is 'default' or a mapping with from, to "
                                    f"(gain, offset, for optional); got {repr(err.get('input'))[:60]}",
                                    src.line(loc)))
            continue
        if err["type"] == "extra_forbidden":
            valid = _valid_keys(root, raw) or []
            close = difflib.get_close_matches(str(raw[-1]), valid, n=1)
            msg = f"unknown field '{raw[-1]}'" + (f" (did you mean '{close[0]}'?)" if close else "")
            if valid:
                msg += f"; valid fields: {', '.join(valid)}"
        elif err["type"] == "missing":
            msg = "required field is missing"
        elif isinstance(err.get("input"), BooleanNotNumber):
            msg = f"a number is needed here, got {err['input']!r} (true/false is not a number)"
        elif err["type"] == "finite_number":
            msg = f"a finite number is needed here, got {err.get('input')!r}"
        elif err["type"] not in ("value_error", "assertion_error") and "input" in err \
                and not isinstance(err["input"], (dict, list)):
            msg += f" (got {repr(err['input'])[:60]})"
        problems.append(Problem(format_location(loc), msg, src.line(loc)))
    return problems
