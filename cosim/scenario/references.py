"""The third pass: the scenario against its units' variables, every problem located.

:func:`resolve` takes a validated scenario and the variables of the units that could be
built (a unit missing from ``variables`` is skipped, its own problems are reported where
it was built) and returns what the master needs, as single names: the connections (the
``default`` entries adapted to the units present, explicit entries winning over them),
the event writes, the held inputs and the recorded columns, together with every problem:

* connections: both ends exist, the source is an output, the target an input, one
  driver per input (both ends named);
* events: each ``set`` name is an unconnected input of the right type (a Boolean input
  takes true/false, an Integer an integer, a Real a number); a ``mode`` writes each of its
  commands to every unit that has it (or to its ``unit``), and names the mode when no
  unit has any;
* ``hold``: each pattern matches inputs that nothing else drives;
* start values a unit's spec gives (an FMU's ``parameters``): each names a parameter or
  an input of the unit and has its type;
* every input of every unit is connected, written by an event at the start time, given
  a start value in its unit's spec, or held: otherwise one problem per unit naming the
  inputs (``units.<name>``);
* outputs: each listed name exists and can be recorded (an output, or an input that a
  connection or an event drives); the default list keeps what the units have.
"""
from __future__ import annotations

import difflib
import fnmatch
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from cosim.errors import Problem, ScenarioError
from cosim.patterns import expand_pattern, split_endpoint
from cosim.scenario.schema import DEFAULT_CONNECTIONS, DEFAULT_OUTPUTS, MODE_VALVES
from cosim.scenario.source import located

__all__ = [
    "VariableDesc",
    "Resolved",
    "resolve",
    "check_scenario",
    "expand_connections",
    "expand_outputs",
    "compress_names",
]


@dataclass(frozen=True)
class VariableDesc:
    """What the checks need to know of a unit's variable (cosim.units.base.VariableInfo has the same fields)."""

    causality: str  # input | output | parameter | local | ...
    type: str = "Real"  # Real | Integer | Boolean | String
    unit: str | None = None


@dataclass
class Resolved:
    """The scenario's system as single names (see :func:`resolve`).

    connections: (source 'unit.var', target 'unit.var', gain, offset, entry index; -1 for
    a default connection); events: (time_s, unit, variable, value) in time order; held:
    'unit.var' held at their start values; recorded: the recorded columns after 'time';
    chassis: the riding unit's name (None without one).
    """

    connections: list[tuple[str, str, float, float, int]] = field(default_factory=list)
    events: list[tuple[float, str, str, Any]] = field(default_factory=list)
    held: list[str] = field(default_factory=list)
    recorded: list[str] = field(default_factory=list)
    chassis: str | None = None


def _unknown(unit: str, var: str, known: Mapping[str, Any], causality: str | None = None) -> str:
    pool = [k for k, v in known.items() if causality is None or v.causality == causality] or list(known)
    close = difflib.get_close_matches(var, pool, n=3, cutoff=0.6)
    hint = f"; closest: {', '.join(close)}" if close else ""
    return f"unit '{unit}' has no variable '{var}'{hint}"


def _an(word: str) -> str:
    return f"a{'n' if word[:1] in 'aeiou' else ''} {word}"


def compress_names(names: list[str]) -> list[str]:
    """Names with one index differing written as a range: cylinder[1..6].force (for messages)."""
    groups: dict[tuple[str, str], list[int]] = {}
    order: list[tuple[str, str] | str] = []
    for n in names:
        m = re.fullmatch(r"(.*?)\[(\d+)\](.*)", n)
        if not m:
            order.append(n)
            continue
        key = (m.group(1), m.group(3))
        if key not in groups:
            groups[key] = []
            order.append(key)
        groups[key].append(int(m.group(2)))
    out = []
    for k in order:
        if isinstance(k, str):
            out.append(k)
            continue
        idx = sorted(set(groups[k]))
        runs, start = [], idx[0]
        for a, b in zip(idx, idx[1:] + [None]):
            if b != a + 1:
                runs.append(f"{start}" if start == a else f"{start}..{a}")
                start = b
        for r in runs:
            out.append(f"{k[0]}[{r}]{k[1]}")
    return out


