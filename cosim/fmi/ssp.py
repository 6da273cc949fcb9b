"""Export a scenario's system as SSP 1.0 (SystemStructure.ssd + the FMUs), for other masters.

:func:`export_ssp` writes one ``.ssp`` archive with one component per unit:

* an FMU unit: its FMU as it is (``builtin``: built on demand), one file per FMU in
  ``resources/`` shared by all its instances (``resources/strut.fmu`` for ``strut{i}``);
* a chassis unit: the PyBullet chassis as an FMU (fmus.chassis_fmu), built for its
  parameters, the scenario's road and speed (km/h -> m/s) and its track;
* ``resources/<unit>.ssv``: each component's start values (SSP parameter sets): every
  start value the run gives the unit (its parameters, the start values flowed from the
  chassis' static compression, cosim.scenario.assemble) and every event at the start
  time, whichever unit it writes (a chassis' tension force too). Nothing is dropped: a
  start value SSP cannot carry is an error. Every set is named ``start``: a master that
  applies parameter sets by name (ecos: ``sim.init(t0, "start")``) applies them all;
* ``SystemStructure.ssd``: the components with their connected and started connectors
  (name, kind, type, unit), one connection per single scenario connection with an
  ``ssc:LinearTransformation`` (factor, offset) where it is not the identity, the
  DefaultExperiment (start/stop time) and an annotation with the master settings and
  each unit's internal step.

A unit with a mapping is exported at the vendor FMU's own names: each connection's
gain/offset is composed with the mapping's (cosim.fmi.mapping), so the SSP needs no
adapter. What SSP cannot carry is refused (cosim.errors.ScenarioError, located): events
after the start time (SSP has no schedule) and scripted units (no FMU). An existing
archive is not overwritten unless ``force``.

Signs and units: the FMUs' own; SI for ours (docs/architecture.md).
"""
from __future__ import annotations

import math
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.dom import minidom
from xml.etree import ElementTree as ET

from cosim.errors import BadInput, Problem, RunFailed, ScenarioError

__all__ = ["export_ssp", "SSPExport", "SSD_NS", "SSC_NS", "SSV_NS", "START_SET"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
_TYPE_TAG = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}
# every component's start values are one named parameter set (ecos applies a set by name: init(t0, "start"))
START_SET = "start"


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


def _located(scenario: Any, loc: tuple, msg: str) -> Problem:
    from cosim.scenario import format_location

    return Problem(format_location(loc), msg, scenario.source.line(loc))


def _resource(inst: Any) -> str:
    """The archive name of a unit's FMU: the unit's name, or for instances the key without placeholders."""
    import re

    if inst.binding:
        return re.sub(r"\{[^}]*\}", "", inst.key).strip("_") or "unit"
    return inst.name


