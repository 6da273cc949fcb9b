"""The scenario schema: one YAML file describes a whole co-simulation run.

Layout (every section a frozen pydantic model with ``extra="forbid"``, numbers finite and
never booleans, cosim.spec; a ``type:`` key picks the class where there is a choice):

- ``units``: any number of units by name, each of a registered type (cosim.units.registry):
  ``fmu`` (an FMU file or ``builtin``; a vendor FMU with a ``mapping``), ``pybullet`` (the
  chassis), ``scripted`` (a linear unit written in the file). A key with placeholders
  and ``for`` stands for several units: ``strut{i}: {for: {i: 1..6}, type: fmu, ...}``.
  Omitted, or naming only ``hydraulics`` and/or ``chassis``: the paper's pair, the builtin
  FMU as ``hydraulics`` and the chassis as ``chassis`` (their ``type`` may be left out).
- ``connections``: ``{from: unit.var, to: unit.var, gain, offset, for}`` entries and/or the
  word ``default``: the paper's interface adapted to the units present (each chassis
  kinematic output to the one other unit with an input of that name, that unit's force
  output back; ports no unit has are skipped). A connection carries
  ``target = gain * source + offset`` (units of the target).
- ``hold``: inputs deliberately left at their start values (``unit.var`` patterns, ``*``).
  Every input of every unit must be connected, written by an event at the start time,
  given a start value in the unit's spec, or held (cosim.scenario.references).
- ``master``: ``algorithm`` (a registered one, cosim.algorithms.registry; the bare name
  for its defaults), ``macro_step_s`` > 0 (s), ``extrapolation``, ``energy_correction``,
  ``feedthrough``, ``start_time_s``, ``end_time_s`` (s).
- ``road``: ``trapezoid`` | ``step`` | ``crts_rail`` | ``points`` | ``flat`` (lengths in m,
  x along the direction of travel from the hull's start position, z up; the meaning and
  defaults of each field are chassis.road.Road's). ``speed_kmh``: constant forward speed.
- ``events``: valve/pump schedule; ``mode`` (road, lift, hold_wheels, hold_tension, hold
  = hold_tension; domain notes section 3: each command written to every unit that has
  it, or to ``unit``), or explicit ``set`` writes (patterns allowed).
- ``outputs``: which variables to record (patterns, ``*`` glob; default: the chassis'
  hull and cylinder signals and every unit's suspension outputs), ``decimation``,
  ``ride_window_s`` (the EF window) and ``ride_sample_s`` (its sampling interval).

Index patterns everywhere: cosim.patterns. Signs and units follow docs/architecture.md
(SI, compression positive at the cylinders) except an FMU's parameters, which are in the
FMU's own units (cosim.units.fmu_spec). Relative paths are resolved against the YAML
file's folder. Problems are reported with their YAML lines in three passes, each
complete: the schema, the references between sections (units named, patterns, time
span), and (with the units' variables) cosim.scenario.references.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

from pydantic import Field, PrivateAttr, RootModel, field_validator, model_validator

from chassis.road import Road as _Road
from cosim.algorithms.extrapolation import EXTRAPOLATIONS
from cosim.algorithms.registry import ALGORITHM_NAMES, algorithm_specs
from cosim.patterns import expand_pattern, expand_together, placeholders, split_endpoint
from cosim.scenario.source import SourceMap
from cosim.spec import SpecModel
from cosim.units.registry import UNIT_SPECS, UNIT_TYPES, UnitSpec
from cosim.units.unit_spec import IndexValues

__all__ = [
    "Scenario",
    "UnitsSpec",
    "ConnectionSpec",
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
    "PAPER_UNITS",
    "ALGORITHMS",
    "EXTRAPOLATIONS",
    "UnitInstance",
    "scenario_json_schema",
    "schema_keys",
]

ALGORITHMS = ALGORITHM_NAMES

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
# hydraulics, forces back; same sign convention on both sides, hence gain 1. As
# (chassis port, direction): "out" = chassis output -> the other unit's input of that name.
DEFAULT_CONNECTIONS: tuple[tuple[str, str], ...] = (
    *((f"cylinder[{i}].displacement", "out") for i in range(1, 7)),
    *((f"cylinder[{i}].velocity", "out") for i in range(1, 7)),
    ("tension.displacement", "out"),
    ("tension.velocity", "out"),
    *((f"cylinder[{i}].force", "in") for i in range(1, 7)),
    ("tension.force", "in"),
)

# What the metrics, plots and the step study need, recorded unless told otherwise:
# of the chassis ("chassis." here) and of every other unit ("*." here), those it has.
DEFAULT_OUTPUTS: tuple[str, ...] = (
    "chassis.hull.x", "chassis.hull.z", "chassis.hull.vz", "chassis.hull.az",
    "chassis.hull.pitch", "chassis.hull.pitch_rate", "chassis.hull.pitch_acc",
    "chassis.cylinder[1..6].displacement", "chassis.cylinder[1..6].velocity",
    "chassis.tension.displacement", "chassis.wheel[1..6].contact_force",
    "*.cylinder[1..6].force", "*.cylinder[1..6].oil_flow",
    "*.cylinder[1..6].p_gas", "*.cylinder[1..6].p_oil",
    "*.cylinder[1..6].end_stop", "*.tension.force",
    "*.oil.volume_total",
)

# The paper's pair: a scenario naming only these (or no units) gets both, type optional.
PAPER_UNITS: dict[str, str] = {"hydraulics": "fmu", "chassis": "pybullet"}


# ---------------------------------------------------------------- units
UnitSpecUnion = Annotated[Union[UNIT_SPECS], Field(discriminator="type")]  # type: ignore[valid-type]


class UnitInstance:
    """One unit a scenario names: name, its key under ``units``, the binding and the spec."""

    __slots__ = ("name", "key", "binding", "spec")

    def __init__(self, name: str, key: str, binding: dict[str, int], spec: UnitSpec) -> None:
        self.name, self.key, self.binding, self.spec = name, key, binding, spec

    def __repr__(self) -> str:
        return f"UnitInstance({self.name!r}, {self.spec.type})"


class UnitsSpec(RootModel[dict[str, UnitSpecUnion]]):  # type: ignore[valid-type]
    """The units by name; ``units.hydraulics`` reads the entry named hydraulics."""

    model_config = {"frozen": True}

    def __getattr__(self, name: str) -> Any:
        if not name.startswith("_"):
            root = self.__dict__.get("root")
            if root is not None and name in root:
                return root[name]
        return super().__getattr__(name)  # type: ignore[misc]

    def __getitem__(self, name: str) -> UnitSpec:
        return self.root[name]

    def __contains__(self, name: object) -> bool:
        return name in self.root

    def __iter__(self):  # type: ignore[override]
        return iter(self.root)

    def __len__(self) -> int:
        return len(self.root)

    def keys(self):
        return self.root.keys()

    def items(self):
        return self.root.items()

    def values(self):
        return self.root.values()


def _paper_pair() -> UnitsSpec:
    return UnitsSpec({n: UNIT_TYPES[t]() for n, t in PAPER_UNITS.items()})


# ---------------------------------------------------------------- connections
class ConnectionSpec(SpecModel):
    """One output -> input connection (or a pattern of them): target = gain*source + offset."""

    source: str = Field(alias="from", description="unit.variable of an output, e.g. chassis.cylinder[1..6].velocity")
    target: str = Field(alias="to", description="unit.variable of an input, e.g. hydraulics.cylinder[1..6].velocity")
    gain: float = 1.0
    offset: float = Field(0.0, description="added after the gain, in the target's unit")
    for_: dict[str, IndexValues] | None = Field(None, alias="for", description="placeholder values, e.g. {i: 1..6} "
                                                "for from: strut{i}.force, to: chassis.cylinder[{i}].force")

    @model_validator(mode="after")
    def _patterns(self) -> "ConnectionSpec":
        for s, t in self.pairs():
            split_endpoint(s)
            split_endpoint(t)
        return self

    def pairs(self) -> list[tuple[str, str]]:
        """Every single (source, target) this entry stands for; ValueError if the ends do not match up."""
        return [(s.strip(), t.strip()) for s, t in expand_together([self.source, self.target], self.for_)]


# ---------------------------------------------------------------- master
AlgorithmSpec = Annotated[Union[algorithm_specs()], Field(discriminator="type")]  # type: ignore[valid-type]


def _algorithm_schema(schema: dict[str, Any]) -> None:
    """Let editors accept the bare algorithm name as well as the object form."""
    inner = {k: v for k, v in schema.items() if k not in ("title", "description", "default")}
    for k in list(inner):
        schema.pop(k)
    schema["anyOf"] = [{"type": "string", "enum": list(ALGORITHMS)}, inner]


class MasterSpec(SpecModel):
    """Master settings: algorithm, communication (macro) step, extrapolation, time span."""

    algorithm: AlgorithmSpec = Field(default_factory=lambda: algorithm_specs()[0](),
                                     json_schema_extra=_algorithm_schema)
    macro_step_s: float = Field(1e-3, gt=0, description="communication step (s)")
    extrapolation: Literal["constant", "linear", "quadratic"] = "constant"
    energy_correction: bool = Field(False, description="NEPCE-style correction of power exchanged at force/velocity ports")
    start_time_s: float = Field(0.0, ge=0)
    end_time_s: float = Field(gt=0, description="end of the run (s)")
    compiled_loop: bool = Field(True, description="run the coupling loop compiled where the units offer compiled "
                                "kernels (the numba chassis, this project's FMU) and the algorithm has a compiled form "
                                "(gauss-seidel, adaptive gauss-seidel/misfit): same arithmetic, same rows; false: "
                                "step every unit through its interface (FMI) each step")
    feedthrough: Union[Literal["auto"], list[str]] = Field(
        "auto", description="units whose outputs depend directly on their inputs (re-read after each step with "
        "the inputs at the step's end); 'auto' = as the units declare (the FMU: from its ModelStructure); [] = none")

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
    def substep_reference_s(self) -> float:
        """The step a unit's sub-step count refers to (s): macro_step_s; for a variable-step
        algorithm its largest step (cosim.algorithms.adaptive)."""
        return self.algorithm.substep_reference_s(self.macro_step_s)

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


class _RoadBase(SpecModel):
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
class EventSpec(SpecModel):
    """At time_s, switch the circuit to a mode, or write variables ('unit.var': value)."""

    time_s: float = Field(ge=0, description="when (s); applied before the macro step starting at the first "
                          "communication point at or after it")
    mode: ModeName | None = Field(None, description="road | lift | hold_wheels | hold_tension | hold (domain notes 3): "
                                  "the five valve/pump commands, written to every unit that has them (or to unit)")
    unit: str | None = Field(None, description="with mode: the one unit the commands go to")
    set: dict[str, Union[bool, int, float]] | None = Field(
        None, description="explicit writes, e.g. {hydraulics.pump.command: true} (patterns allowed)"
    )

    @model_validator(mode="after")
    def _one(self) -> "EventSpec":
        if (self.mode is None) == (self.set is None):
            raise ValueError("give exactly one of 'mode' or 'set'")
        if self.unit is not None and self.mode is None:
            raise ValueError("'unit' goes with 'mode' (a 'set' names its units itself)")
        return self

    @field_validator("set")
    @classmethod
    def _names(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        for k in v or {}:
            for name in expand_pattern(k):
                split_endpoint(name)
        return v

    def explicit_writes(self) -> dict[str, Union[bool, int, float]]:
        """The ``set`` writes, patterns expanded, as 'unit.variable' -> value."""
        out: dict[str, Union[bool, int, float]] = {}
        for k, val in (self.set or {}).items():
            for name in expand_pattern(k):
                out[name] = val
        return out


class OutputsSpec(SpecModel):
    """What the recorder writes."""

    variables: list[str] | None = Field(
        None, description="unit.variable patterns: [1..6] ranges, * glob; default: the chassis' hull, cylinder and "
        "wheel signals and every unit's suspension outputs (forces, flows, pressures, end stops), those they have")
    decimation: int = Field(1, ge=1, description="record every n-th macro step")
    ride_sample_s: float = Field(
        5e-3, gt=0, description="interval of the ride metric's samples (s): accelerations as means over each "
        "interval (velocity differences at the grid points t0 + j * ride_sample_s), displacements at their ends; "
        "fixed whatever the communication step (a variable-step master stops on every grid point, so it must then "
        "be a whole multiple of master.macro_step_s). Default 5 ms: passes ISO 2631-1's whole-body band (to 80 Hz)")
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
    def _vars(cls, v: list[str] | None) -> list[str] | None:
        for s in v or []:
            for name in expand_pattern(s):
                split_endpoint(name)
        return v


# ---------------------------------------------------------------- scenario
class Scenario(SpecModel):
    """One co-simulation run."""

    name: str | None = Field(None, description="defaults to the file name")
    description: str = ""
    units: UnitsSpec = Field(default_factory=_paper_pair, description="units by name (module docstring)")
    connections: list[Union[Literal["default"], ConnectionSpec]] = Field(
        default_factory=lambda: ["default"],
        description="'default' = the paper's interface between the chassis and the units that have its ports; "
        "add or replace with from/to entries",
    )
    hold: list[str] = Field(default_factory=list, description="inputs deliberately held at their start values "
                            "(unit.var patterns, * glob); every other input must be connected, set by an event at "
                            "the start time or given a start value")
    master: MasterSpec
    road: RoadSpec
    speed_kmh: float = Field(1.0, ge=0, description="constant forward speed (km/h); paper: 1")
    events: list[EventSpec] = Field(default_factory=list)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)

    _source: SourceMap = PrivateAttr(default_factory=SourceMap)
    _base_dir: Path | None = PrivateAttr(default=None)
    _instances: list[UnitInstance] | None = PrivateAttr(default=None)

    @model_validator(mode="before")
    @classmethod
    def _paper_units(cls, data: Any) -> Any:
        """The paper's pair when units names only hydraulics / chassis; their type may be left out."""
        if not isinstance(data, dict) or not isinstance(data.get("units"), dict):
            return data
        units = dict(data["units"])
        if set(units) <= set(PAPER_UNITS):  # the pair, in its order (hydraulics, chassis) whatever was written
            units = {n: units.get(n, {}) for n in PAPER_UNITS}
        for n, t in PAPER_UNITS.items():
            if n in units and units[n] is None:
                units[n] = {}
            if n in units and isinstance(units[n], dict) and "type" not in units[n]:
                units[n] = {"type": t, **units[n]}
        return {**data, "units": units}

    @field_validator("units", mode="before")
    @classmethod
    def _typed(cls, v: Any) -> Any:
        if isinstance(v, dict):
            missing = [k for k, u in v.items() if isinstance(u, dict) and "type" not in u]
            if missing:
                raise ValueError(f"unit(s) {', '.join(map(str, missing))} need a type: {', '.join(UNIT_TYPES)}")
        return v

    # ------------------------------------------------------------ units
    def unit_instances(self) -> list[UnitInstance]:
        """Every unit the scenario names, instances expanded, in file order (ValueError if a
        key does not expand; structure_problems reports it located)."""
        if self._instances is None:
            out = []
            for key, spec in self.units.items():
                for name, binding, inst in spec.instances(key):
                    out.append(UnitInstance(name, key, binding, inst))
            self._instances = out
        return self._instances

    def unit_names(self) -> list[str]:
        return [u.name for u in self.unit_instances()]

    def chassis_names(self) -> list[str]:
        """The units that ride (the chassis), in file order."""
        return [u.name for u in self.unit_instances() if u.spec.rides]

    def stepping_order(self) -> list[str]:
        """Gauss-seidel's default order: units that lead (the chassis) first, then the rest."""
        inst = self.unit_instances()
        return [u.name for u in inst if u.spec.leads] + [u.name for u in inst if not u.spec.leads]

    def structure_problems(self, *, shortened: bool = False) -> list[tuple[tuple, str]]:
        """Problems between sections (unit names, patterns, time span) as (key path, message)."""
        from cosim.scenario.structure import structure_problems

        return structure_problems(self, shortened=shortened)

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
        from cosim.scenario.loader import validate_scenario

        data = self.model_dump(by_alias=True, exclude_unset=True)
        for key, value in overrides.items():
            parts = key.split(".")
            node = data
            for p in parts[:-1]:
                if not isinstance(node.get(p), dict):
                    node[p] = {}
                node = node[p]
            node[parts[-1]] = value
        return validate_scenario(data, base_dir=self._base_dir, source=self._source,
                                 where=f"{self._source.path} (with overrides {overrides})",
                                 shortened="master.end_time_s" in overrides)


