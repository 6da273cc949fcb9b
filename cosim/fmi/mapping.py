"""Mapping a vendor FMU's variables onto the hydraulic unit's ports (docs/architecture.md names).

A scenario swaps in another hydraulic FMU by naming it and a mapping, keyed by our port
names (index patterns allowed, cosim.patterns), each entry naming the vendor's variable.
An FMU of the whole circuit maps its numbered variables; an FMU of one strut is used once
per cylinder (``for:``) and each instance maps its variables onto that cylinder's ports::

    units:
      hydraulics:                     # one FMU for the six cylinders
        type: fmu
        path: amesim_circuit.fmu
        mapping:
          cylinder[1..6].displacement: {variable: "strut_{i}.stroke", sign: -1}
          cylinder[1..6].force: {variable: "strut_{i}.force", sign: -1}
          cylinder[1..6].p_oil: {variable: "strut_{i}.pressure", offset: 101325}

    units:
      strut{i}:                       # one FMU of one strut, six instances
        for: {i: 1..6}
        type: fmu
        path: one_strut.fmu
        mapping:
          cylinder[{i}].displacement: {variable: rod_displacement, sign: -1}
          cylinder[{i}].force: {variable: rod_force}

Conversion (one affine map per port, ours = G * vendor + O, SI on our side):

* default: from the vendor's declared unit (or ``unit:``, overriding it), read from the
  model description's UnitDefinitions or cosim.fmi.units.KNOWN_UNITS:
  ``G = sign * factor``, ``O = sign * unit_offset + offset``;
* explicit: ``gain:`` given -> ``G = gain``, ``O = offset`` (no unit check, no sign).

``sign: -1`` is the extension-positive vendor (their stroke and force point the other
way). Inputs are written as ``vendor = (ours - O) / G``. ``offset`` is in our SI unit
(e.g. 101325 Pa: a vendor's gauge pressure read as our absolute one).

Checks, each naming both sides: our port unknown (closest names), vendor variable
missing (closest names), causality mismatch (our input must be the vendor's input,
our output its output), type mismatch (Boolean/Integer ports map one to one, no gain),
incompatible dimension, unknown or undeclared vendor unit without an explicit gain.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from pydantic import Field, model_validator

from cosim.fmi.units import SIUnit, dim_text, si_unit
from cosim.spec import SpecModel

__all__ = ["PortMapSpec", "PortMap", "MappingProblem", "resolve_mapping", "hydraulic_ports", "expand_entry"]


class PortMapSpec(SpecModel):
    """One mapping entry: which vendor variable plays one of our ports, and how to convert."""

    variable: str = Field(description="the vendor FMU's variable; with an index pattern in the key use {i} "
                          "(e.g. 'strut_{i}.force') or the same [a..b] range")
    sign: Literal[1, -1] = Field(1, description="-1: the vendor counts the other way (extension positive)")
    unit: str | None = Field(None, description="the vendor variable's unit, overriding the declared one "
                             "(mm, bar, kN, ...)")
    gain: float | None = Field(None, description="explicit ours = gain * vendor + offset (replaces unit "
                               "conversion and sign)")
    offset: float = Field(0.0, description="added on our side, in our SI unit (e.g. 101325 Pa gauge -> absolute)")

    @model_validator(mode="after")
    def _explicit_alone(self) -> "PortMapSpec":
        if self.gain is not None and (self.sign != 1 or self.unit is not None):
            raise ValueError("give either gain (explicit conversion) or unit/sign (conversion from units), not both")
        if self.gain == 0:
            raise ValueError("gain must not be 0 (an input is written as (ours - offset) / gain)")
        return self


@dataclass(frozen=True)
class PortMap:
    """One resolved port: ours = gain * vendor + offset.

    port: our name; variable: the vendor's name; causality/type: shared; unit: our SI
    unit; vendor_unit: the vendor's unit name.
    """

    port: str
    variable: str
    causality: str
    type: str
    gain: float
    offset: float
    unit: str | None
    vendor_unit: str | None

    @property
    def is_identity(self) -> bool:
        return self.gain == 1.0 and self.offset == 0.0


@dataclass(frozen=True)
class MappingProblem:
    """A mapping entry that cannot be used: key (the YAML key) and what is wrong."""

    key: str
    message: str


def hydraulic_ports() -> dict[str, tuple[str, str, str]]:
    """Our hydraulic unit's ports: name -> (causality, type, SI unit) from fmus.physics.interface."""
    from fmus.physics.interface import INPUTS, OUTPUTS

    out = {p.name: ("input", p.kind, p.unit) for p in INPUTS}
    out.update({p.name: ("output", p.kind, p.unit) for p in OUTPUTS})
    return out