def export_ssp(scenario: Any, out: str | Path, *, force: bool = False) -> SSPExport:
    """Write the scenario's system (one component per unit, connections, start values) to out (.ssp).

    scenario: a loaded cosim.scenario.Scenario; out: the archive to write (folders
    created); force: replace an existing archive. Raises ScenarioError (located) for what
    SSP cannot carry or the units refuse, BadInput for a bad or existing out.
    """
    from cosim.fmi.description import read_fmu_variables
    from cosim.scenario import assemble, split_endpoint
    from fmus.build import FMUBuildError
    from fmus.chassis_fmu import build_chassis_fmu_isolated

    out = Path(out)
    if out.suffix != ".ssp":
        raise BadInput(f"--out {out}: an SSP archive ends in .ssp")
    if out.exists() and not force:
        raise BadInput(f"--out {out}: the file exists; give another name or --force to replace it")
    if out.exists() and out.is_dir():
        raise BadInput(f"--out {out}: is a folder; give the .ssp file to write")
    m = scenario.master
    problems = []
    for j, ev in enumerate(scenario.events):
        if ev.time_s > m.start_time_s + 1e-12:
            problems.append(_located(scenario, ("events", j, "time_s"),
                                     f"an event at {ev.time_s:g} s cannot be exported: SSP has no schedule (only "
                                     f"start values); remove it or move it to the start time {m.start_time_s:g} s"))
    for inst in scenario.unit_instances():
        if inst.spec.type not in ("fmu", "pybullet"):
            problems.append(_located(scenario, ("units", inst.key), f"unit {inst.name!r} is {inst.spec.type}: it has "
                                     "no FMU to export; only fmu and pybullet units can be exported"))
    if problems:
        raise ScenarioError(scenario.source.path, problems)
    # the same checks and start values as a run (mapping, references, flowed start values)
    asm = assemble(scenario)
    try:
        comps: dict[str, dict[str, Any]] = {}
        for inst in scenario.unit_instances():
            u = asm.units[inst.name]
            if inst.spec.type == "fmu":
                fmu_unit = getattr(u, "inner", u)
                vars_ = read_fmu_variables(fmu_unit.path)
                comps[inst.name] = {"kind": "fmu", "path": Path(fmu_unit.path), "resource": _resource(inst),
                                    "variables": {k: (v.causality, v.type, v.unit) for k, v in vars_.items()},
                                    "ports": dict(getattr(u, "ports", {}) or {}), "start": dict(fmu_unit.parameters)}
            else:
                comps[inst.name] = {"kind": "chassis", "spec": inst.spec, "resource": inst.name,
                                    "variables": {k: (v.causality, v.type, v.unit) for k, v in u.variables().items()},
                                    "ports": {}, "start": {}}
    finally:
        asm.terminate()
    for t, unit, var, value in asm.resolved.events:  # at the start time (later ones were refused): start values
        c = comps[unit]
        p = c["ports"].get(var)
        c["start"][p.variable if p else var] = value if p is None or p.type != "Real" else (value - p.offset) / p.gain

    def fmu_side(ref: str) -> tuple[str, str, float, float]:
        """unit, FMU variable and the map ours = G * fmu + O at one end."""
        unit, var = split_endpoint(ref)
        p = comps[unit]["ports"].get(var)
        return (unit, p.variable, p.gain, p.offset) if p else (unit, var, 1.0, 0.0)

    conns = []
    for s, t, g, o, _ in asm.resolved.connections:
        su, sv, sg, so = fmu_side(s)
        tu, tv, tg, to = fmu_side(t)
        # target_fmu = (g * (sg * source_fmu + so) + o - to) / tg
        factor = g * sg / tg
        offset = (g * so + o - to) / tg + 0.0  # + 0.0: no "-0.0" in the file
        conns.append((f"{su}.{sv}", f"{tu}.{tv}", factor, offset))

    with tempfile.TemporaryDirectory(prefix="cosim_ssp_") as tmp:
        for name, c in comps.items():
            if c["kind"] != "chassis":
                continue
            spec = c["spec"]
            try:
                c["path"] = build_chassis_fmu_isolated(Path(tmp) / name, params=spec.chassis_parameters(scenario),
                                                       road=scenario.road.to_chassis_road(), track=spec.track)
            except FMUBuildError as exc:
                raise RunFailed(f"the chassis FMU of unit {name!r} could not be built: {exc}") from None
        ssd = _ssd(scenario, comps, conns, asm.substeps)
        out.parent.mkdir(parents=True, exist_ok=True)
        part = out.with_suffix(".ssp.part")
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ssd)
            written: set[str] = set()
            for name, c in comps.items():
                res = f"resources/{c['resource']}.fmu"
                if res not in written:
                    z.write(c["path"], res)
                    written.add(res)
                if c["start"]:
                    z.writestr(f"resources/{name}.ssv", _ssv(name, c["start"], c["variables"]))
        part.replace(out)
    return SSPExport(out, m.macro_step_s, m.start_time_s, m.end_time_s, conns)


def _ssd(scenario: Any, comps: dict[str, dict[str, Any]], conns: list[tuple[str, str, float, float]],
         substeps: dict[str, int]) -> bytes:
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    ET.register_namespace("ssv", SSV_NS)
    root = ET.Element(_q(SSD_NS, "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.display_name, "generationTool": "hydrocosim cosim export-ssp"})
    system = ET.SubElement(root, _q(SSD_NS, "System"), {"name": scenario.display_name})
    elements = ET.SubElement(system, _q(SSD_NS, "Elements"))
    used: dict[str, set[str]] = {u: set() for u in comps}
    for s, t, _, _ in conns:
        used[s.partition(".")[0]].add(s.partition(".")[2])
        used[t.partition(".")[0]].add(t.partition(".")[2])
    for name, c in comps.items():
        variables, start = c["variables"], c["start"]
        comp = ET.SubElement(elements, _q(SSD_NS, "Component"),
                             {"name": name, "type": "application/x-fmu-sharedlibrary",
                              "source": f"resources/{c['resource']}.fmu"})
        connectors = ET.SubElement(comp, _q(SSD_NS, "Connectors"))
        for var in sorted(used[name] | set(start), key=list(variables).index):
            causality, typ, unit = variables[var]
            kind = causality if causality in ("input", "output", "parameter") else "parameter"
            conn = ET.SubElement(connectors, _q(SSD_NS, "Connector"), {"name": var, "kind": kind})
            ET.SubElement(conn, _q(SSC_NS, _TYPE_TAG.get(typ, "Real")), {"unit": unit} if unit and typ == "Real" else {})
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
    master = ET.SubElement(ann, "Master", {"macroStepSize": repr(m.macro_step_s), "algorithm": m.algorithm.type,
                                           "extrapolation": m.extrapolation})
    for name in comps:
        ET.SubElement(master, "Unit", {"name": name, "stepSize": repr(m.macro_step_s / substeps.get(name, 1))})
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(indent="  ", encoding="UTF-8")


def _ssv(name: str, start: dict[str, Any], variables: dict[str, tuple]) -> bytes:
    ET.register_namespace("ssv", SSV_NS)
    root = ET.Element(_q(SSV_NS, "ParameterSet"), {"version": "1.0", "name": START_SET})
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
