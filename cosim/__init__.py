"""hydrocosim: co-simulation of a hydropneumatic suspension (FMUs) with a PyBullet tracked chassis.

The public API (imported on first use, so ``import cosim`` stays cheap)::

    import cosim
    res = cosim.simulate("scenarios/trapezoid.yaml", set={"master.end_time_s": 4.0})
    res.summary["EF"], res.timeseries["chassis.hull.z"]

* :func:`simulate` -> :class:`Simulation` (cosim.api): run a scenario file, dict or Scenario;
* :func:`load_scenario`, :func:`scenario_from_dict`, :class:`Scenario` (cosim.scenario):
  read / build a scenario, ``Scenario.with_overrides({...})``;
* :func:`check` (cosim.scenario.assemble via cosim.api.as_scenario): validate completely
  without running;
* :func:`inspect_fmu` (cosim.fmi.inspect): what an FMU offers and a suggested mapping;
* :class:`CosimError`, :class:`ScenarioError`, :class:`RunFailed` (cosim.errors).
"""
from __future__ import annotations

from importlib import import_module
from typing import Any

__all__ = ["simulate", "Simulation", "load_scenario", "scenario_from_dict", "Scenario", "check", "inspect_fmu",
           "CosimError", "ScenarioError", "RunFailed"]

_WHERE = {
    "simulate": "cosim.api",
    "Simulation": "cosim.api",
    "load_scenario": "cosim.scenario",
    "scenario_from_dict": "cosim.scenario",
    "Scenario": "cosim.scenario",
    "inspect_fmu": "cosim.fmi.inspect",
    "CosimError": "cosim.errors",
    "ScenarioError": "cosim.errors",
    "RunFailed": "cosim.errors",
}


def check(scenario: Any, *, set: dict[str, Any] | None = None) -> Any:
    """Validate a scenario completely (schema, units built, references) without running it;
    returns its resolved connections, events, held and recorded names (cosim.scenario.Resolved).
    Raises ScenarioError with every problem."""
    from cosim.api import as_scenario
    from cosim.scenario import assemble

    asm = assemble(as_scenario(scenario, set=set))
    asm.terminate()
    return asm.resolved


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module 'cosim' has no attribute {name!r}")
    value = getattr(import_module(mod), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
