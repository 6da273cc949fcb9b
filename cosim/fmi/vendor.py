"""A scenario's hydraulic FMU checked as the master will use it: its mapping and its capabilities.

Both functions report problems with their YAML lines (cosim.errors.ScenarioError, exit 2),
naming the FMU and the scenario field:

* :func:`hydraulics_variables`: the hydraulic unit's variables as the scenario sees them
  (our port names through ``units.hydraulics.mapping``, see cosim.fmi.mapping; the FMU's own
  names without one); every mapping problem names both sides.
* :func:`apply_capabilities`: ``iterative`` needs canGetAndSetFMUstate; a fixed-step FMU
  (cosim.fmi.description.fixed_step_s) is stepped only at its step: the macro step must be a
  whole multiple of it, ``step_s`` (if given) must equal it, and the returned scenario
  sets ``step_s`` to it so the master sub-steps the FMU.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from cosim.errors import Problem, ScenarioError

__all__ = ["hydraulics_variables", "apply_capabilities"]


def _problem(scenario: Any, loc: tuple, msg: str) -> Problem:
    from cosim.scenario import _fmt_loc

    return Problem(_fmt_loc(loc), msg, scenario.source.line(loc))


def hydraulics_variables(scenario: Any, fmu_path: Path) -> dict[str, Any]:
    """The hydraulic unit's variables (mapped if the scenario maps); ScenarioError on mapping problems."""
    from cosim.fmi.units import unit_definitions
    from cosim.fmi.mapping import resolve_mapping
    from cosim.fmi.description import read_description, read_fmu_variables
    from cosim.units.mapped import mapped_variables

    vendor = read_fmu_variables(fmu_path)
    mapping = scenario.units.hydraulics.mapping
    if not mapping:
        return vendor
    ports, problems = resolve_mapping(mapping, vendor, definitions=unit_definitions(read_description(fmu_path)),
                                      fmu=Path(fmu_path).name)
    if problems:
        raise ScenarioError(scenario.source.path, [
            _problem(scenario, ("units", "hydraulics", "mapping", p.key), p.message) for p in problems])
    return mapped_variables(vendor, ports)


def apply_capabilities(scenario: Any, fmu_path: Path) -> Any:
    """The scenario as the FMU's capabilities allow it (step_s set for a fixed-step FMU); ScenarioError if not."""
    from cosim.fmi.description import fixed_step_s, read_description
    from cosim.scenario import IterativeSpec

    md = read_description(fmu_path)
    name = Path(fmu_path).name
    problems = []
    m = scenario.master
    if isinstance(m.algorithm, IterativeSpec) and not md.coSimulation.canGetAndSetFMUstate:
        problems.append(_problem(scenario, ("master", "algorithm"),
                                 f"'iterative' rolls every unit back each macro step, but the hydraulic FMU {name} "
                                 "does not declare canGetAndSetFMUstate; use jacobi or gauss-seidel"))
    fixed = fixed_step_s(md)
    step = scenario.units.hydraulics.step_s
    override = None
    if fixed:
        if step is not None and not math.isclose(step, fixed, rel_tol=1e-9):
            problems.append(_problem(scenario, ("units", "hydraulics", "step_s"),
                                     f"the hydraulic FMU {name} takes only its fixed step {fixed:g} s, not {step:g} s; "
                                     "remove step_s or set it to the fixed step"))
        k = m.macro_step_s / fixed
        if round(k) < 1 or abs(k - round(k)) > 1e-6 * max(1.0, k):
            problems.append(_problem(scenario, ("master", "macro_step_s"),
                                     f"macro_step_s = {m.macro_step_s:g} s is not a whole multiple of the fixed step "
                                     f"{fixed:g} s of the hydraulic FMU {name}: e.g. {max(1, round(k)) * fixed:g} s"))
        elif step is None and round(k) > 1:
            override = fixed
    if problems:
        raise ScenarioError(scenario.source.path, problems)
    if override is not None:
        return scenario.with_overrides({"units.hydraulics.step_s": override})
    return scenario
