"""Export a scenario's system structure as SSP 1.0 (SystemStructure.ssd + the FMUs), for other masters.

:func:`export_ssp` writes one ``.ssp`` archive:

* ``resources/hydraulics.fmu``: the scenario's FMU as it is (``builtin``: built on demand);
* ``resources/chassis.fmu``: the PyBullet chassis as an FMU (fmus.chassis_fmu), built for
  the scenario's chassis parameters, road, track and speed (km/h -> m/s);
* ``resources/<unit>.ssv``: start values (SSP parameter sets): the hydraulic FMU's
  parameters, its cylinder displacements at the chassis' static compression (what
  run_scenario does) and the scenario's events at the start time;
* ``SystemStructure.ssd``: both components with their connected connectors (name,
  kind, type, unit), one connection per expanded scenario connection with an
  ``ssc:LinearTransformation`` (factor, offset) where it is not the identity, the
  DefaultExperiment (start/stop time) and an annotation with the master settings.

A scenario with ``units.hydraulics.mapping`` is exported at the vendor FMU's own names:
each connection's gain/offset is composed with the mapping's (cosim.fmi.mapping), so the SSP
needs no adapter. What SSP cannot carry is refused (cosim.errors.ScenarioError, located):
events after the start time (SSP has no schedule).

Signs and units: the FMUs' own; SI for ours (docs/architecture.md).
"""
from __future__ import annotations

import contextlib
import math
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.dom import minidom
from xml.etree import ElementTree as ET

from cosim.errors import BadInput, Problem, RunFailed, ScenarioError

__all__ = ["export_ssp", "SSPExport", "SSD_NS", "SSC_NS", "SSV_NS"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_TYPE_TAG = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}


@dataclass
class SSPExport:
    """What export_ssp wrote: the archive, the macro step a master should use (s), the
    simulated span (s), and the connections as (source 'unit.var', target 'unit.var', factor, offset)."""

    path: Path
    macro_step_s: float
    start_time_s: float
    end_time_s: float
    connections: list[tuple[str, str, float, float]]


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _located(scenario: Any, loc: tuple, msg: str) -> ScenarioError:
    from cosim.scenario import _fmt_loc

    return ScenarioError(scenario.source.path, [Problem(_fmt_loc(loc), msg, scenario.source.line(loc))])


def _hydraulic_fmu(scenario: Any) -> Path:
    from cosim.fmi.description import fmu_problem
    from cosim.run import builtin_fmu_path

    spec = scenario.units.hydraulics
    if spec.path == "builtin":
        return builtin_fmu_path()
    why = fmu_problem(spec.path)
    if why:
        raise _located(scenario, ("units", "hydraulics", "path"), why)
    return Path(spec.path)


def _ports(scenario: Any, fmu: Path) -> dict[str, Any]:
    """Our port name -> PortMap (mapping) for a mapped hydraulic FMU; {} otherwise."""
    from cosim.fmi.units import unit_definitions
    from cosim.fmi.mapping import resolve_mapping
    from cosim.fmi.description import read_description, read_fmu_variables

    mapping = scenario.units.hydraulics.mapping
    if not mapping:
        return {}
    ports, problems = resolve_mapping(mapping, read_fmu_variables(fmu), definitions=unit_definitions(read_description(fmu)),
                                      fmu=fmu.name)
    if problems:  # hydraulics_variables reports these with lines; this is a fallback
        raise BadInput("; ".join(f"{p.key}: {p.message}" for p in problems))
    return {p.port: p for p in ports}