def _default_connections(scenario: Any, variables: Mapping[str, Mapping[str, Any]], driven: set[str],
                         problems: list[Problem], entry_loc: tuple) -> list[tuple[str, str, float, float, int]]:
    out = []
    src = scenario.source
    for ch in scenario.chassis_names():
        cv = variables.get(ch)
        if cv is None:
            continue
        others = [n for n in scenario.unit_names() if n != ch and n in variables]
        for port, direction in DEFAULT_CONNECTIONS:
            d = cv.get(port)
            if direction == "out":
                if d is None or d.causality != "output":
                    continue
                for o in others:
                    v = variables[o].get(port)
                    target = f"{o}.{port}"
                    if v is not None and v.causality == "input" and target not in driven:
                        out.append((f"{ch}.{port}", target, 1.0, 0.0, -1))
            else:
                target = f"{ch}.{port}"
                if d is None or d.causality != "input" or target in driven:
                    continue
                sources = [o for o in others if getattr(variables[o].get(port), "causality", None) == "output"]
                if len(sources) > 1:
                    problems.append(located(src, entry_loc, f"default connection to {target}: {', '.join(sources)} "
                                            f"all have an output {port}; connect one explicitly"))
                elif sources:
                    out.append((f"{sources[0]}.{port}", target, 1.0, 0.0, -1))
    return out


def _link_problem(s: str, t: str, g: float, o: float, variables: Mapping[str, Mapping[str, Any]]) -> str | None:
    """Why one connection cannot carry values (types, units; cosim.connections' rules), or None."""
    from cosim.connections import Connection, validate_connections
    from cosim.errors import ConnectionError

    su, sv = split_endpoint(s)
    tu, tv = split_endpoint(t)
    try:
        validate_connections([Connection(s, t, g, o)], {su: {sv: variables[su][sv]}, tu: {tv: variables[tu][tv]}}
                             if su != tu else {su: {sv: variables[su][sv], tv: variables[tu][tv]}})
    except ConnectionError as exc:
        return str(exc)
    return None


