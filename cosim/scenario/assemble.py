"""A validated scenario made into a system: units built, references resolved, start values flowed.

:func:`assemble` builds every unit the scenario names (each type's spec, cosim.units.registry;
units given by the caller are used as they are), collects every unit's problems, checks
the references against all the variables it could read (cosim.scenario.references) and
raises one :class:`cosim.errors.ScenarioError` with everything found, after releasing the
units already built. On success the :class:`Assembly` holds the units in the scenario's
order, the resolved connections, events, held and recorded names, and each unit's
sub-steps. Start values flow along connections: an FMU input driven from an output whose
start the source's spec knows (the chassis' static cylinder compression) starts at
``gain * value + offset`` unless the scenario gives it a value.
"""
from __future__ import annotations

import contextlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from cosim.errors import BadInput, Problem, ScenarioError
from cosim.patterns import split_endpoint
from cosim.scenario.references import Resolved, resolve
from cosim.units.unit_spec import UnitContext

__all__ = ["Assembly", "assemble"]


@dataclass
class Assembly:
    """The scenario's system, ready for cosim.master (see :func:`assemble`).

    units: name -> unit, in the scenario's order; resolved: connections, events, held,
    recorded; substeps: unit name -> sub-steps per macro step (only those > 1); owned: the
    names of the units assemble built (terminate releases only those).
    """

    scenario: Any
    units: dict[str, Any]
    resolved: Resolved
    substeps: dict[str, int] = field(default_factory=dict)
    owned: list[str] = field(default_factory=list)

    def connections(self) -> list[Any]:
        from cosim.connections import Connection

        return [Connection(s, t, g, o) for s, t, g, o, _ in self.resolved.connections]

    def events(self) -> list[Any]:
        from cosim.master import Event

        return [Event(time_s=t, unit=u, variable=v, value=val) for t, u, v, val in self.resolved.events]

    def terminate(self) -> None:
        """Release the units assemble built (idempotent; errors of a unit's terminate are dropped)."""
        for name in self.owned:
            with contextlib.suppress(Exception):
                self.units[name].terminate()


def assemble(scenario: Any, units: Mapping[str, Any] | None = None) -> Assembly:
    """The scenario's system; ScenarioError (exit 2) with every problem (module docstring).

    units: prebuilt units by name (tests, custom Python units) used instead of building
    those entries; names the scenario does not have are BadInput.
    """
    given = dict(units or {})
    instances = scenario.unit_instances()
    names = [u.name for u in instances]
    stray = [n for n in given if n not in names]
    if stray:
        raise BadInput(f"units given for {', '.join(stray)}, which the scenario does not name (units: "
                       f"{', '.join(names)})", field="units")
    built: dict[str, Any] = {}
    problems: list[Problem] = []
    owned: list[str] = []
    ctxs = {u.name: UnitContext(name=u.name, key=u.key, scenario=scenario, binding=u.binding) for u in instances}
    try:
        for inst in instances:
            if inst.name in given:
                built[inst.name] = given[inst.name]
                continue
            try:
                built[inst.name] = inst.spec.build(ctxs[inst.name])
                owned.append(inst.name)
            except ScenarioError as exc:
                problems += exc.problems
            problems += ctxs[inst.name].problems
        variables = {n: dict(u.variables()) for n, u in built.items()}
        res, more = resolve(scenario, variables, given=given)
        problems = _merge_instances(problems + more, instances)
        if problems:
            raise ScenarioError(scenario.source.path, problems)
        asm = Assembly(scenario=scenario, units={n: built[n] for n in names}, resolved=res, owned=owned)
        specs = {u.name: u.spec for u in instances}
        for n in names:
            m = specs[n].substeps(ctxs[n], built[n])
            if m > 1:
                asm.substeps[n] = m
        _flow_start_values(asm, specs, ctxs)
        return asm
    except BaseException:
        for n in owned:
            with contextlib.suppress(Exception):
                built[n].terminate()
        raise


def _merge_instances(problems: list[Problem], instances: list[Any]) -> list[Problem]:
    """One problem for the instances of one unit key that share it ("strut1 .. strut6: FMU file not found")."""
    keys: dict[str, list[str]] = {}
    for u in instances:
        if u.binding:
            keys.setdefault(u.key, []).append(u.name)
    merged: dict[tuple, list[str]] = {}
    order: list[tuple] = []
    for p in problems:
        name, sep, rest = p.message.partition(": ")
        key = next((k for k, ns in keys.items() if name in ns and p.location.startswith(f"units.{k}")), None)
        ident = (p.location, rest, p.line) if key and sep else (p.location, p.message, p.line, id(p))
        if ident not in merged:
            merged[ident] = []
            order.append(ident)
        merged[ident].append(name if key and sep else "")
    out = []
    for ident in order:
        names = [n for n in merged[ident] if n]
        if not names:
            out.append(Problem(ident[0], ident[1], ident[2]))
            continue
        key = ident[0].split(".")[1]
        every = names == keys.get(key)
        who = f"{names[0]} .. {names[-1]} (every instance)" if every and len(names) > 2 else ", ".join(names)
        out.append(Problem(ident[0], f"{who}: {ident[1]}", ident[2]))
    return out


def _flow_start_values(asm: Assembly, specs: Mapping[str, Any], ctxs: Mapping[str, UnitContext]) -> None:
    """Start values along connections into units assemble built (module docstring)."""
    initial = {n: specs[n].initial_outputs(ctxs[n]) for n in asm.units}
    flowed: dict[str, dict[str, Any]] = {}
    for s, t, g, o, _ in asm.resolved.connections:
        su, sv = split_endpoint(s)
        tu, tv = split_endpoint(t)
        x = initial[su].get(sv)
        if x is None or tu not in asm.owned or tv in specs[tu].start_values():
            continue
        if hasattr(asm.units[tu], "add_start_values"):
            flowed.setdefault(tu, {})[tv] = g * x + o
    for u, values in flowed.items():
        asm.units[u].add_start_values(values)
