"""The sweep file: which base scenarios, which values to set, which to sweep.

A sweep file (YAML) names one or more base scenarios (paths relative to the sweep
file) and the values to vary, each addressed by its dotted path into the scenario
(``units.hydraulics.parameters.pipe_diameter``; integer segments index lists)::

    description: EF against the damping pipe diameter (paper Fig. 12)
    scenarios:                 # name -> base scenario; every case runs on each
      trapezoid: ../trapezoid.yaml
      step: ../step.yaml
    set:                       # applied to every case before the swept values
      units.hydraulics.parameters.pipe_length: 0.5
    grid:                      # cartesian product, last path varies fastest
      units.hydraulics.parameters.pipe_diameter: [0.0015, 0.003, 0.006]
    # or, instead of grid, an explicit list of cases:
    # cases:
    #   - {units.hydraulics.parameters.pipe_diameter: 0.0015}

Values are whatever the scenario field takes, in its units (SI: metres here). The
schema is pydantic with ``extra="forbid"``; every problem is reported with its location
(and line) through :class:`cosim.errors.ScenarioError`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cosim.bounded_yaml import Yaml12Loader, load_bounded, read_text
from cosim.errors import Problem, ScenarioError

__all__ = ["SweepSpec", "dotted_path", "load_sweep", "parse_sweep", "validate_yaml"]


def dotted_path(path: str) -> str:
    """path, if it is a dotted path (segments separated by '.', none empty); else ValueError."""
    parts = path.split(".")
    if not path or any(p == "" for p in parts):
        raise ValueError(f"{path!r} is not a dotted path (segments separated by '.', none empty)")
    return path


class SweepSpec(BaseModel):
    """A parsed sweep file.

    scenarios: base scenario name -> scenario file (relative to the sweep file);
    set: dotted path -> value applied to every case; grid: dotted path -> values
    (cartesian product); cases: explicit list of {dotted path: value}; exactly one
    of grid and cases.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    description: str = Field(default="", description="what the sweep studies")
    scenarios: dict[str, str] = Field(min_length=1, description="name -> base scenario file")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted path -> value, every case")
    grid: dict[str, list[Any]] | None = Field(default=None, description="dotted path -> values")
    cases: list[dict[str, Any]] | None = Field(default=None, description="explicit cases")

    @field_validator("scenarios")
    @classmethod
    def _names(cls, v: dict[str, str]) -> dict[str, str]:
        for name in v:
            if not name or any(c in name for c in "/\\ ") or name.startswith("."):
                raise ValueError(f"scenario name {name!r} must be a plain word (it names result folders)")
        return v

    @field_validator("set")
    @classmethod
    def _set_paths(cls, v: dict[str, Any]) -> dict[str, Any]:
        for p in v:
            dotted_path(p)
        return v

    @field_validator("grid")
    @classmethod
    def _grid_paths(cls, v: dict[str, list[Any]] | None) -> dict[str, list[Any]] | None:
        if v is None:
            return v
        if not v:
            raise ValueError("grid is empty: give at least one dotted path with a list of values")
        for p, values in v.items():
            dotted_path(p)
            if not values:
                raise ValueError(f"{p}: empty list of values")
            if len({repr(x) for x in values}) != len(values):
                raise ValueError(f"{p}: repeated values {values}")
        return v

    @field_validator("cases")
    @classmethod
    def _case_paths(cls, v: list[dict[str, Any]] | None) -> list[dict[str, Any]] | None:
        if v is None:
            return v
        if not v:
            raise ValueError("cases is empty: give at least one case")
        keys = set(v[0])
        for i, case in enumerate(v):
            if not case:
                raise ValueError(f"case {i} is empty")
            for p in case:
                dotted_path(p)
            if set(case) != keys:
                raise ValueError(
                    f"case {i} sets {sorted(case)} but case 0 sets {sorted(keys)}: every case must set the same paths"
                )
        if len({repr(sorted(c.items())) for c in v}) != len(v):
            raise ValueError("two cases are identical")
        return v

    @model_validator(mode="after")
    def _one_of(self) -> "SweepSpec":
        if (self.grid is None) == (self.cases is None):
            raise ValueError("give exactly one of 'grid' (values per path, cartesian product) or 'cases' (a list)")
        swept = self.swept_paths()
        both = sorted(set(swept) & set(self.set))
        if both:
            raise ValueError(f"{both} both set and swept: remove them from 'set'")
        return self

    def swept_paths(self) -> list[str]:
        """The swept dotted paths, in file order (the sweep.csv parameter columns)."""
        if self.grid is not None:
            return list(self.grid)
        return list(self.cases[0]) if self.cases else []


def _line_of(node: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the YAML node at pydantic location ``loc`` (nearest found)."""
    line = None
    for key in loc:
        if node is None:
            break
        line = node.start_mark.line + 1
        nxt = None
        if isinstance(node, yaml.MappingNode):
            for k, val in node.value:
                if k.value == str(key):
                    nxt = val
                    line = k.start_mark.line + 1
                    break
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            nxt = node.value[key]
            line = nxt.start_mark.line + 1
        node = nxt
    return line


def validate_yaml(text: str, model: type[BaseModel], *, where: str, what: str) -> Any:
    """Parse YAML text (bounded) into ``model``; raise ScenarioError naming every problem,
    its location and line. what: what the file must be, for a file that is not a mapping."""
    data = load_bounded(text, where=where)  # malformed, too deep or an alias bomb: refused with its line
    root = yaml.compose(text, Loader=Yaml12Loader)
    if not isinstance(data, dict):
        raise ScenarioError(where, [Problem("", what)])
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors():
            loc = tuple(err["loc"])
            msg = err["msg"]
            if err["type"] == "extra_forbidden":
                msg = f"unknown field; valid fields: {', '.join(model.model_fields)}"
            problems.append(Problem(".".join(str(x) for x in loc), msg, _line_of(root, loc)))
        raise ScenarioError(where, problems) from None


def parse_sweep(text: str, *, where: str = "<sweep>") -> SweepSpec:
    """Parse sweep YAML text; raise ScenarioError naming every problem and its line.

    where: the file name used in messages.
    """
    return validate_yaml(text, SweepSpec, where=where,
                         what="a sweep file must be a mapping with 'scenarios' and 'grid' or 'cases'")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file. path: the YAML file."""
    return parse_sweep(read_text(path, where=str(path)), where=str(path))