def _type_ok(typ: str, value: Any) -> bool:
    if typ == "Boolean":
        return isinstance(value, bool)
    if typ == "Integer":
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def resolve(scenario: Any, variables: Mapping[str, Mapping[str, Any]],
            given: Any = ()) -> tuple[Resolved, list[Problem]]:
    """The scenario's system as single names, and every problem (module docstring).

    variables: per unit name, variable name -> VariableDesc / VariableInfo; given: names
    of units supplied ready-made (their spec's start values do not apply to them).
    """
    given = set(given)
    src = scenario.source
    problems: list[Problem] = []

    def add(loc: tuple, msg: str) -> None:
        problems.append(located(src, loc, msg))

    res = Resolved()
    chassis = scenario.chassis_names()
    res.chassis = chassis[0] if chassis else None

    # ---- connections: explicit entries first (they win over defaults), then the defaults
    explicit: list[tuple[str, str, float, float, int]] = []
    for i, entry in enumerate(scenario.connections):
        if entry == "default":
            continue
        for s, t in entry.pairs():
            explicit.append((s, t, entry.gain, entry.offset, i))
    driven_by: dict[str, int] = {}
    conns: list[tuple[str, str, float, float, int]] = []
    grouped: dict[tuple, list[tuple[str, str]]] = {}  # one problem per entry end and kind, its names compressed
    unbuilt = [n for n in scenario.unit_names() if n not in variables]  # their own problems are reported
    maybe_driven: set[str] = set()  # inputs a unit that could not be built may drive
    for s, t, g, o, i in explicit:
        ok = True
        if split_endpoint(s)[0] in unbuilt:
            maybe_driven.add(t)
        for end, name, want in (("from", s, "output"), ("to", t, "input")):
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                ok = False
                continue
            d = known.get(var)
            if d is None:
                grouped.setdefault((("connections", i, end), "unknown"), []).append(
                    (name, f"{name}: " + _unknown(unit, var, known)))
                ok = False
            elif d.causality != want:
                grouped.setdefault((("connections", i, end), d.causality), []).append(
                    (name, f"{name} is {_an(d.causality)}; '{end}' needs {_an(want)}"))
                ok = False
        if t in driven_by:
            j = driven_by[t]
            add(("connections", i), f"{t} is already driven by connections[{j}] ({[c for c in conns if c[1] == t][0][0]}"
                f" -> {t}); one driver per input")
            continue
        if ok:
            why = _link_problem(s, t, g, o, variables)
            if why:
                add(("connections", i), why)
                continue
            driven_by[t] = i
            conns.append((s, t, g, o, i))
    for (loc, _), items in grouped.items():
        rest = [n for n, _ in items[1:]]
        add(loc, items[0][1] + (f" (also {', '.join(compress_names(rest))})" if rest else ""))
    for i, entry in enumerate(scenario.connections):
        if entry == "default":
            conns += _default_connections(scenario, variables, set(driven_by), problems, ("connections", i))
            break
    res.connections = conns
    connected = {t for _, t, *_ in conns}

    # ---- events
    t0 = scenario.master.start_time_s
    written_at_start: set[str] = set()
    event_written: set[str] = set()
    for j, ev in sorted(enumerate(scenario.events), key=lambda x: x[1].time_s):
        if ev.mode is not None:
            targets = [ev.unit] if ev.unit is not None else [n for n in scenario.unit_names() if n in variables]
            writes: dict[str, Any] = {}
            for u in targets:
                known = variables.get(u, {})
                for var, val in MODE_VALVES[ev.mode].items():
                    d = known.get(var)
                    if d is not None and d.causality == "input" and f"{u}.{var}" not in connected:
                        writes[f"{u}.{var}"] = val
            if not writes and (ev.unit is None or ev.unit in variables):
                where = f"unit '{ev.unit}'" if ev.unit else "no unit"
                add(("events", j, "mode"), f"mode '{ev.mode}' writes {', '.join(MODE_VALVES[ev.mode])}, but {where} "
                    "has these inputs (unconnected); remove the event or name the unit that has them")
            items = [(name, val, ("events", j, "mode")) for name, val in writes.items()]
        else:
            items = []
            for key, val in (ev.set or {}).items():
                for name in expand_pattern(key):
                    items.append((name, val, ("events", j, "set", key)))
        for name, val, loc in items:
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                continue
            d = known.get(var)
            if d is None:
                add(loc, f"{name}: " + _unknown(unit, var, known, "input"))
                continue
            if d.causality != "input":
                add(loc, f"{name} is {_an(d.causality)}; events write inputs")
                continue
            if name in connected:
                add(loc, f"{name} is driven by a connection; events write only unconnected inputs")
                continue
            if not _type_ok(d.type, val):
                want = {"Boolean": "true or false", "Integer": "an integer"}.get(d.type, "a number")
                add(loc, f"{name} is a {d.type} input: write {want}, not {val!r}")
                continue
            res.events.append((ev.time_s, unit, var, val))
            event_written.add(name)
            if ev.time_s <= t0 + 1e-12:
                written_at_start.add(name)

    # ---- hold
    for j, pat in enumerate(scenario.hold):
        hits: list[str] = []
        for name in expand_pattern(pat):
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                hits = ["?"]
                continue
            if any(c in var for c in "*?"):
                found = [v for v, d in known.items() if fnmatch.fnmatchcase(v, var) and d.causality == "input"]
                if not found:
                    add(("hold", j), f"'{name}' matches no input of unit '{unit}'")
                hits += [f"{unit}.{v}" for v in found]
                continue
            d = known.get(var)
            if d is None:
                add(("hold", j), f"{name}: " + _unknown(unit, var, known, "input"))
            elif d.causality != "input":
                add(("hold", j), f"{name} is {_an(d.causality)}; hold lists inputs")
            else:
                hits.append(name)
        for name in hits:
            if name == "?":
                continue
            if name in connected:
                add(("hold", j), f"{name} is held but also driven by a connection; remove one")
            elif name in event_written:
                add(("hold", j), f"{name} is held but also written by an event; remove one")
            elif name not in res.held:
                res.held.append(name)

    # ---- start values the units' specs give (names, causality, type)
    for inst in scenario.unit_instances():
        known = variables.get(inst.name)
        if known is None or inst.name in given:
            continue  # (a unit given ready-made does not take its spec's start values)
        for pname, value in inst.spec.start_values().items():
            loc = ("units", inst.key, inst.spec.start_field, pname)
            who = f"{inst.name}: " if inst.binding else ""
            d = known.get(pname)
            if d is None:
                pool = {k: v for k, v in known.items() if v.causality in ("parameter", "input")}
                hint = _unknown(inst.name, pname, pool).partition("'" + pname + "'")[2]
                add(loc, f"{who}the unit has no parameter or input '{pname}'{hint}")
            elif d.causality not in ("parameter", "input", "structuralParameter"):
                add(loc, f"{who}'{pname}' is {_an(d.causality)}; only parameters and inputs take a value")
            elif not _type_ok(d.type, value) or (d.type == "Real" and isinstance(value, str)):
                want = {"Boolean": "true or false", "Integer": "an integer"}.get(d.type, "a number")
                add(loc, f"{who}'{pname}' is {d.type}: write {want}, not {value!r}")

    # ---- every input accounted for
    starts = {u.name: set(u.spec.start_values()) for u in scenario.unit_instances()}
    keys = {u.name: u.key for u in scenario.unit_instances()}
    held = set(res.held)
    for u in scenario.unit_names():
        known = variables.get(u)
        if known is None or (unbuilt and u in scenario.chassis_names() and "default" in scenario.connections):
            continue  # (the default connections of a unit that could not be built are unknown)
        loose = [v for v, d in known.items() if d.causality == "input" and f"{u}.{v}" not in connected
                 and f"{u}.{v}" not in maybe_driven
                 and f"{u}.{v}" not in written_at_start and f"{u}.{v}" not in held and v not in starts.get(u, ())]
        if loose:
            shown = ", ".join(compress_names(loose))
            later = [v for v in loose if f"{u}.{v}" in event_written]
            add(("units", keys[u]), f"unit '{u}': input(s) {shown} have no source: connect them, write them by an "
                f"event at the start time ({t0:g} s), give them a start value, or list them under hold (e.g. "
                f"hold: [\"{u}.{compress_names(loose)[0]}\"])"
                + (f"; {', '.join(compress_names(later))} only get a value from a later event" if later else "")
                + ("; the default connections found no other unit with these ports (an FMU with other names "
                   "needs a mapping onto ours: `cosim fmu inspect FILE.fmu` suggests one)"
                   if u in scenario.chassis_names() and "default" in scenario.connections else ""))

    # ---- recorded columns
    res.recorded = _recorded(scenario, variables, connected | event_written, add)
    return res, problems


