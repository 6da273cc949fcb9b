"""The YAML scenario: one file describes a whole co-simulation run.

Layout (every section a frozen pydantic model with ``extra="forbid"``; a ``type:`` key
picks the class where there is a choice):

- ``units``: ``hydraulics`` (``type: fmu``, ``path`` to an FMU or ``builtin`` for the
  project's own hydropneumatic FMU built on demand, ``parameters``) and ``chassis``
  (``type: pybullet``, ``track: band|chain``, ``parameters`` for chassis.ChassisParameters).
- ``connections``: a list of ``{from: unit.var, to: unit.var, gain, offset}`` and/or the
  word ``default`` (the paper's interface: chassis cylinder[i].displacement/velocity and
  tension.displacement/velocity -> FMU inputs, FMU cylinder[i].force and tension.force ->
  chassis). Index patterns ``cylinder[1..6]`` or ``cylinder[1,3,5]`` expand to one
  connection per index; both ends must expand to the same count. A connection carries
  ``target = gain * source + offset`` (units of the target).
- ``master``: ``algorithm`` (``jacobi`` | ``gauss-seidel`` | ``iterative`` | ``linear-implicit`` with options;
  the bare name is accepted for the defaults), ``macro_step_s`` > 0 (s),
  ``extrapolation`` (constant|linear|quadratic), ``energy_correction``, ``start_time_s``,
  ``end_time_s`` (s).
- ``road``: ``trapezoid`` | ``step`` | ``crts_rail`` | ``points`` | ``flat`` (lengths in m, x
  along the direction of travel from the hull's start position, z up; the meaning and
  defaults of each field are chassis.road.Road's).
- ``speed_kmh``: constant forward speed (km/h, default 1 as in the paper).
- ``events``: valve/pump schedule; ``mode`` (road, lift, hold_wheels, hold_tension, hold
  = hold_tension) per domain-notes section 3, or explicit ``set`` writes.
- ``outputs``: which variables to record (patterns, ``*`` glob in the variable part),
  ``decimation`` (record every n-th macro step) and ``ride_window_s`` (the EF window).

Cross-field rule: the macro step is a whole multiple of the chassis' physics step.

Signs and units follow docs/architecture.md (SI, compression positive at the cylinders).
Relative paths are resolved against the YAML file's folder. Loading reports every problem
it finds with its YAML line (cosim.errors.ScenarioError), in two passes: the schema
(``load_scenario``) and the references into the units' variables (``check_scenario``).
"""
from __future__ import annotations

import difflib
import math
import fnmatch
import re
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from chassis.params import ChassisParameters
from chassis.road import Road as _Road
from cosim.errors import Problem, ScenarioError
from cosim.fmi.mapping import PortMapSpec

__all__ = [
    "Scenario",
    "FmuUnitSpec",
    "PybulletChassisSpec",
    "UnitsSpec",
    "ConnectionSpec",
    "JacobiSpec",
    "GaussSeidelSpec",
    "IterativeSpec",
    "LinearImplicitSpec",
    "MasterSpec",
    "TrapezoidRoad",
    "StepRoad",
    "CrtsRailRoad",
    "PointsRoad",
    "FlatRoad",
    "EventSpec",
    "OutputsSpec",
    "MODE_VALVES",
    "DEFAULT_CONNECTIONS",
    "DEFAULT_OUTPUTS",
    "ALGORITHMS",
    "EXTRAPOLATIONS",
    "VariableDesc",
    "SourceMap",
    "load_scenario",
    "scenario_from_dict",
    "scenario_json_schema",
    "expand_pattern",
    "split_endpoint",
    "expand_connections",
    "expand_outputs",
    "check_scenario",
]

ALGORITHMS = ("jacobi", "gauss-seidel", "iterative", "linear-implicit")
EXTRAPOLATIONS = ("constant", "linear", "quadratic")
UNIT_NAMES = ("hydraulics", "chassis")

# Valve states per operating mode (domain-notes section 3): True = open. The pump runs
# while oil is being pushed into the circuit (lift) and while valve C still feeds the
# tension cylinder (hold_wheels); D is read as the tension cylinder's return to tank.
MODE_VALVES: dict[str, dict[str, bool]] = {
    "road": {"valve_a.command": False, "valve_b.command": True, "valve_c.command": False,
             "valve_d.command": False, "pump.command": False},
    "lift": {"valve_a.command": True, "valve_b.command": False, "valve_c.command": True,
             "valve_d.command": False, "pump.command": True},
    "hold_wheels": {"valve_a.command": False, "valve_b.command": False, "valve_c.command": True,
                    "valve_d.command": False, "pump.command": True},
    "hold_tension": {"valve_a.command": False, "valve_b.command": False, "valve_c.command": False,
                     "valve_d.command": False, "pump.command": False},
}
MODE_VALVES["hold"] = MODE_VALVES["hold_tension"]
ModeName = Literal["road", "lift", "hold_wheels", "hold_tension", "hold"]