def export_ssp(scenario: Any, out: str | Path) -> SSPExport:
    """Write the scenario's system (hydraulic FMU + chassis FMU, connections, start values) to out (.ssp).

    scenario: a loaded cosim.scenario.Scenario; out: the archive to write (folders created).
    Raises ScenarioError (located) for what SSP cannot carry or the FMUs refuse.
    """
    from cosim.run import build_units
    from cosim.scenario import expand_connections, split_endpoint
    from cosim.fmi.description import read_fmu_variables
    from cosim.fmi.vendor import apply_capabilities
    from fmus.build import FMUBuildError
    from fmus.chassis_fmu import build_chassis_fmu_isolated

    out = Path(out)
    if out.suffix != ".ssp":
        raise BadInput(f"--out {out}: an SSP archive ends in .ssp")
    fmu = _hydraulic_fmu(scenario)
    scenario = apply_capabilities(scenario, fmu)
    m = scenario.master
    for j, ev in enumerate(scenario.events):
        if ev.time_s > m.start_time_s + 1e-12:
            raise _located(scenario, ("events", j, "time_s"),
                           f"an event at {ev.time_s:g} s cannot be exported: SSP has no schedule (only start values); "
                           f"remove it or move it to the start time {m.start_time_s:g} s")
    # the same checks and start values as a run (mapping, references, static compression)
    units = build_units(scenario, fmu)
    try:
        hyd_unit, ch_unit = units["hydraulics"], units["chassis"]
        hyd_vars = read_fmu_variables(fmu)
        ch_vars = ch_unit.variables()
        ports = _ports(scenario, fmu)
        fmu_start = dict(getattr(hyd_unit, "inner", hyd_unit).parameters)
    finally:
        for u in units.values():
            with contextlib.suppress(Exception):
                u.terminate()
    for ev in scenario.events:  # at the start time: start values
        for name, value in ev.writes().items():
            unit, var = split_endpoint(name)
            if unit == "hydraulics":
                p = ports.get(var)
                fmu_start[p.variable if p else var] = value if p is None or p.type != "Real" else (value - p.offset) / p.gain

    def fmu_side(ref: str) -> tuple[str, str, float, float]:
        """unit, FMU variable and the map ours = G * fmu + O at one end."""
        unit, var = split_endpoint(ref)
        p = ports.get(var) if unit == "hydraulics" else None
        return (unit, p.variable, p.gain, p.offset) if p else (unit, var, 1.0, 0.0)

    conns = []
    for s, t, g, o, _ in expand_connections(scenario):
        su, sv, sg, so = fmu_side(s)
        tu, tv, tg, to = fmu_side(t)
        # target_fmu = (g * (sg * source_fmu + so) + o - to) / tg
        factor = g * sg / tg
        offset = (g * so + o - to) / tg + 0.0  # + 0.0: no "-0.0" in the file
        conns.append((f"{su}.{sv}", f"{tu}.{tv}", factor, offset))

    ch_params = scenario.units.chassis.parameters.model_copy(update={"speed_m_per_s": scenario.speed_kmh / 3.6})
    with tempfile.TemporaryDirectory(prefix="cosim_ssp_") as tmp:
        try:
            ch_fmu = build_chassis_fmu_isolated(Path(tmp), params=ch_params, road=scenario.road.to_chassis_road(),
                                               track=scenario.units.chassis.track)
        except FMUBuildError as exc:
            raise RunFailed(f"the chassis FMU could not be built: {exc}") from None
        info = {"hydraulics": (fmu, {k: (v.causality, v.type, v.unit) for k, v in hyd_vars.items()}, fmu_start),
                "chassis": (ch_fmu, {k: (v.causality, v.type, v.unit) for k, v in ch_vars.items()}, {})}
        ssd = _ssd(scenario, info, conns)
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_suffix(".ssp.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            for name, (path, variables, start) in info.items():
                z.write(path, f"resources/{_fmu_file(name, path)}")
                if start:
                    z.writestr(f"resources/{name}.ssv", _ssv(name, start, variables))
        part.replace(out)
    return SSPExport(out, m.macro_step_s, m.start_time_s, m.end_time_s, conns)


def _fmu_file(unit: str, path: Path) -> str:
    """The FMU's name inside the archive: one per unit (resources/hydraulics.fmu, resources/chassis.fmu)."""
    return f"{unit}.fmu"


def _ssd(scenario: Any, info: dict[str, Any], conns: list[tuple[str, str, float, float]]) -> bytes:
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    ET.register_namespace("ssv", SSV_NS)
    root = ET.Element(_q(SSD_NS, "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.display_name, "generationTool": "hydrocosim cosim export-ssp"})
    system = ET.SubElement(root, _q(SSD_NS, "System"), {"name": scenario.display_name})
    elements = ET.SubElement(system, _q(SSD_NS, "Elements"))
    used: dict[str, set[str]] = {u: set() for u in info}
    for s, t, _, _ in conns:
        used[s.partition(".")[0]].add(s.partition(".")[2])
        used[t.partition(".")[0]].add(t.partition(".")[2])
    for name, (path, variables, start) in info.items():
        comp = ET.SubElement(elements, _q(SSD_NS, "Component"),
                             {"name": name, "type": "application/x-fmu-sharedlibrary",
                              "source": f"resources/{_fmu_file(name, path)}"})
        connectors = ET.SubElement(comp, _q(SSD_NS, "Connectors"))
        for var in sorted(used[name] | set(start), key=list(variables).index):
            causality, typ, unit = variables[var]
            kind = causality if causality in ("input", "output", "parameter") else "parameter"
            c = ET.SubElement(connectors, _q(SSD_NS, "Connector"), {"name": var, "kind": kind})
            ET.SubElement(c, _q(SSC_NS, _TYPE_TAG.get(typ, "Real")), {"unit": unit} if unit and typ == "Real" else {})
        if start:
            pb = ET.SubElement(ET.SubElement(comp, _q(SSD_NS, "ParameterBindings")), _q(SSD_NS, "ParameterBinding"),
                               {"source": f"resources/{name}.ssv"})
            pb.set("type", "application/x-ssp-parameter-set")
    cons = ET.SubElement(system, _q(SSD_NS, "Connections"))
    for s, t, factor, offset in conns:
        su, _, sv = s.partition(".")
        tu, _, tv = t.partition(".")
        c = ET.SubElement(cons, _q(SSD_NS, "Connection"),
                          {"startElement": su, "startConnector": sv, "endElement": tu, "endConnector": tv})
        if factor != 1.0 or offset != 0.0:
            ET.SubElement(c, _q(SSC_NS, "LinearTransformation"), {"factor": repr(factor), "offset": repr(offset)})
    m = scenario.master
    ET.SubElement(root, _q(SSD_NS, "DefaultExperiment"),
                  {"startTime": repr(m.start_time_s), "stopTime": repr(m.end_time_s)})
    ann = ET.SubElement(ET.SubElement(root, _q(SSD_NS, "Annotations")), _q(SSC_NS, "Annotation"),
                        {"type": "org.hydrocosim.master"})
    ET.SubElement(ann, "Master", {"macroStepSize": repr(m.macro_step_s), "algorithm": m.algorithm.type,
                                  "extrapolation": m.extrapolation,
                                  "hydraulicsStepSize": repr(scenario.units.hydraulics.step_s or m.macro_step_s)})
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _ssv(name: str, start: dict[str, Any], variables: dict[str, tuple]) -> bytes:
    ET.register_namespace("ssv", SSV_NS)
    root = ET.Element(_q(SSV_NS, "ParameterSet"), {"version": "1.0", "name": f"{name}-start"})
    params = ET.SubElement(root, _q(SSV_NS, "Parameters"))
    for var, value in start.items():
        typ = variables[var][1]
        p = ET.SubElement(params, _q(SSV_NS, "Parameter"), {"name": var})
        if typ == "Boolean":
            ET.SubElement(p, _q(SSV_NS, "Boolean"), {"value": "true" if value else "false"})
        elif typ == "Integer":
            ET.SubElement(p, _q(SSV_NS, "Integer"), {"value": str(int(value))})
        else:
            if not math.isfinite(float(value)):
                raise BadInput(f"{name}.{var}: start value {value!r} is not finite")
            ET.SubElement(p, _q(SSV_NS, "Real"), {"value": repr(float(value))})
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")