def _recorded(scenario: Any, variables: Mapping[str, Mapping[str, Any]], driven: set[str], add) -> list[str]:
    names: list[str] = []

    def take(full: str) -> None:
        if full not in names:
            names.append(full)

    if scenario.outputs.variables is None:
        chassis = scenario.chassis_names()
        others = [n for n in scenario.unit_names() if n not in chassis]
        for pat in DEFAULT_OUTPUTS:
            unit, var_pat = pat.split(".", 1)
            for var in expand_pattern(var_pat):
                for u in (chassis if unit == "chassis" else others):
                    d = variables.get(u, {}).get(var)
                    if d is not None and d.causality == "output":
                        take(f"{u}.{var}")
        return names
    for j, pat in enumerate(scenario.outputs.variables):
        for name in expand_pattern(pat):
            unit, var = split_endpoint(name)
            known = variables.get(unit)
            if known is None:
                continue
            recordable = {v for v, d in known.items() if d.causality == "output" or f"{unit}.{v}" in driven}
            if any(c in var for c in "*?"):
                hits = [v for v in known if fnmatch.fnmatchcase(v, var) and v in recordable]
                if not hits:
                    add(("outputs", "variables", j), f"'{name}' matches no recordable variable of unit '{unit}' "
                        "(outputs, and inputs a connection or an event drives)")
                for v in hits:
                    take(f"{unit}.{v}")
            elif var not in known:
                add(("outputs", "variables", j), f"{name}: " + _unknown(unit, var, known, "output"))
            elif var not in recordable:
                add(("outputs", "variables", j), f"{name} is {_an(known[var].causality)} that nothing drives; "
                    "record outputs, or inputs a connection or an event drives")
            else:
                take(name)
    return names


def check_scenario(scenario: Any, variables: Mapping[str, Mapping[str, Any]],
                   extra_problems: list[Problem] | None = None) -> Resolved:
    """:func:`resolve`, raising ScenarioError with extra_problems (e.g. from building the
    units) and every reference problem together."""
    res, problems = resolve(scenario, variables)
    problems = list(extra_problems or []) + problems
    if problems:
        raise ScenarioError(scenario.source.path, problems)
    return res


def expand_connections(scenario: Any, variables: Mapping[str, Mapping[str, Any]]) -> list[tuple[str, str, float, float, int]]:
    """Every single connection as (source 'unit.var', target 'unit.var', gain, offset, entry index)."""
    return resolve(scenario, variables)[0].connections


def expand_outputs(scenario: Any, variables: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The recorded 'unit.var' names: patterns expanded, globs matched against the units' variables."""
    return resolve(scenario, variables)[0].recorded