# The paper's interface (section 5.2): kinematics from the multibody side to the
# hydraulics, forces back. Same sign convention on both sides, hence gain 1.
DEFAULT_CONNECTIONS: tuple[tuple[str, str], ...] = (
    ("chassis.cylinder[1..6].displacement", "hydraulics.cylinder[1..6].displacement"),
    ("chassis.cylinder[1..6].velocity", "hydraulics.cylinder[1..6].velocity"),
    ("chassis.tension.displacement", "hydraulics.tension.displacement"),
    ("chassis.tension.velocity", "hydraulics.tension.velocity"),
    ("hydraulics.cylinder[1..6].force", "chassis.cylinder[1..6].force"),
    ("hydraulics.tension.force", "chassis.tension.force"),
)

# What the metrics, plots and the step study need, recorded unless told otherwise.
DEFAULT_OUTPUTS: tuple[str, ...] = (
    "chassis.hull.x", "chassis.hull.z", "chassis.hull.vz", "chassis.hull.az",
    "chassis.hull.pitch", "chassis.hull.pitch_rate", "chassis.hull.pitch_acc",
    "chassis.cylinder[1..6].displacement", "chassis.cylinder[1..6].velocity",
    "chassis.tension.displacement", "chassis.wheel[1..6].contact_force",
    "hydraulics.cylinder[1..6].force", "hydraulics.cylinder[1..6].oil_flow",
    "hydraulics.cylinder[1..6].p_gas", "hydraulics.cylinder[1..6].p_oil",
    "hydraulics.cylinder[1..6].end_stop", "hydraulics.tension.force",
    "hydraulics.oil.volume_total",
)


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", populate_by_name=True)


def _resolve_path(value: Any, info: ValidationInfo) -> Any:
    """Resolve a relative path against the scenario file's folder (context 'base_dir')."""
    if isinstance(value, (str, Path)) and str(value) != "builtin":
        p = Path(value).expanduser()
        base = (info.context or {}).get("base_dir")
        if not p.is_absolute():
            p = (Path(base) if base is not None else Path.cwd()) / p
        return p.resolve()
    return value


# ---------------------------------------------------------------- units
class FmuUnitSpec(_Model):
    """An FMU unit (FMI 2.0/3.0 co-simulation)."""

    type: Literal["fmu"] = "fmu"
    path: Union[Literal["builtin"], Path] = Field(
        "builtin",
        description="FMU file, relative to the scenario file; 'builtin' = the project's "
        "hydropneumatic FMU, built on demand into the cache (COSIM_CACHE_DIR).",
    )
    parameters: dict[str, Union[bool, int, float, str]] = Field(
        default_factory=dict,
        description="Start values of the FMU's parameters by name, SI units (see `cosim fmu inspect`).",
    )
    step_s: float | None = Field(
        None, gt=0, description="Internal step the unit takes inside each macro step (s); default: the macro step."
    )
    mapping: dict[str, PortMapSpec] = Field(
        default_factory=dict,
        description="Another vendor's FMU in place of ours: our port name (index patterns allowed) -> "
        "{variable, sign, unit | gain, offset}; see cosim.fmi.mapping and `cosim fmu inspect`.",
    )

    _abs_path = field_validator("path", mode="before")(_resolve_path)

    @field_validator("mapping")
    @classmethod
    def _mapping_keys(cls, v: dict[str, PortMapSpec]) -> dict[str, PortMapSpec]:
        for key in v:
            expand_pattern(key)
        return v


class PybulletChassisSpec(_Model):
    """The PyBullet in-plane tracked chassis."""

    type: Literal["pybullet"] = "pybullet"
    track: Literal["band", "chain"] = Field(
        "band", description="band: continuous band model (fast); chain: shoes joined by hinges (slow)."
    )
    parameters: ChassisParameters = Field(
        default_factory=ChassisParameters,
        description="chassis.ChassisParameters (SI units); the speed comes from the scenario's speed_kmh",
    )

    @field_validator("parameters")
    @classmethod
    def _no_speed(cls, v: ChassisParameters) -> ChassisParameters:
        if "speed_m_per_s" in v.model_fields_set:
            raise ValueError("set the speed with the scenario's top-level speed_kmh, not parameters.speed_m_per_s")
        return v


