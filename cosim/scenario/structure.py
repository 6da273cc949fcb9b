"""The second pass over a scenario: what its sections say about each other.

After the schema (each section valid on its own) and before the units' variables are
known: every unit key expands to valid, unique names; every name a connection, event,
hold list, output list, feedthrough list or the algorithm refers to is a unit; the
``default`` connections have a chassis to connect; events lie within the run; the unit
types' own cross-section rules (e.g. the chassis' physics step divides the macro step).
All problems are returned at once as (key path, message).
"""
from __future__ import annotations

import re
from typing import Any

from cosim.patterns import expand_pattern, split_endpoint

__all__ = ["structure_problems", "UNIT_NAME_RE"]

UNIT_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _unit_of(name: str) -> str | None:
    try:
        return split_endpoint(name)[0]
    except ValueError:
        return None


def structure_problems(sc: Any, *, shortened: bool = False) -> list[tuple[tuple, str]]:
    """Every cross-section problem of a schema-valid Scenario (module docstring).

    shortened: the end time was overridden (``--set master.end_time_s``, ``cosim steps
    --end-time``): events after it are left out of the run instead of being a problem.
    """
    out: list[tuple[tuple, str]] = []
    names: list[str] = []
    where: dict[str, str] = {}
    ok_keys = True
    for key, spec in sc.units.items():
        try:
            inst = spec.instances(key)
        except ValueError as exc:
            out.append((("units", key), str(exc)))
            ok_keys = False
            continue
        for name, _, ispec in inst:
            if not UNIT_NAME_RE.match(name):
                out.append((("units", key), f"unit name {name!r}: letters, digits and '_' only, not starting with "
                            "a digit (no '.': it separates unit and variable)"))
                continue
            if name in where:
                out.append((("units", key), f"unit name {name!r} is also given by units.{where[name]}"))
                continue
            where[name] = key
            names.append(name)
            for loc, msg in ispec.scenario_problems(sc, key):
                if (loc, msg) not in out:
                    out.append((loc, msg))
    known = set(names)
    listing = ", ".join(names) or "none"

    def check(loc: tuple, ref: str) -> None:
        unit = _unit_of(ref)
        if unit is not None and ok_keys and unit not in known and unit != "*":
            out.append((loc, f"unknown unit '{unit}' in '{ref}'; units: {listing}"))

    chassis = [u.name for u in sc.unit_instances() if u.spec.rides] if ok_keys else []
    for i, entry in enumerate(sc.connections):
        if entry == "default":
            if ok_keys and not chassis:
                out.append((("connections", i), "'default' connects the chassis (a pybullet unit) with the units "
                            "that have its ports; this scenario has no chassis: write the connections"))
            continue
        seen: set[tuple] = set()
        for s, t in entry.pairs():
            for end, ref in (("from", s), ("to", t)):
                u = _unit_of(ref)
                if (end, u) not in seen:
                    seen.add((end, u))
                    check(("connections", i, end), ref)
    for j, pat in enumerate(sc.hold):
        try:
            refs = expand_pattern(pat)
            for ref in refs:
                split_endpoint(ref)
        except ValueError as exc:
            out.append((("hold", j), str(exc)))
            continue
        for ref in refs[:1]:
            check(("hold", j), ref)
    m = sc.master
    for j, ev in enumerate(sc.events):
        if ev.time_s > m.end_time_s + 1e-12 and not shortened:
            out.append((("events", j, "time_s"), f"the event at {ev.time_s:g} s is after the run's end "
                        f"(master.end_time_s = {m.end_time_s:g} s); it would never apply"))
        if ev.unit is not None and ok_keys and ev.unit not in known:
            out.append((("events", j, "unit"), f"unknown unit '{ev.unit}'; units: {listing}"))
        for key in ev.set or {}:
            check(("events", j, "set", key), expand_pattern(key)[0])
    for j, pat in enumerate(sc.outputs.variables or []):
        check(("outputs", "variables", j), expand_pattern(pat)[0])
    if isinstance(m.feedthrough, list) and ok_keys:
        for k, u in enumerate(m.feedthrough):
            if u not in known:
                out.append((("master", "feedthrough", k), f"unknown unit '{u}'; units: {listing}"))
    if ok_keys:
        for rel, msg in m.algorithm.unit_problems(names):
            out.append((("master", "algorithm", *rel), msg))
    for rel, msg in m.algorithm.master_problems(m.macro_step_s, m.extrapolation):
        out.append((("master", "algorithm", *rel), msg))
    if m.algorithm.variable_step:
        dt = sc.outputs.ride_sample_s
        k = round(dt / m.macro_step_s)
        if k < 1 or abs(k * m.macro_step_s - dt) > 1e-9 * dt:
            out.append((("outputs", "ride_sample_s"), f"{dt:g} s must be a whole multiple of master.macro_step_s "
                        f"({m.macro_step_s:g} s): the variable-step master stops on every point of this grid"))
    return out
