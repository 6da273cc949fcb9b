"""The YAML scenario: schema, bounded loading with a line for every key, references, assembly.

Modules: ``schema`` (the pydantic models; unit types and algorithms come from their
registries), ``loader`` (bounded YAML, validation, ``load_scenario``), ``source`` (the
line map and located problems), ``structure`` (the sections against each other),
``references`` (the scenario against its units' variables), ``assemble`` (units built,
references resolved: what cosim.run hands the master). Index patterns: cosim.patterns.

Typical use::

    from cosim.scenario import load_scenario
    sc = load_scenario("scenarios/trapezoid.yaml").with_overrides({"master.end_time_s": 2.0})
"""
from cosim.algorithms.linear_implicit import LinearImplicitSpec
from cosim.algorithms.stepping import GaussSeidelSpec, IterativeSpec, JacobiSpec
from cosim.patterns import expand_pattern, expand_together, split_endpoint
from cosim.scenario.assemble import Assembly, assemble
from cosim.scenario.loader import (
    MAX_ALIASES,
    MAX_DEPTH,
    MAX_EXPANDED,
    MAX_FILE_BYTES,
    MAX_NODES,
    ScenarioYamlLoader,
    load_scenario,
    load_yaml,
    parse_value,
    scenario_from_dict,
    validate_scenario,
)
from cosim.scenario.references import (
    Resolved,
    VariableDesc,
    check_scenario,
    compress_names,
    expand_connections,
    expand_outputs,
    resolve,
)
from cosim.scenario.schema import (
    ALGORITHMS,
    DEFAULT_CONNECTIONS,
    DEFAULT_OUTPUTS,
    EXTRAPOLATIONS,
    MODE_VALVES,
    PAPER_UNITS,
    ConnectionSpec,
    CrtsRailRoad,
    EventSpec,
    FlatRoad,
    MasterSpec,
    OutputsSpec,
    PointsRoad,
    Scenario,
    StepRoad,
    TrapezoidRoad,
    UnitInstance,
    UnitsSpec,
    scenario_json_schema,
    schema_keys,
)
from cosim.scenario.source import SourceMap, format_location
from cosim.units.chassis_spec import PybulletChassisSpec
from cosim.units.fmu_spec import FmuUnitSpec
from cosim.units.scripted_spec import ScriptedUnitSpec

# names older code imports (kept working; new code uses the public ones)
_Loader = ScenarioYamlLoader
_fmt_loc = format_location

__all__ = [
    "ALGORITHMS",
    "Assembly",
    "ConnectionSpec",
    "CrtsRailRoad",
    "DEFAULT_CONNECTIONS",
    "DEFAULT_OUTPUTS",
    "EXTRAPOLATIONS",
    "EventSpec",
    "FlatRoad",
    "FmuUnitSpec",
    "GaussSeidelSpec",
    "IterativeSpec",
    "JacobiSpec",
    "LinearImplicitSpec",
    "MAX_ALIASES",
    "MAX_DEPTH",
    "MAX_EXPANDED",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "MODE_VALVES",
    "MasterSpec",
    "OutputsSpec",
    "PAPER_UNITS",
    "PointsRoad",
    "PybulletChassisSpec",
    "Resolved",
    "Scenario",
    "ScenarioYamlLoader",
    "ScriptedUnitSpec",
    "SourceMap",
    "StepRoad",
    "TrapezoidRoad",
    "UnitInstance",
    "UnitsSpec",
    "VariableDesc",
    "assemble",
    "check_scenario",
    "compress_names",
    "expand_connections",
    "expand_outputs",
    "expand_pattern",
    "expand_together",
    "format_location",
    "load_scenario",
    "load_yaml",
    "parse_value",
    "resolve",
    "scenario_from_dict",
    "scenario_json_schema",
    "schema_keys",
    "split_endpoint",
    "validate_scenario",
]