class UnitsSpec(_Model):
    """The two units of the paper's co-simulation."""

    hydraulics: FmuUnitSpec = Field(default_factory=FmuUnitSpec)
    chassis: PybulletChassisSpec = Field(default_factory=PybulletChassisSpec)


# ---------------------------------------------------------------- connections
_ENDPOINT_RE = re.compile(r"^(?P<unit>[A-Za-z_][A-Za-z0-9_]*)\.(?P<var>\S+)$")
_INDEX_RE = re.compile(r"\[([^\]]*)\]")


def expand_pattern(text: str) -> list[str]:
    """Expand index patterns: ``a[1..3].b`` -> a[1].b, a[2].b, a[3].b; ``a[1,4]`` -> two names.

    Several patterns in one name expand as a product, left to right. Raises ValueError
    on a malformed range.
    """
    out = [""]
    pos = 0
    for m in _INDEX_RE.finditer(text):
        inner = m.group(1).strip()
        if re.fullmatch(r"\d+", inner):
            continue  # a plain index stays as written
        prefix = text[pos:m.start()]
        if re.fullmatch(r"\d+\s*\.\.\s*\d+", inner):
            lo, hi = (int(s) for s in inner.split(".."))
            if hi < lo:
                raise ValueError(f"index range [{inner}] runs backwards; write [{hi}..{lo}]")
            idx = list(range(lo, hi + 1))
        elif re.fullmatch(r"\d+(\s*,\s*\d+)+", inner):
            idx = [int(s) for s in inner.split(",")]
        else:
            raise ValueError(f"bad index pattern [{inner}]; valid: [3], [1..6], [1,3,5]")
        out = [o + prefix + f"[{i}]" for o in out for i in idx]
        pos = m.end()
    return [o + text[pos:] for o in out]


def split_endpoint(text: str) -> tuple[str, str]:
    """Split 'unit.variable' into its two parts (ValueError if there is no unit part)."""
    m = _ENDPOINT_RE.match(text.strip())
    if not m:
        raise ValueError(f"'{text}' is not 'unit.variable' (units: {', '.join(UNIT_NAMES)})")
    return m.group("unit"), m.group("var")


class ConnectionSpec(_Model):
    """One output -> input connection (or a pattern of them): target = gain*source + offset."""

    source: str = Field(alias="from", description="unit.variable of an output, e.g. chassis.cylinder[1..6].velocity")
    target: str = Field(alias="to", description="unit.variable of an input, e.g. hydraulics.cylinder[1..6].velocity")
    gain: float = 1.0
    offset: float = Field(0.0, description="added after the gain, in the target's unit")

    @field_validator("source", "target")
    @classmethod
    def _endpoint(cls, v: str) -> str:
        unit, _ = split_endpoint(v)
        if unit not in UNIT_NAMES:
            raise ValueError(f"unknown unit '{unit}' in '{v}'; valid units: {', '.join(UNIT_NAMES)}")
        expand_pattern(v)
        return v.strip()

    @model_validator(mode="after")
    def _same_count(self) -> "ConnectionSpec":
        ns, nt = len(expand_pattern(self.source)), len(expand_pattern(self.target))
        if ns != nt:
            raise ValueError(f"'{self.source}' expands to {ns} names but '{self.target}' to {nt}")
        return self


# ---------------------------------------------------------------- master
from cosim.algorithms.linear_implicit import LinearImplicit as _LI  # noqa: E402 - its defaults are the spec's


class JacobiSpec(_Model):
    """All units step in parallel on the inputs of the previous exchange."""

    type: Literal["jacobi"] = "jacobi"


class GaussSeidelSpec(_Model):
    """Units step one after another; later units see the earlier ones' new outputs."""

    type: Literal["gauss-seidel"] = "gauss-seidel"
    order: list[str] = Field(default_factory=lambda: ["chassis", "hydraulics"],
                             description="unit names in stepping order")

    @field_validator("order")
    @classmethod
    def _order(cls, v: list[str]) -> list[str]:
        if sorted(v) != sorted(UNIT_NAMES):
            raise ValueError(f"order must name each unit once: {', '.join(UNIT_NAMES)} (got {v})")
        return v