def expand_entry(key: str, variable: str) -> list[tuple[str, str]]:
    """(our name, vendor name) pairs of one entry (cosim.patterns: a {i} in the variable takes
    the key's first range); ValueError when the two sides do not match up."""
    from cosim.patterns import expand_together

    return [(a, b) for a, b in expand_together([key, variable])]


def _an(word: str) -> str:
    return f"a{'n' if word[:1] in 'aeiou' else ''} {word}"


def resolve_mapping(
    mapping: Mapping[str, PortMapSpec],
    vendor: Mapping[str, object],
    *,
    definitions: Mapping[str, SIUnit] | None = None,
    fmu: str = "the FMU",
) -> tuple[list[PortMap], list[MappingProblem]]:
    """Resolve a scenario's mapping against the vendor's variables.

    mapping: our port (pattern) -> PortMapSpec; vendor: the FMU's variables by name
    (cosim.units.base.VariableInfo); definitions: its unit definitions; fmu: its name in
    messages. Returns the resolved ports and every problem (each names both sides).
    """
    from cosim.connections import closest

    ports = hydraulic_ports()
    out: list[PortMap] = []
    problems: list[MappingProblem] = []
    used: dict[str, str] = {}

    def add(pm: PortMap) -> None:
        if pm.variable in used:
            problems.append(MappingProblem(key, f"hydraulics port {pm.port} <- {fmu} variable {pm.variable!r}: "
                                           f"{pm.variable!r} already plays {used[pm.variable]}"))
            return
        used[pm.variable] = pm.port
        out.append(pm)
    for key, spec in mapping.items():
        try:
            pairs = expand_entry(key, spec.variable)
        except ValueError as exc:
            problems.append(MappingProblem(key, str(exc)))
            continue
        for ours, theirs in pairs:
            where = f"hydraulics port {ours} <- {fmu} variable {theirs!r}"
            if ours not in ports:
                problems.append(MappingProblem(key, f"{ours} is not a port of the hydraulic unit "
                                               f"(closest: {', '.join(closest(ours, ports))})"))
                continue
            causality, typ, unit = ports[ours]
            v = vendor.get(theirs)
            if v is None:
                pool = [n for n, x in vendor.items() if getattr(x, "causality", None) == causality] or list(vendor)
                problems.append(MappingProblem(key, f"{where}: {fmu} has no variable {theirs!r} "
                                               f"(closest {causality}s: {', '.join(closest(theirs, pool))})"))
                continue
            if v.causality != causality:
                problems.append(MappingProblem(key, f"{where}: wrong causality, {ours} is {_an(causality)} of the "
                                               f"hydraulic unit but {theirs!r} is {_an(v.causality)} of {fmu}"))
                continue
            if typ != "Real" or v.type != "Real":
                if typ != v.type and not (typ == "Boolean" and v.type == "Integer"):
                    problems.append(MappingProblem(key, f"{where}: type mismatch, {ours} is {typ} but {theirs!r} is {v.type}"))
                    continue
                if spec.gain is not None or spec.offset or spec.sign != 1:
                    problems.append(MappingProblem(key, f"{where}: {typ} ports map one to one (no gain, offset or sign)"))
                    continue
                add(PortMap(ours, theirs, causality, typ, 1.0, 0.0, unit or None, v.unit))
                continue
            if spec.gain is not None:
                add(PortMap(ours, theirs, causality, typ, float(spec.gain), float(spec.offset), unit, spec.unit or v.unit))
                continue
            vunit_name = spec.unit or v.unit
            mine = si_unit(unit or "1")
            if vunit_name is None:
                if mine is not None and any(mine.dim):
                    problems.append(MappingProblem(key, f"{where}: {theirs!r} declares no unit but {ours} is in "
                                                   f"{unit}; give the vendor's unit (unit: mm) or an explicit gain"))
                    continue
                vu = si_unit("1")
            else:
                vu = si_unit(vunit_name, definitions)
                if vu is None:
                    problems.append(MappingProblem(key, f"{where}: unit {vunit_name!r} of {theirs!r} is neither defined "
                                                   f"in {fmu}'s UnitDefinitions nor a known unit; give gain/offset"))
                    continue
            assert mine is not None and vu is not None
            if not mine.compatible(vu):
                problems.append(MappingProblem(key, f"{where}: incompatible units, {ours} is in {unit} "
                                               f"({dim_text(mine.dim)}) but {theirs!r} is in {vunit_name} "
                                               f"({dim_text(vu.dim)})"))
                continue
            g = spec.sign * vu.factor
            o = spec.sign * vu.offset + spec.offset
            add(PortMap(ours, theirs, causality, typ, g, o, unit, vunit_name))
    return out, problems