def scenario_json_schema() -> dict[str, Any]:
    """The JSON Schema of a scenario file (for editors)."""
    schema = Scenario.model_json_schema(by_alias=True, mode="validation")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema.setdefault("title", "cosim scenario")
    return schema


def schema_keys(data: Any, parent: tuple[str, ...]) -> list[str]:
    """Keys valid under ``parent`` (dotted path segments) of scenario ``data`` as written:
    the schema's field names there (a unit's by its type, or by the paper's names'
    default types), or under ``units.<name>.parameters`` of the builtin FMU its
    parameter names (fmus.params.CircuitParameters). [] when the path leads nowhere known.
    Used to vouch for an override path the base scenario leaves at its default."""
    import typing

    from pydantic import BaseModel

    def models_in(tp: Any) -> list[type]:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            return models_in(typing.get_args(tp)[0])
        if origin is not None:
            return [m for a in typing.get_args(tp) for m in models_in(a)]
        return [tp] if isinstance(tp, type) and issubclass(tp, BaseModel) else []

    node: Any = data
    models: list[type] = [Scenario]
    for k, seg in enumerate(parent):
        here = node.get(seg) if isinstance(node, dict) else None
        if models == [UnitsSpec]:
            tag = here.get("type") if isinstance(here, dict) else None
            tag = tag or PAPER_UNITS.get(seg)
            if tag not in UNIT_TYPES:
                return []
            models = [UNIT_TYPES[tag]]
            if parent[k + 1:] == ("parameters",) and tag == "fmu" and \
                    (here or {}).get("path", "builtin") == "builtin" and not (here or {}).get("mapping"):
                from fmus.params import CircuitParameters

                return list(CircuitParameters.model_fields)
            node = here
            continue
        nxt = []
        for m in models:
            f = m.model_fields.get(seg) or next((f for f in m.model_fields.values() if f.alias == seg), None)
            if f is not None:
                nxt += models_in(f.annotation)
        tag = here.get("type") if isinstance(here, dict) else None
        tagged = [m for m in nxt if "type" in m.model_fields and m.model_fields["type"].default == tag]
        models = tagged or nxt
        node = here
        if not models:
            return []
    if len(models) != 1 or models == [UnitsSpec]:
        return list(PAPER_UNITS) if models == [UnitsSpec] else []
    return [f.alias or n for n, f in models[0].model_fields.items()]