class IterativeSpec(_Model):
    """Fixed-point iteration on each macro step with rollback of every unit."""

    type: Literal["iterative"] = "iterative"
    rel_tol: float = Field(1e-6, ge=0, description="convergence: successive iterates of every exchanged output "
                           "agree within abs_tol + rel_tol * |y|")
    abs_tol: float = Field(1e-9, ge=0, description="absolute part of the convergence test, in the outputs' SI units")
    max_iterations: int = Field(10, ge=2, description="cap on steps of each unit per macro step")
    relaxation: float = Field(1.0, gt=0, le=1, description="under-relaxation factor of the input update")


class LinearImplicitSpec(_Model):
    """The chassis steps under the hydraulics' linearised force response (interface Jacobian
    by finite differences of a rolled-back FMU step), then the hydraulics step on its new
    outputs (cosim.algorithms.linear_implicit; defaults there)."""

    type: Literal["linear-implicit"] = "linear-implicit"
    receiver: Literal["chassis", "hydraulics"] = Field("chassis", description="the unit that takes the forces as a law")
    jacobian: Literal["ports", "full"] = Field(
        _LI.jacobian, description="ports: each cylinder's force on its own displacement and velocity (2 probes per "
        "step); full: every cross term (one probe per input; the chassis accepts same-port terms only)")
    perturbation: float = Field(_LI.perturbation, gt=0, le=1e-2, description="probe size relative to max(|y|, 1) in SI")
    refresh_every: int = Field(_LI.refresh_every, ge=1, description="macro steps between Jacobian estimates")
    max_refinements: int = Field(_LI.max_refinements, ge=0, le=10, description="times a macro step may be halved (all "
                                 "units rolled back) while the law misses the FMU's force (e.g. an end stop reached "
                                 "within the step); 0 = never")
    refine_rel_tol: float = Field(_LI.refine_rel_tol, ge=0, description="refine when the law's force at the step's end, "
                                  "or its mean over the step, misses the FMU's by more than refine_rel_tol * |force| + "
                                  "refine_abs_tol_n")
    refine_abs_tol_n: float = Field(_LI.refine_abs_tol, ge=0, description="absolute part of the refinement test (N)")


AlgorithmSpec = Annotated[Union[JacobiSpec, GaussSeidelSpec, IterativeSpec, LinearImplicitSpec],
                          Field(discriminator="type")]


def _algorithm_schema(schema: dict[str, Any]) -> None:
    """Let editors accept the bare algorithm name as well as the object form."""
    inner = {k: v for k, v in schema.items() if k not in ("title", "description", "default")}
    for k in list(inner):
        schema.pop(k)
    schema["anyOf"] = [{"type": "string", "enum": list(ALGORITHMS)}, inner]


class MasterSpec(_Model):
    """Master settings: algorithm, communication (macro) step, extrapolation, time span."""

    algorithm: AlgorithmSpec = Field(default_factory=JacobiSpec, json_schema_extra=_algorithm_schema)
    macro_step_s: float = Field(1e-3, gt=0, description="communication step (s)")
    extrapolation: Literal["constant", "linear", "quadratic"] = "constant"
    energy_correction: bool = Field(False, description="NEPCE-style correction of power exchanged at force/velocity ports")
    start_time_s: float = Field(0.0, ge=0)
    end_time_s: float = Field(gt=0, description="end of the run (s)")
    feedthrough: Union[Literal["auto"], list[str]] = Field(
        "auto", description="units whose outputs depend directly on their inputs (re-read after each step with "
        "the inputs at the step's end); 'auto' = as the units declare (the FMU: from its ModelStructure); [] = none")

    @field_validator("feedthrough")
    @classmethod
    def _feedthrough(cls, v: Any) -> Any:
        if isinstance(v, list):
            bad = [u for u in v if u not in UNIT_NAMES]
            if bad:
                raise ValueError(f"unknown unit(s) {bad}; valid: {', '.join(UNIT_NAMES)}")
        return v

    @field_validator("algorithm", mode="before")
    @classmethod
    def _bare_name(cls, v: Any) -> Any:
        if isinstance(v, str):
            if v not in ALGORITHMS:
                raise ValueError(f"unknown algorithm '{v}'; valid: {', '.join(ALGORITHMS)}")
            return {"type": v}
        return v

    @model_validator(mode="after")
    def _span(self) -> "MasterSpec":
        span = self.end_time_s - self.start_time_s
        if span <= 0:
            raise ValueError(f"end_time_s ({self.end_time_s}) must be after start_time_s ({self.start_time_s})")
        if self.macro_step_s > span:
            raise ValueError(f"macro_step_s ({self.macro_step_s}) is longer than the run ({span} s)")
        return self

    @property
    def n_steps(self) -> int:
        """Number of macro steps: t_n = start_time_s + n * macro_step_s up to end_time_s, never past it."""
        return int(math.floor((self.end_time_s - self.start_time_s) / self.macro_step_s + 1e-9))


