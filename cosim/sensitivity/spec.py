"""The sensitivity study file (YAML): what varies, over which ranges, what is measured, how.

    description: unstated choices of the paper
    scenarios:                 # barrier name -> base scenario (relative to this file)
      trapezoid: ../trapezoid.yaml
      step: ../step.yaml
    set: {}                    # dotted path -> value on every case
    parameters:                # name -> range and the scenario paths the sampled value x sets
      pretension:
        range: chassis.track_pretension_n     # a named range (chassis/params.py, fmus/params.py,
                                              # cosim/sensitivity/runner.py), or [low, high]
        paths:                 # dotted path -> {} (x itself) or {scale, offset}: offset + scale x
          units.chassis.parameters.track_pretension_n: {}
          units.hydraulics.parameters.tension_initial_pressure: {scale: 1018.59, offset: 101325.0}
      law:                     # or a choice: x in [0, 1] picks one of them (equal shares)
        choices: {clamp: {units.hydraulics.parameters.cavitation_pressure: 5000.0}, ...}
    outputs:
      ride: {variants: {band: {units.chassis.track: band}}}   # EF, CF_*, peak, stops per barrier
      paper:                   # the paper's sweeps, for the metrics of its 22 statements
        diameter: ../sweeps/pipe-diameter.yaml                  # or {sweep, set, values}
        slack: {sweep: ../sweeps/gas-chamber-length.yaml, set: {units.chassis.track: chain}, values: [0.11]}
    stages:                    # run in order; each names the outputs it analyses (globs)
      - {type: morris, name: screening, trajectories: 4, levels: 4, seed: 1, outputs: ["*"]}
      - {type: sobol, name: variance, samples: 64, top: 3, after: screening, outputs: ["*.EF"]}
      - {type: fit, name: paper, fit_set: ../../docs/paper-fit-set.yaml, write: ../paper}
    limits: {max_cases: 20000}

A parameter not sampled by a stage keeps its base value. Evaluation parameters
(``evaluation.window_start_s``, ``evaluation.window_end_s``, ``evaluation.output_interval_s``)
change how EF is computed from the same run (window, output rate), not the run.
Every problem is reported with the file, its line and the field, through
cosim.errors.ScenarioError (exit 2). Numbers in SI, as the scenario fields take them.
"""
from __future__ import annotations

import fnmatch
import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from cosim.errors import Problem, ScenarioError
from cosim.sweep.spec import dotted_path

__all__ = [
    "SensitivitySpec",
    "Parameter",
    "Linear",
    "MorrisStage",
    "SobolStage",
    "FitStage",
    "PaperSweep",
    "load_spec",
    "parse_spec",
    "named_range",
    "select",
    "EVALUATION_PREFIX",
    "MAX_PARAMETERS",
]

EVALUATION_PREFIX = "evaluation."
MAX_PARAMETERS = 64
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]{0,63}$")


def _name(v: str, what: str) -> str:
    if not _NAME.match(v):
        raise ValueError(f"{what} {v!r} must start with a letter and hold only letters, digits, '_' or '-' "
                         "(at most 64): it names output columns and folders")
    return v


