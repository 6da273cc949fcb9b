"""The co-simulation as a sweep's case runner, and scenario-aware expansion helpers.

``run_scenario_case(data, out_dir)`` validates one case's scenario data (plain data
with absolute paths, as made by ``prepare_cases``) and runs it with
``cosim.run.run_scenario``; it is what ``cosim sweep`` runs on each worker.
``prepare_cases`` validates every case in the client before anything starts (a bad
value is an exit-2 error naming the case, not a column of failed rows) and replaces
its data by the validated scenario with paths made absolute, so a worker needs no
knowledge of where the base file was. ``scenario_known_keys`` lets a swept path name
a field the base scenario leaves at its default (a schema field, or a parameter of
the builtin hydropneumatic FMU).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from cosim.errors import Problem, ScenarioError
from cosim.sweep.expand import Case

__all__ = ["run_scenario_case", "run_scenario_case_with_plots", "prepare_cases", "scenario_known_keys"]


def run_scenario_case(data: dict[str, Any], out_dir: Path, *, plots: bool = False) -> dict[str, Any]:
    """Run one case's scenario; return its summary as a dict.

    data: a scenario as plain data (paths absolute); out_dir: where the run writes its
    time series and summary.json; plots: also its PNG plots (off by default: 2 s a case,
    more than a 1.5 s case's own run, for figures a sweep reads from sweep.csv instead;
    ``cosim sweep --case-plots`` turns them on).
    """
    from cosim.run import run_scenario
    from cosim.scenario import scenario_from_dict

    summary = run_scenario(scenario_from_dict(data), Path(out_dir), plots=plots)
    return summary.as_dict() if hasattr(summary, "as_dict") else dict(summary)


def run_scenario_case_with_plots(data: dict[str, Any], out_dir: Path) -> dict[str, Any]:
    """:func:`run_scenario_case` writing each case's PNG plots too (``cosim sweep --case-plots``)."""
    return run_scenario_case(data, out_dir, plots=True)


def prepare_cases(cases: Iterable[Case], *, where: str) -> list[Case]:
    """Validate each case as a scenario; return cases whose data is the validated
    scenario (aliases, absolute paths, JSON types). where: the sweep file, for messages.

    Raises ScenarioError listing each invalid case and its problems.
    """
    from cosim.scenario import scenario_from_dict

    out, problems = [], []
    for case in cases:
        base_dir = case.source.parent if case.source else None
        try:
            sc = scenario_from_dict(case.data, base_dir=base_dir)
        except ScenarioError as exc:
            for p in exc.problems:
                problems.append(Problem(f"case {case.case_id}: {p.location}", p.message))
            continue
        data = sc.model_dump(mode="json", by_alias=True, exclude_unset=True)
        out.append(dataclasses.replace(case, data=data))
    if problems:
        raise ScenarioError(where, problems)
    return out


def scenario_known_keys(base: Mapping[str, Any], parent: tuple[str, ...]) -> list[str]:
    """Keys valid under ``parent`` (dotted path segments) of a scenario beyond those in
    ``base``: the schema's field names there, or under ``units.hydraulics.parameters``
    of the builtin FMU its parameter names (fmus.params.CircuitParameters)."""
    from cosim.scenario import schema_keys  # units by name and type (cosim.scenario.schema)

    return schema_keys(base, parent)