# ---------------------------------------------------------------- road
# The road's defaults and meaning live in chassis.road.Road (one place); these models
# give each kind only its own fields and map onto Road(kind=...).
def _rf(name: str, **kw: Any) -> Any:
    f = _Road.model_fields[name]
    return Field(kw.pop("default", f.default), description=f.description, **kw)


class _RoadBase(_Model):
    start_x_m: float = _rf("obstacle_start_m")

    def to_chassis_road(self) -> _Road:
        """The chassis' Road for this profile."""
        data = self.model_dump(exclude={"type", "start_x_m"}, exclude_none=True)
        if "points_m" in data:
            data["points"] = tuple(tuple(p) for p in data.pop("points_m"))
        return _Road(kind=self._kind, obstacle_start_m=self.start_x_m, **data)


class FlatRoad(_RoadBase):
    """Flat ground (settling, static checks)."""

    type: Literal["flat"] = "flat"
    _kind = "flat"


class TrapezoidRoad(_RoadBase):
    """Trapezoidal barrier (paper Fig. 11b), flat ground before and after."""

    type: Literal["trapezoid"] = "trapezoid"
    _kind = "trapezoid"
    height_m: float | None = _rf("height_m", gt=0)
    length_m: float | None = _rf("length_m", gt=0)
    top_length_m: float = _rf("top_length_m", gt=0)


class StepRoad(_RoadBase):
    """Step barrier (paper Fig. 11c): a raised level after a slightly tilted face."""

    type: Literal["step"] = "step"
    _kind = "step"
    height_m: float | None = _rf("height_m", gt=0)
    length_m: float | None = _rf("length_m", gt=0)
    face_tilt_rad: float = _rf("face_tilt_rad", ge=0, lt=0.5)


class CrtsRailRoad(_RoadBase):
    """Crossing a CRTS track: two rails (paper Fig. 11a)."""

    type: Literal["crts_rail"] = "crts_rail"
    _kind = "crts"
    height_m: float | None = _rf("height_m", gt=0)
    rail_gauge_m: float = _rf("rail_gauge_m", gt=0)
    rail_foot_m: float = _rf("rail_foot_m", gt=0)
    rail_head_m: float = _rf("rail_head_m", gt=0)


class PointsRoad(_RoadBase):
    """Piecewise-linear profile through (x, z) points (m), x strictly increasing, relative to start_x_m."""

    type: Literal["points"] = "points"
    _kind = "points"
    points_m: list[tuple[float, float]] = Field(min_length=2, description="[[x, z], ...] in m")

    @field_validator("points_m")
    @classmethod
    def _increasing(cls, v: list[tuple[float, float]]) -> list[tuple[float, float]]:
        bad = [i for i in range(1, len(v)) if v[i][0] <= v[i - 1][0]]
        if bad:
            raise ValueError(f"x must increase strictly; it does not at point(s) {bad}")
        return v


RoadSpec = Annotated[Union[TrapezoidRoad, StepRoad, CrtsRailRoad, PointsRoad, FlatRoad], Field(discriminator="type")]