def named_range(ref: str) -> tuple[float, float, str]:
    """The range table entry ``table.name``: chassis (chassis.params.UNSTATED_RANGES),
    fmus (fmus.params.UNSTATED_RANGES) or evaluation (cosim.sensitivity.runner.EVALUATION_RANGES).
    Returns (low, high, why); ValueError naming the valid entries."""
    table, _, name = ref.partition(".")
    if table == "chassis":
        from chassis.params import UNSTATED_RANGES as ranges
    elif table == "fmus":
        from fmus.params import UNSTATED_RANGES as ranges
    elif table == "evaluation":
        from cosim.sensitivity.runner import EVALUATION_RANGES as ranges
    else:
        raise ValueError(f"range {ref!r}: write [low, high] or TABLE.NAME with TABLE chassis, fmus or evaluation")
    if name not in ranges:
        raise ValueError(f"range {ref!r}: no {name!r} in the {table} ranges; valid: {', '.join(ranges)}")
    return ranges[name]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Linear(_Model):
    """How a sampled value x sets a path: offset + scale * x (lists: element by element)."""

    scale: float | list[float] = Field(1.0, description="factor on x (a list sets a list value)")
    offset: float | list[float] = Field(0.0, description="added after scaling (a list sets a list value)")

    @model_validator(mode="after")
    def _lengths(self) -> "Linear":
        lens = {len(v) for v in (self.scale, self.offset) if isinstance(v, list)}
        if len(lens) > 1:
            raise ValueError(f"scale and offset lists differ in length ({sorted(lens)})")
        if any(n == 0 or n > 64 for n in lens):
            raise ValueError("a scale/offset list needs 1..64 entries")
        return self

    def apply(self, x: float) -> float | list[float]:
        """The value the path takes for the sampled x."""
        n = next((len(v) for v in (self.scale, self.offset) if isinstance(v, list)), None)
        if n is None:
            return float(self.offset) + float(self.scale) * x
        sc = self.scale if isinstance(self.scale, list) else [self.scale] * n
        of = self.offset if isinstance(self.offset, list) else [self.offset] * n
        return [float(o) + float(s) * x for s, o in zip(sc, of)]

    def invert(self, value: Any) -> float | None:
        """The x that gives ``value`` (None if no single x does)."""
        try:
            if isinstance(self.scale, list) or isinstance(self.offset, list):
                xs = [(float(v) - o) / s for v, s, o in zip(value, *self._lists(len(value))) if s != 0]
                return xs[0] if xs and all(math.isclose(x, xs[0], rel_tol=1e-9, abs_tol=1e-12) for x in xs) else None
            return (float(value) - float(self.offset)) / float(self.scale) if self.scale else None
        except (TypeError, ValueError):
            return None

    def _lists(self, n: int) -> tuple[list[float], list[float]]:
        sc = self.scale if isinstance(self.scale, list) else [self.scale] * n
        of = self.offset if isinstance(self.offset, list) else [self.offset] * n
        return sc, of