# ---------------------------------------------------------------- events, outputs
class EventSpec(_Model):
    """At time_s, switch the circuit to a mode, or write variables ('unit.var': value)."""

    time_s: float = Field(ge=0)
    mode: ModeName | None = Field(None, description="road | lift | hold_wheels | hold_tension | hold (domain notes 3)")
    set: dict[str, Union[bool, int, float]] | None = Field(
        None, description="explicit writes, e.g. {hydraulics.pump.command: true}"
    )

    @model_validator(mode="after")
    def _one(self) -> "EventSpec":
        if (self.mode is None) == (self.set is None):
            raise ValueError("give exactly one of 'mode' or 'set'")
        return self

    @field_validator("set")
    @classmethod
    def _names(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        for k in v or {}:
            unit, _ = split_endpoint(k)
            if unit not in UNIT_NAMES:
                raise ValueError(f"unknown unit '{unit}' in '{k}'; valid units: {', '.join(UNIT_NAMES)}")
        return v

    def writes(self) -> dict[str, Union[bool, int, float]]:
        """The writes as 'unit.variable' -> value (a mode becomes the hydraulics' valve set)."""
        if self.mode is not None:
            return {f"hydraulics.{k}": val for k, val in MODE_VALVES[self.mode].items()}
        return dict(self.set or {})


class OutputsSpec(_Model):
    """What the recorder writes."""

    variables: list[str] = Field(default_factory=lambda: list(DEFAULT_OUTPUTS),
                                 description="unit.variable patterns: [1..6] ranges, * glob")
    decimation: int = Field(1, ge=1, description="record every n-th macro step")
    ride_window_s: tuple[float | None, float | None] = Field(
        (None, None), description="[start, end] of the EF / crest-factor window (s); null = the run's start / end. "
        "Bounce displacement and pitch are taken from their values at the window's start (static equilibrium "
        "when the hull has settled by then)")

    @field_validator("ride_window_s")
    @classmethod
    def _window(cls, v: tuple[float | None, float | None]) -> tuple[float | None, float | None]:
        if v[0] is not None and v[1] is not None and v[1] <= v[0]:
            raise ValueError(f"window end {v[1]} must be after its start {v[0]}")
        return v

    @field_validator("variables")
    @classmethod
    def _vars(cls, v: list[str]) -> list[str]:
        for s in v:
            unit, _ = split_endpoint(s)
            if unit not in UNIT_NAMES:
                raise ValueError(f"unknown unit '{unit}' in '{s}'; valid units: {', '.join(UNIT_NAMES)}")
            expand_pattern(s)
        return v


# ---------------------------------------------------------------- scenario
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


class Scenario(_Model):
    """One co-simulation run."""

    name: str | None = Field(None, description="defaults to the file name")
    description: str = ""
    units: UnitsSpec = Field(default_factory=UnitsSpec)
    connections: list[Union[Literal["default"], ConnectionSpec]] = Field(
        default_factory=lambda: ["default"],
        description="'default' = the paper's interface; add or replace with from/to entries",
    )
    master: MasterSpec
    road: RoadSpec
    speed_kmh: float = Field(1.0, ge=0, description="constant forward speed (km/h); paper: 1")
    events: list[EventSpec] = Field(default_factory=list)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)

    _source: SourceMap = PrivateAttr(default_factory=SourceMap)

    @model_validator(mode="after")
    def _chassis_step(self) -> "Scenario":
        h = self.master.macro_step_s
        dt = self.units.chassis.parameters.physics_step_s
        k = h / dt
        if abs(k - round(k)) > 1e-6 * max(1.0, k) or round(k) < 1:
            raise ValueError(
                f"master.macro_step_s = {h:g} s must be a whole multiple of the chassis' physics step "
                f"(units.chassis.parameters.physics_step_s = {dt:g} s): e.g. {max(1, round(k)) * dt:g} s, or "
                "set physics_step_s to a divisor of the macro step")
        return self

    @property
    def source(self) -> SourceMap:
        """The file and line map this scenario was loaded from."""
        return self._source

    @property
    def display_name(self) -> str:
        """The name, or the file's stem."""
        return self.name or (Path(self._source.path).stem if self._source.path != "<dict>" else "scenario")

    def with_overrides(self, overrides: dict[str, Any]) -> "Scenario":
        """A validated copy with dotted keys replaced, e.g. {'master.macro_step_s': 1e-3}.

        Raises ScenarioError naming the override if the result is invalid.
        """
        data = self.model_dump(by_alias=True, exclude_unset=True)
        for key, value in overrides.items():
            parts = key.split(".")
            node = data
            for p in parts[:-1]:
                if not isinstance(node.get(p), dict):
                    node[p] = {}
                node = node[p]
            node[parts[-1]] = value
        try:
            new = Scenario.model_validate(data)
        except ValidationError as exc:
            raise ScenarioError(f"{self._source.path} (with overrides {overrides})",
                                _problems_from_validation(exc, SourceMap(), data)) from None
        new._source = self._source
        return new


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (for editors)."""
    schema = Scenario.model_json_schema(by_alias=True, mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema.setdefault("title", "cosim scenario")
    return schema


# ---------------------------------------------------------------- loading
class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e-4 (no dot) as a float, as YAML 1.2 does."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+][0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def _line_map(node: yaml.Node, loc: tuple, lines: dict[tuple, int], dups: list[Problem]) -> None:
    lines[loc] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else str(k.value)
            line = k.start_mark.line + 1
            if key in seen:
                dups.append(Problem(_fmt_loc(loc + (key,)), f"duplicate key (first at line {seen[key]})", line))
            seen[key] = line
            _line_map(v, loc + (key,), lines, dups)
            lines[loc + (key,)] = line  # the key's own line reads best in messages
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _line_map(v, loc + (i,), lines, dups)


def _fmt_loc(loc: tuple) -> str:
    out = ""
    for p in loc:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _unwrap(tp: Any) -> list[Any]:
    """The model classes an annotation can hold (through Optional, list, dict, Annotated)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if origin in (Union, types.UnionType, list, tuple, dict):
        args = typing.get_args(tp)
        if origin is dict:
            args = args[1:]
        return [m for a in args for m in _unwrap(a)]
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    return []