class Parameter(_Model):
    """One varied quantity: a range and the paths it sets, or a set of choices."""

    description: str = Field("", description="what it is, in a few words")
    range: tuple[float, float] | str | None = Field(
        None, description="[low, high] or a named range TABLE.NAME (chassis, fmus, evaluation)")
    paths: dict[str, Linear] | None = Field(
        None, description="dotted path -> {} or {scale, offset}; default: the named range's field")
    choices: dict[str, dict[str, Any]] | None = Field(
        None, description="choice name -> {dotted path: value}; x in [0, 1] picks one (equal shares)")

    @field_validator("range")
    @classmethod
    def _range(cls, v: Any) -> Any:
        if isinstance(v, str):
            named_range(v)
        elif v is not None:
            lo, hi = v
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"range {list(v)}: need finite low < high")
        return v

    @field_validator("paths")
    @classmethod
    def _paths(cls, v: dict[str, Linear] | None) -> dict[str, Linear] | None:
        if v is not None:
            if not v:
                raise ValueError("paths is empty: give at least one dotted path")
            for p in v:
                dotted_path(p)
        return v

    @field_validator("choices")
    @classmethod
    def _choices(cls, v: dict[str, dict[str, Any]] | None) -> dict[str, dict[str, Any]] | None:
        if v is not None:
            if not 2 <= len(v) <= 16:
                raise ValueError(f"choices: give 2..16 choices (got {len(v)})")
            keys = None
            for name, sets in v.items():
                _name(name, "choice")
                for p in sets:
                    dotted_path(p)
                if keys is not None and set(sets) != keys:
                    raise ValueError(f"choice {name!r} sets {sorted(sets)}, the first sets {sorted(keys)}: "
                                     "every choice must set the same paths")
                keys = set(sets)
        return v

    @model_validator(mode="after")
    def _one(self) -> "Parameter":
        if (self.choices is None) == (self.range is None):
            raise ValueError("give either 'range' (with 'paths') or 'choices'")
        if self.choices is not None and self.paths is not None:
            raise ValueError("'paths' goes with 'range'; a choice lists its own paths and values")
        if self.range is not None and self.paths is None and not isinstance(self.range, str):
            raise ValueError("give 'paths' (dotted path -> {} or {scale, offset}) for a [low, high] range")
        return self

    def bounds(self) -> tuple[float, float]:
        """(low, high) of the sampled x; choices sample x in [0, 1]."""
        if self.choices is not None:
            return 0.0, 1.0
        if isinstance(self.range, str):
            lo, hi, _ = named_range(self.range)
            return float(lo), float(hi)
        return float(self.range[0]), float(self.range[1])

    def why(self) -> str:
        """The range's argument (named ranges carry it), else the description."""
        if isinstance(self.range, str):
            return named_range(self.range)[2]
        return self.description

    def targets(self) -> dict[str, Linear]:
        """Dotted path -> map for a range parameter (the named range's field by default)."""
        if self.paths is not None:
            return dict(self.paths)
        table, _, name = str(self.range).partition(".")
        path = {"chassis": "units.chassis.parameters.", "fmus": "units.hydraulics.parameters.",
                "evaluation": EVALUATION_PREFIX}[table] + name
        return {path: Linear()}

    def set_paths(self) -> list[str]:
        """Every dotted path this parameter writes."""
        if self.choices is not None:
            return list(next(iter(self.choices.values())))
        return list(self.targets())

    def choice(self, x: float) -> str:
        """The choice x in [0, 1] picks (equal shares of the unit interval)."""
        names = list(self.choices or {})
        return names[min(int(x * len(names)), len(names) - 1)]

    def x_of(self, value: float | str) -> float:
        """The sampled x that gives a fixed value: a number as it is, a choice's name the
        middle of its share of [0, 1]."""
        if self.choices is None:
            return float(value)
        names = list(self.choices)
        return (names.index(str(value)) + 0.5) / len(names)

    def values(self, x: float) -> dict[str, Any]:
        """Dotted path -> value for the sampled x."""
        if self.choices is not None:
            return dict(self.choices[self.choice(x)])
        return {p: m.apply(x) for p, m in self.targets().items()}


class PaperSweep(_Model):
    """One of the paper's sweeps, run at every design point (its base scenarios replaced by
    the study's, so its scenario names must be the study's barriers)."""

    sweep: str = Field(description="sweep file (relative to this file), e.g. ../sweeps/pipe-diameter.yaml")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted path -> value on its cases (e.g. the track)")
    values: list[float] | None = Field(None, description="a subset of its grid (default: what the statements need)")