def _valid_keys(loc: tuple) -> list[str] | None:
    """Field names (aliases) allowed at the model that contains loc[-1], or None."""
    models: list[type[BaseModel]] = [Scenario]
    for p in loc[:-1]:
        if isinstance(p, int):
            continue
        tagged = [m for m in models if m.model_fields.get("type") is not None
                  and m.model_fields["type"].default == p]
        if tagged:
            models = tagged
            continue
        nxt = []
        for m in models:
            for name, f in m.model_fields.items():
                if p in (name, f.alias):
                    nxt += _unwrap(f.annotation)
        if not nxt:
            return None
        models = nxt
    if len(models) != 1:
        return None
    return [f.alias or n for n, f in models[0].model_fields.items()]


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


def _problems_from_validation(exc: ValidationError, src: SourceMap, data: Any) -> list[Problem]:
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
            problems.append(Problem(_fmt_loc(loc), "each entry is 'default' or a mapping with from, to "
                                    f"(gain, offset optional); got {repr(err.get('input'))[:60]}", src.line(loc)))
            continue
        if err["type"] == "extra_forbidden":
            valid = _valid_keys(raw) or []
            close = difflib.get_close_matches(str(raw[-1]), valid, n=1)
            msg = f"unknown field '{raw[-1]}'" + (f" (did you mean '{close[0]}'?)" if close else "")
            if valid:
                msg += f"; valid fields: {', '.join(valid)}"
        elif err["type"] == "missing":
            msg = "required field is missing"
        elif err["type"] not in ("value_error", "assertion_error") and "input" in err \
                and not isinstance(err["input"], (dict, list)):
            msg += f" (got {repr(err['input'])[:60]})"
        problems.append(Problem(_fmt_loc(loc), msg, src.line(loc)))
    return problems


def scenario_from_dict(data: Any, *, base_dir: Path | str | None = None, source: SourceMap | None = None) -> Scenario:
    """Validate a parsed scenario; relative paths resolve against base_dir (default: cwd).

    Raises ScenarioError listing every problem found.
    """
    src = source or SourceMap()
    if not isinstance(data, dict):
        raise ScenarioError(src.path, [Problem("", f"a scenario is a mapping of sections, got {type(data).__name__}", src.line(()))])
    try:
        sc = Scenario.model_validate(data, context={"base_dir": Path(base_dir) if base_dir else None})
    except ValidationError as exc:
        raise ScenarioError(src.path, _problems_from_validation(exc, src, data)) from None
    sc._source = src
    return sc