class RideOutputs(_Model):
    """EF, its crest factors, the peak bounce acceleration and each cylinder's stops, per
    barrier and variant (dotted path -> value applied to the base)."""

    variants: dict[str, dict[str, Any]] = Field(default_factory=lambda: {"base": {}},
                                                description="variant name -> {dotted path: value}")

    @field_validator("variants")
    @classmethod
    def _variants(cls, v: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        if not 1 <= len(v) <= 8:
            raise ValueError("variants: give 1..8")
        for name, sets in v.items():
            _name(name, "variant")
            for p in sets:
                dotted_path(p)
        return v


class Outputs(_Model):
    ride: RideOutputs | None = Field(None, description="ride outputs per barrier and variant")
    paper: dict[Literal["diameter", "length", "chamber", "slack"], PaperSweep | str] | None = Field(
        None, description="the paper's sweeps (diameter, length, chamber, slack: chamber on a slack-capable track)")

    @model_validator(mode="after")
    def _some(self) -> "Outputs":
        if self.ride is None and not self.paper:
            raise ValueError("give 'ride' and/or 'paper' outputs")
        return self

    def paper_sweeps(self) -> dict[str, PaperSweep]:
        """The paper sweeps with strings expanded to {sweep: file}."""
        return {k: (PaperSweep(sweep=v) if isinstance(v, str) else v) for k, v in (self.paper or {}).items()}


class _Stage(_Model):
    name: str = Field(description="the stage's name (its result folder)")
    outputs: list[str] = Field(default_factory=lambda: ["*"], description="output names or globs it analyses")
    seed: int = Field(1, ge=0, le=2**31 - 1, description="random seed of its design")

    @field_validator("name")
    @classmethod
    def _nm(cls, v: str) -> str:
        return _name(v, "stage name")

    @field_validator("outputs")
    @classmethod
    def _outs(cls, v: list[str]) -> list[str]:
        if not v:
            raise ValueError("outputs is empty: give names or globs, e.g. ['*']")
        return v


class MorrisStage(_Stage):
    """Morris screening (SALib): elementary effects along random one-at-a-time trajectories."""

    type: Literal["morris"]
    trajectories: int = Field(4, ge=2, le=200, description="number of trajectories r (points: r (k + 1))")
    levels: int = Field(4, ge=2, le=20, description="grid levels p (even)")
    parameters: list[str] | None = Field(None, description="parameter names (default: all)")

    @field_validator("levels")
    @classmethod
    def _even(cls, v: int) -> int:
        if v % 2:
            raise ValueError(f"levels {v}: Morris needs an even number of levels (2, 4, 6, ...)")
        return v


class SobolStage(_Stage):
    """Sobol' indices S1 and ST (SALib, Saltelli estimators) on a few parameters."""

    type: Literal["sobol"]
    samples: int = Field(64, ge=8, le=8192, description="base sample N, a power of 2 (points: N (k + 2))")
    parameters: list[str] | None = Field(None, description="parameter names; or take the top ones of 'after'")
    after: str | None = Field(None, description="a Morris stage whose ranking picks the parameters")
    top: int | None = Field(None, ge=1, le=16, description="how many of the Morris ranking")
    rank_by: list[str] = Field(default_factory=lambda: ["*"],
                               description="outputs (globs) whose normalised mu* ranks the parameters")

    @field_validator("samples")
    @classmethod
    def _pow2(cls, v: int) -> int:
        if v & (v - 1):
            raise ValueError(f"samples {v}: Sobol' sequences need a power of 2 (e.g. 32, 64, 128)")
        return v

    @model_validator(mode="after")
    def _which(self) -> "SobolStage":
        if (self.parameters is None) == (self.after is None or self.top is None):
            raise ValueError("give either 'parameters' or both 'after' (a Morris stage) and 'top'")
        return self


class FitStage(_Stage):
    """The paper configuration: the unstated parameters, inside their ranges, that best meet
    a fit set of the paper's statements chosen before fitting (surrogate-assisted global search)."""

    type: Literal["fit"]
    fit_set: str = Field(description="YAML file (relative to this file) with 'statements' (<= 8) and 'reasons'")
    parameters: list[str] | None = Field(None, description="parameter names (default: all)")
    initial: int = Field(16, ge=2, le=500, description="space-filling (Latin hypercube) points first")
    rounds: int = Field(8, ge=0, le=100, description="surrogate rounds after them")
    batch: int = Field(2, ge=1, le=16, description="points per round (run in parallel)")
    fixed: dict[str, float | str] = Field(default_factory=dict,
                                          description="parameter -> value (x, or a choice's name) held during the fit")
    margin: float = Field(0.05, ge=0.0, le=1.0, description="how far inside a trend criterion the fit aims")
    write: str | None = Field(None, description="folder for the paper scenarios (relative to this file)")
    holdout: bool = Field(True, description="run every statement at the best point and score the held-out rest")


Stage = Annotated[Union[MorrisStage, SobolStage, FitStage], Field(discriminator="type")]


class Limits(_Model):
    max_cases: int = Field(20000, ge=1, le=1_000_000, description="refuse a study of more cases than this")


class SensitivitySpec(_Model):
    """A parsed sensitivity study file (see the module docstring)."""

    description: str = Field("", description="what the study asks")
    scenarios: dict[str, str] = Field(min_length=1, description="barrier name -> base scenario file")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted path -> value, every case")
    parameters: dict[str, Parameter] = Field(min_length=1, description="name -> range and paths")
    outputs: Outputs
    stages: list[Stage] = Field(min_length=1, max_length=8, description="run in order")
    limits: Limits = Field(default_factory=Limits)

    @field_validator("scenarios")
    @classmethod
    def _scen(cls, v: dict[str, str]) -> dict[str, str]:
        for name in v:
            _name(name, "scenario name")
        return v

    @field_validator("set")
    @classmethod
    def _set(cls, v: dict[str, Any]) -> dict[str, Any]:
        for p in v:
            dotted_path(p)
        return v

    @field_validator("parameters")
    @classmethod
    def _params(cls, v: dict[str, Parameter]) -> dict[str, Parameter]:
        if len(v) > MAX_PARAMETERS:
            raise ValueError(f"{len(v)} parameters: at most {MAX_PARAMETERS}")
        for name in v:
            _name(name, "parameter name")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> "SensitivitySpec":
        owner: dict[str, str] = {}
        for name, par in self.parameters.items():
            for p in par.set_paths():
                if p in owner:
                    raise ValueError(f"parameters {owner[p]!r} and {name!r} both set {p}")
                if p in self.set:
                    raise ValueError(f"{p} is both in 'set' and set by parameter {name!r}: remove it from 'set'")
                owner[p] = name
        names = [s.name for s in self.stages]
        if len(set(names)) != len(names):
            raise ValueError(f"stage names repeat: {names}")
        for i, st in enumerate(self.stages):
            for p in [*(getattr(st, "parameters", None) or []), *getattr(st, "fixed", {})]:
                if p not in self.parameters:
                    raise ValueError(f"stage {st.name!r}: no parameter {p!r}; valid: {', '.join(self.parameters)}")
            if isinstance(st, FitStage):
                for p, v in st.fixed.items():
                    par = self.parameters[p]
                    if par.choices is not None and v not in par.choices:
                        raise ValueError(f"stage {st.name!r}: fixed {p}={v!r}; its choices: {', '.join(par.choices)}")
                    if par.choices is None and (isinstance(v, str) or not par.bounds()[0] <= v <= par.bounds()[1]):
                        raise ValueError(f"stage {st.name!r}: fixed {p}={v!r} must be a number in {list(par.bounds())}")
                if st.parameters and set(st.parameters) & set(st.fixed):
                    raise ValueError(f"stage {st.name!r}: {sorted(set(st.parameters) & set(st.fixed))} both fitted "
                                     "and fixed")
            if isinstance(st, SobolStage) and st.after is not None:
                before = {s.name: s for s in self.stages[:i]}
                if not isinstance(before.get(st.after), MorrisStage):
                    raise ValueError(f"stage {st.name!r}: after={st.after!r} must name an earlier Morris stage "
                                     f"(earlier: {', '.join(before) or 'none'})")
                if st.top > len(self.parameters):
                    raise ValueError(f"stage {st.name!r}: top={st.top} but only {len(self.parameters)} parameters")
        return self


def select(names: list[str], patterns: list[str]) -> list[str]:
    """The names matching any of the glob patterns, in the names' order."""
    return [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]


def _line_map(node: yaml.Node | None, loc: tuple[Any, ...], out: dict[tuple[Any, ...], int]) -> None:
    if node is None:
        return
    out.setdefault(loc, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            out[(*loc, k.value)] = k.start_mark.line + 1
            _line_map(v, (*loc, k.value), out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _line_map(v, (*loc, i), out)


def _nearest_line(lines: dict[tuple[Any, ...], int], loc: tuple[Any, ...]) -> int | None:
    for n in range(len(loc), -1, -1):
        key = tuple(str(x) if not isinstance(x, int) else x for x in loc[:n])
        if key in lines:
            return lines[key]
    return None


def _member(x: Any) -> bool:
    """A pydantic location entry naming a union member (a type), not a field."""
    models = ("Linear", "Parameter", "PaperSweep", "RideOutputs", "Outputs", "Limits")
    return isinstance(x, str) and (x in ("str", "float", "int", "bool", *models) or "[" in x)


def _data_loc(data: Any, loc: tuple[Any, ...]) -> tuple[Any, ...]:
    """pydantic's error location without its union-member and tag entries (those not in the data)."""
    out: list[Any] = []
    node = data
    for i, key in enumerate(loc):
        if isinstance(node, dict) and key in node:
            node = node[key]
        elif isinstance(node, list) and isinstance(key, int) and key < len(node):
            node = node[key]
        elif i == len(loc) - 1 and isinstance(node, dict):
            out.append(key)  # a missing field: name it
            break
        else:
            continue
        out.append(key)
    return tuple(out)


def _fields_at(data: Any, loc: tuple[Any, ...]) -> list[str]:
    """The field names of the model at ``loc`` (keys of the data), [] if it cannot tell."""
    import typing

    ann: Any = SensitivitySpec
    node = data
    keys = list(loc)
    while True:
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        origin = typing.get_origin(ann)
        if origin in (dict, list) and args:
            if not keys:
                return []
            key = keys.pop(0)  # a mapping key or a list index: no field of its own
            node = node[key] if isinstance(node, (dict, list)) else None
            ann = args[-1]
        elif args and not (isinstance(ann, type) and issubclass(ann, BaseModel)):
            models = [a for a in args if isinstance(a, type) and issubclass(a, BaseModel)]
            tag = node.get("type") if isinstance(node, dict) else None
            tagged = [m for m in models if "type" in m.model_fields
                      and tag in typing.get_args(m.model_fields["type"].annotation)]
            ann = (tagged or models or [args[0]])[0]
        elif isinstance(ann, type) and issubclass(ann, BaseModel):
            if not keys:
                return list(ann.model_fields)
            key = keys.pop(0)
            field = ann.model_fields.get(str(key))
            if field is None:
                return []
            node = node.get(key) if isinstance(node, dict) else None
            ann = field.annotation
        else:
            return []


def parse_spec(text: str, *, where: str = "<sensitivity>") -> SensitivitySpec:
    """Parse a study file's text; ScenarioError naming every problem with its line and field.

    where: the file name used in messages.
    """
    if len(text) > 1_000_000:
        raise ScenarioError(where, [Problem("", f"{len(text)} characters: a study file is at most 1 MB")])
    from cosim.bounded_yaml import Yaml12Loader, load_bounded

    # YAML 1.2 numbers (-1.0e9 is a number, as in scenarios); malformed, too deep or an
    # alias bomb refused with its line before anything walks the tree
    data = load_bounded(text, where=where)
    root = yaml.compose(text, Loader=Yaml12Loader)
    if not isinstance(data, dict):
        raise ScenarioError(where, [Problem("", "a study file is a mapping with scenarios, parameters, outputs, stages")])
    lines: dict[tuple[Any, ...], int] = {}
    _line_map(root, (), lines)
    try:
        return SensitivitySpec.model_validate(data)
    except ValidationError as exc:
        problems = []
        errors = exc.errors()
        locs = [_data_loc(data, tuple(x for x in e["loc"] if not _member(x))) for e in errors]
        seen: set[tuple[Any, ...]] = set()
        for i, (err, loc) in enumerate(zip(errors, locs)):
            if any(_member(x) for x in err["loc"]):
                # a union member failing: noise when a more specific error, or one of its kind, says it
                deeper = any(len(o) > len(loc) and o[:len(loc)] == loc for o in locs)
                if deeper or loc in seen:
                    continue
            seen.add(loc)
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                valid = _fields_at(data, loc[:-1])
                msg = "unknown field" + (f"; valid fields: {', '.join(valid)}" if valid else "")
            elif err["type"] == "union_tag_invalid":
                msg = "unknown stage type; valid: morris, sobol, fit"
            problems.append(Problem(".".join(str(x) for x in loc), msg, _nearest_line(lines, loc)))
        raise ScenarioError(where, problems) from None


def load_spec(path: str | Path) -> SensitivitySpec:
    """Read and validate a study file. path: the YAML file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError(str(p), [Problem("", f"cannot read the study file: {exc.strerror}")]) from exc
    return parse_spec(text, where=str(p))