def load_scenario(path: Path | str) -> Scenario:
    """Read and validate a scenario YAML file (schema only; see check_scenario for the rest).

    Raises ScenarioError (exit 2) with every problem and its line.
    """
    path = Path(path)
    shown = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(shown, [Problem("", "file not found")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(shown, [Problem("", f"cannot read: {exc}")]) from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise ScenarioError(shown, [Problem("", "the file is empty; a scenario needs at least master and road")])
        lines: dict[tuple, int] = {}
        dups: list[Problem] = []
        _line_map(node, (), lines, dups)
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        raise ScenarioError(shown, [Problem("", f"malformed YAML: {what}", mark.line + 1 if mark else None)]) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(shown, [Problem("", f"malformed YAML: {exc}")]) from None
    finally:
        loader.dispose()
    src = SourceMap(path=shown, lines=lines)
    try:
        sc = scenario_from_dict(data, base_dir=path.resolve().parent, source=src)
    except ScenarioError as exc:
        raise ScenarioError(shown, dups + exc.problems) from None
    if dups:
        raise ScenarioError(shown, dups)
    return sc


# ---------------------------------------------------------------- references
@dataclass(frozen=True)
class VariableDesc:
    """What check_scenario needs to know of a unit's variable."""

    causality: str  # input | output | parameter | local | ...
    type: str = "Real"  # Real | Integer | Boolean | String
    unit: str | None = None


def expand_connections(scenario: Scenario) -> list[tuple[str, str, float, float, int]]:
    """Every single connection as (source 'unit.var', target 'unit.var', gain, offset, entry index)."""
    out = []
    for i, entry in enumerate(scenario.connections):
        pairs = ([(s, t, 1.0, 0.0) for s, t in DEFAULT_CONNECTIONS] if entry == "default"
                 else [(entry.source, entry.target, entry.gain, entry.offset)])
        for s, t, g, o in pairs:
            for a, b in zip(expand_pattern(s), expand_pattern(t)):
                out.append((a, b, g, o, i))
    return out


def expand_outputs(scenario: Scenario, variables: dict[str, dict[str, VariableDesc]]) -> list[str]:
    """The recorded 'unit.var' names: patterns expanded, globs matched against the units' variables."""
    names: list[str] = []
    for pat in scenario.outputs.variables:
        for name in expand_pattern(pat):
            unit, var = split_endpoint(name)
            known = variables.get(unit, {})
            hits = [v for v in known if fnmatch.fnmatchcase(v, var)] if any(c in var for c in "*?") else [var]
            for v in hits:
                full = f"{unit}.{v}"
                if full not in names:
                    names.append(full)
    return names


def _unknown(unit: str, var: str, known: dict[str, VariableDesc]) -> str:
    close = difflib.get_close_matches(var, list(known), n=3, cutoff=0.6)
    hint = f"; closest: {', '.join(close)}" if close else ""
    return f"unit '{unit}' has no variable '{var}'{hint}"


def check_scenario(scenario: Scenario, variables: dict[str, dict[str, VariableDesc]],
                   extra_problems: list[Problem] | None = None) -> None:
    """Check every reference into the units against their variables; raise ScenarioError.

    variables: per unit name, variable name -> VariableDesc (from the FMU's model
    description and the chassis). extra_problems (e.g. from opening the FMU) are reported
    together with these.
    """
    src = scenario.source
    problems = list(extra_problems or [])

    def add(loc: tuple, msg: str) -> None:
        problems.append(Problem(_fmt_loc(loc), msg, src.line(loc)))

    hyd = variables.get("hydraulics")
    if hyd is not None:
        for pname, value in scenario.units.hydraulics.parameters.items():
            loc = ("units", "hydraulics", "parameters", pname)
            d = hyd.get(pname)
            if d is None:
                params = {k: v for k, v in hyd.items() if v.causality == "parameter"}
                add(loc, _unknown("hydraulics", pname, params).replace("variable", "parameter"))
            elif d.causality != "parameter":
                add(loc, f"'{pname}' is an {d.causality}, not a parameter")
            elif d.type == "Real" and isinstance(value, (bool, str)) or \
                    d.type == "Boolean" and not isinstance(value, bool) or \
                    d.type == "Integer" and (isinstance(value, bool) or not isinstance(value, int)):
                add(loc, f"'{pname}' is {d.type}, got {value!r}")

    driven: dict[str, int] = {}
    for src_name, dst_name, _g, _o, i in expand_connections(scenario):
        entry = scenario.connections[i]
        base = ("connections", i)
        for end, name, want in (("from", src_name, "output"), ("to", dst_name, "input")):
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                continue
            d = known.get(var)
            loc = base if entry == "default" else base + (end,)
            label = "default connection " if entry == "default" else ""
            if d is None:
                add(loc, f"{label}{name}: " + _unknown(unit, var, known))
            elif d.causality != want:
                add(loc, f"{label}{name} is an {d.causality}; '{end}' needs an {want}")
        if dst_name in driven and driven[dst_name] != i:
            add(base, f"{dst_name} is already driven by connections[{driven[dst_name]}]; one driver per input")
        driven.setdefault(dst_name, i)

    for j, ev in enumerate(scenario.events):
        for name, value in ev.writes().items():
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                continue
            loc = ("events", j, "mode") if ev.mode else ("events", j, "set", name)
            d = known.get(var)
            if d is None:
                add(loc, f"{name}: " + _unknown(unit, var, known))
            elif d.causality != "input":
                add(loc, f"{name} is an {d.causality}; events write inputs")
            elif name in driven:
                add(loc, f"{name} is driven by connections[{driven[name]}]; events write only unconnected inputs")
    for j, pat in enumerate(scenario.outputs.variables):
        for name in expand_pattern(pat):
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                continue
            if any(c in var for c in "*?"):
                if not any(fnmatch.fnmatchcase(v, var) for v in known):
                    add(("outputs", "variables", j), f"'{name}' matches no variable of unit '{unit}'")
            elif var not in known:
                add(("outputs", "variables", j), f"{name}: " + _unknown(unit, var, known))
    if problems:
        raise ScenarioError(src.path, problems)
