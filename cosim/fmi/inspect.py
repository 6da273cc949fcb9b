"""`cosim fmu inspect`: what an FMU offers, and a suggested mapping onto the chassis ports.

:func:`inspect_fmu` reads an FMU's model description (never loads its binary; the archive
and this platform's binary are checked, cosim.fmi.description) into an :class:`FMUReport`:
FMI version, co-simulation capabilities (state rollback, variable communication step,
fixed step), parameters / inputs / outputs with units, and a suggested mapping onto our
ports, matched by causality, dimension (from the unit) and name. Two layouts are told
apart: an FMU of the whole circuit (variables numbered per cylinder, e.g.
``strut_3.stroke``: one unit, ports ``cylinder[1..6].*`` and ``tension.*``) and an FMU of
one strut (no cylinder numbers: one instance per cylinder, ``strut{i}`` with
``for: {i: 1..6}``, ports ``cylinder[{i}].*``). Besides displacement, velocity and force
it maps what the metrics and plots read when the FMU has it: gas pressure (``p_gas``),
oil flow (``oil_flow``) and the end-stop flag (``end_stop``).

Signs and offsets are read from each variable's description where it says
("extension positive" -> ``sign: -1``; a force "positive resisting compression" or
"compression positive" -> +1, "tension positive" -> -1; a flow "out of the cylinder" ->
-1; a "gauge" pressure -> ``offset: 101325``): such a port is marked *sure*, any other is
a *guess* to check (FMI has no sign attribute). :func:`render_report` prints it all,
ending with a YAML block ready to paste into a scenario.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path

from cosim.fmi.description import fixed_step_s, read_description, unit_of
from cosim.fmi.units import SIUnit, si_unit, unit_definitions

__all__ = ["FMUReport", "Suggestion", "inspect_fmu", "suggest_mapping", "render_report", "CHASSIS_PORTS"]

# our port quantity -> (causality, SI unit, FMI type) for what the mapping suggests
QUANTITIES: dict[str, tuple[str, str, str]] = {
    "displacement": ("input", "m", "Real"),
    "velocity": ("input", "m/s", "Real"),
    "force": ("output", "N", "Real"),
    "p_gas": ("output", "Pa", "Real"),
    "oil_flow": ("output", "m3/s", "Real"),
    "end_stop": ("output", "1", "Integer"),
}
_KINEMATIC = ("displacement", "velocity", "force")

# the circuit layout's ports the chassis connects: our hydraulic port -> (causality, SI unit)
CHASSIS_PORTS: dict[str, tuple[str, str]] = {}
for _i in range(1, 7):
    CHASSIS_PORTS[f"cylinder[{_i}].displacement"] = ("input", "m")
    CHASSIS_PORTS[f"cylinder[{_i}].velocity"] = ("input", "m/s")
    CHASSIS_PORTS[f"cylinder[{_i}].force"] = ("output", "N")
CHASSIS_PORTS.update({"tension.displacement": ("input", "m"), "tension.velocity": ("input", "m/s"),
                      "tension.force": ("output", "N")})

_QUANTITY_WORDS = {
    "displacement": {"displacement", "disp", "stroke", "x", "s", "position", "pos", "travel", "deflection",
                     "compression", "extension", "elongation", "srel", "length"},
    "velocity": {"velocity", "vel", "v", "speed", "rate", "sdot", "xdot", "vrel", "der"},
    "force": {"force", "f", "load", "frel"},
    "p_gas": {"pressure", "p", "gas", "pgas", "nitrogen"},
    "oil_flow": {"flow", "q", "oil", "flowrate", "qv"},
    "end_stop": {"stop", "contact", "end", "limit", "bump", "bottom", "top"},
}
_TENSION_WORDS = {"tension", "tensioner", "idler", "adjuster", "tensioning", "track"}
_CHASSIS_OUTPUTS = ("chassis.hull.x", "chassis.hull.z", "chassis.hull.vz", "chassis.hull.az", "chassis.hull.pitch",
                    "chassis.hull.pitch_rate", "chassis.hull.pitch_acc", "chassis.cylinder[1..6].displacement",
                    "chassis.cylinder[1..6].velocity", "chassis.tension.displacement",
                    "chassis.wheel[1..6].contact_force")
_NOT_MAIN_FORCE = {"friction", "stop", "seal", "gas", "oil", "spring", "damper", "damping", "contact"}
_P_ATM = 101325.0


@dataclass(frozen=True)
class Suggestion:
    """The vendor variable suggested for one of our ports (None: nothing fits).

    sign / offset: the mapping's (offset in our SI unit); sure: the sign (and offset)
    were read from the variable's description, not guessed; note: the conversion and why.
    """

    port: str
    variable: str | None
    unit: str | None
    sign: int = 1
    note: str = ""
    sure: bool = False
    offset: float = 0.0


@dataclass
class FMUReport:
    """What `cosim fmu inspect` shows (all read from modelDescription.xml).

    layout: ``circuit`` (one FMU for the six cylinders), ``strut`` (one strut: an instance
    per cylinder) or ``unknown`` (neither fits).
    """

    path: Path
    fmi_version: str
    model_name: str
    generation_tool: str
    model_identifier: str
    can_rollback: bool
    variable_step: bool
    fixed_step_s: float | None
    default_step_s: float | None
    variables: dict[str, list[tuple[str, str, str | None, str]]] = field(default_factory=dict)
    suggestions: list[Suggestion] = field(default_factory=list)
    layout: str = "circuit"
    unmapped_inputs: list[str] = field(default_factory=list)


def _tokens(name: str) -> list[str]:
    name = re.sub(r"([a-z])([A-Z])", r"\1_\2", name)
    return [t for t in re.split(r"[^A-Za-z0-9]+|(?<=[A-Za-z])(?=\d)|(?<=\d)(?=[A-Za-z])", name.lower()) if t]


def _numbers(name: str) -> list[int]:
    return [int(n) for n in re.findall(r"\d+", name)]


def _score(port: str, var, unit: SIUnit | None, want: SIUnit | None, *, numbered: bool) -> float | None:
    """How well vendor variable var fits port (None: it cannot); numbered: the cylinder number
    must be in the name (the circuit layout) or must not matter (one strut)."""
    group, _, quantity = port.rpartition(".")
    toks = set(_tokens(var.name))
    if want is not None and unit is not None and unit.dim != want.dim:
        return None
    if group == "tension":
        if not toks & _TENSION_WORDS:
            return None
    elif toks & _TENSION_WORDS:
        return None
    elif numbered:
        i = int(group[len("cylinder["):-1])
        if _numbers(var.name) != [i]:
            return None
    words = _QUANTITY_WORDS[quantity]
    score = 2.0 * len(toks & words)
    if (unit is None and want is not None and any(want.dim)) or quantity == "end_stop":
        score -= 1.0  # no unit to check: only the name speaks for it
        if not toks & words:
            return None
    if quantity == "displacement" and toks & _QUANTITY_WORDS["velocity"]:
        score -= 3.0  # 'stroke_rate' is a velocity
    if quantity == "force" and toks & _NOT_MAIN_FORCE:
        score -= 1.5
    if quantity == "p_gas" and "oil" in toks:
        score -= 2.0
    stripped = re.sub(r"\d+", "", var.name.lower())
    return score + difflib.SequenceMatcher(None, stripped, quantity).ratio()


def _says(d: str, *phrases: str) -> str | None:
    return next((p for p in phrases if p in d), None)


def read_sign(quantity: str, description: str) -> tuple[int, float, bool, str]:
    """(sign, offset in our SI unit, sure, why) of one port from the vendor variable's description."""
    d = " " + description.lower().replace("-", " ") + " "
    if quantity in ("displacement", "velocity"):
        hit = _says(d, "extension positive", "positive in extension", "positive when extending", "extending positive",
                    "positive extension")
        if hit:
            return -1, 0.0, True, f"sign read from the description: '{hit}' (sure)"
        hit = _says(d, "compression positive", "positive in compression", "positive when compressed",
                    "positive compression")
        if hit:
            return 1, 0.0, True, f"sign read from the description: '{hit}' (sure)"
    elif quantity == "force":
        hit = _says(d, "resisting compression", "resists compression", "compression positive", "positive in compression",
                    "pushes the rod out", "pushes apart", "positive pushing")
        if hit:
            return 1, 0.0, True, f"sign read from the description: '{hit}' (sure)"
        hit = _says(d, "tension positive", "positive in tension", "positive pulling", "pulls", "extension positive")
        if hit:
            return -1, 0.0, True, f"sign read from the description: '{hit}' (sure)"
    elif quantity == "oil_flow":
        hit = _says(d, "out of the cylinder", "out of the chamber", "leaving", "positive in compression", "outflow")
        if hit:
            return -1, 0.0, True, f"sign read from the description: '{hit}' (ours: into the chamber) (sure)"
        hit = _says(d, "into the cylinder", "into the chamber", "inflow")
        if hit:
            return 1, 0.0, True, f"sign read from the description: '{hit}' (sure)"
    elif quantity == "p_gas":
        hit = _says(d, "gauge", "relative", " rel ")
        if hit:
            return 1, _P_ATM, True, f"'{hit}' in the description: offset 101325 Pa to our absolute pressure (sure)"
        if "absolute" in d:
            return 1, 0.0, True, "'absolute' in the description, as ours (sure)"
        return 1, 0.0, False, "absolute or gauge not stated: ours is absolute (add offset: 101325 for gauge) (guess)"
    elif quantity == "end_stop":
        if re.search(r"\+1[^,;]*(compression|top)", d):
            return 1, 0.0, True, "+1 at the compression (top) stop, as ours (sure)"
        return 1, 0.0, False, "ours is +1 at the top (compression) stop, -1 at the bottom: check (guess)"
    if quantity in ("displacement", "velocity", "force", "oil_flow"):
        return 1, 0.0, False, "sign not stated: ours is compression positive (force pushing wheel and hull apart); " \
            "use sign: -1 if the vendor counts the other way (guess)"
    return 1, 0.0, False, "(guess)"


def _best(md, port: str, causality: str, unit: str, typ: str, defs, *, numbered: bool):
    want = si_unit(unit) if typ == "Real" else None
    best, best_score = None, None
    for v in md.modelVariables:
        vt = "Real" if v.type in ("Real", "Float64", "Float32") else "Integer" if v.type in ("Integer", "Int32") else None
        if v.causality != causality or vt != typ:
            continue
        s = _score(port, v, si_unit(unit_of(v), defs), want, numbered=numbered)
        if s is not None and (best_score is None or s > best_score):
            best, best_score = v, s
    return best


def _suggest(md, port: str, quantity: str, defs, *, numbered: bool) -> Suggestion:
    causality, unit, typ = QUANTITIES[quantity]
    best = _best(md, port, causality, unit, typ, defs, numbered=numbered)
    if best is None:
        return Suggestion(port, None, None, 1, f"no {causality} with a fitting name and unit ({unit})")
    sign, offset, sure, why = read_sign(quantity, best.description or "")
    vu_name = unit_of(best)
    vu = si_unit(vu_name, defs)
    conv = ("one to one" if typ != "Real" else
            f"{vu_name} -> {unit}: x {vu.factor:g}" if vu is not None and vu.factor != 1 else
            f"in {unit}" if vu is not None else "unit not declared: add unit: or gain:")
    return Suggestion(port, best.name, vu_name, sign, f"{conv}; {why}", sure, offset)


def suggest_mapping(md) -> tuple[str, list[Suggestion]]:
    """(layout, suggestions): the circuit layout's ports when the six cylinders' kinematic
    ports are all found by number, else one strut's (``cylinder[{i}].*``)."""
    defs = unit_definitions(md)
    circuit = [_suggest(md, port, port.rpartition(".")[2], defs, numbered=True) for port in CHASSIS_PORTS]
    cyl = [s for s in circuit if s.port.startswith("cylinder[")]
    if all(s.variable is not None for s in cyl):
        extra = [_suggest(md, f"cylinder[{i}].{q}", q, defs, numbered=True)
                 for q in ("p_gas", "oil_flow", "end_stop") for i in range(1, 7)]
        extra = [s for s in extra if s.variable is not None]
        return "circuit", circuit + extra
    strut = [_suggest(md, f"cylinder[{{i}}].{q}", q, defs, numbered=False) for q in QUANTITIES]
    if all(s.variable is not None for s in strut if s.port.rpartition(".")[2] in ("displacement", "force")):
        used: set[str] = set()
        out = []
        for s in strut:  # a variable plays one port (the kinematic ports first)
            if s.variable in used:
                s = Suggestion(s.port, None, None, 1, f"{s.variable!r} already plays another port")
            if s.variable is not None:
                used.add(s.variable)
            out.append(s)
        return "strut", [s for s in out if s.variable is not None or s.port.rpartition(".")[2] in _KINEMATIC]
    return ("unknown" if all(s.variable is None for s in cyl) else "circuit"), circuit


def inspect_fmu(path: str | Path) -> FMUReport:
    """Read an FMU's description into a report; FMUError (exit 2) for a missing/bad/non-CS file."""
    path = Path(path)
    md = read_description(path)
    cs = md.coSimulation
    rep = FMUReport(
        path=path, fmi_version=md.fmiVersion, model_name=md.modelName or "", generation_tool=md.generationTool or "",
        model_identifier=cs.modelIdentifier, can_rollback=bool(cs.canGetAndSetFMUstate),
        variable_step=bool(cs.canHandleVariableCommunicationStepSize), fixed_step_s=fixed_step_s(md),
        default_step_s=float(md.defaultExperiment.stepSize) if md.defaultExperiment is not None
        and md.defaultExperiment.stepSize else None)
    for v in md.modelVariables:
        group = {"calculatedParameter": "parameter", "structuralParameter": "parameter"}.get(v.causality, v.causality)
        if group in ("parameter", "input", "output", "independent"):
            rep.variables.setdefault(group, []).append((v.name, v.type, unit_of(v), v.description or ""))
    rep.layout, rep.suggestions = suggest_mapping(md)
    mapped = {s.variable for s in rep.suggestions if s.variable}
    rep.unmapped_inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.name not in mapped]
    return rep


def _yaml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _grouped(sugs: list[Suggestion]) -> list[tuple[str, Suggestion]]:
    """Merge cylinder[1..6] suggestions that follow one name template into one pattern line."""
    lines: list[tuple[str, Suggestion]] = []
    by_q: dict[str, list[Suggestion]] = {}
    for s in sugs:
        if s.port.startswith("cylinder[") and "{" not in s.port:
            by_q.setdefault(s.port.rpartition(".")[2], []).append(s)
        else:
            lines.append((s.port, s))
    cyl_lines = []
    for q, group in by_q.items():
        templates = set()
        for s in group:
            i = int(s.port[len("cylinder["):s.port.index("]")])
            if s.variable is None or _numbers(s.variable) != [i]:
                templates.add(None)
                continue
            templates.add((re.sub(rf"(?<!\d){i}(?!\d)", "{i}", s.variable), s.sign, s.unit, s.offset, s.sure))
        if len(templates) == 1 and None not in templates and len(group) == 6:
            tpl, sign, unit, offset, sure = next(iter(templates))
            first = group[0]
            cyl_lines.append((f"cylinder[1..6].{q}",
                              Suggestion(f"cylinder[1..6].{q}", tpl, unit, sign, first.note, sure, offset)))
        else:
            cyl_lines += [(s.port, s) for s in group]
    return cyl_lines + lines


def _entry(s: Suggestion) -> str:
    sign = ", sign: -1" if s.sign == -1 else ""
    offset = f", offset: {s.offset:g}" if s.offset else ""
    return f"{{variable: {_yaml_str(s.variable or '')}{sign}{offset}}}"


def render_report(rep: FMUReport) -> str:
    """The report as text, ending with a YAML block for the scenario's units (and connections)."""
    out = [f"FMU: {rep.path}",
           f"  FMI {rep.fmi_version} co-simulation, model {rep.model_name!r} ({rep.model_identifier})"
           + (f", generated by {rep.generation_tool}" if rep.generation_tool else ""),
           "capabilities:",
           f"  state rollback (get/set FMU state): {'yes' if rep.can_rollback else 'no: master algorithm iterative is refused'}",
           f"  variable communication step: {'yes' if rep.variable_step else 'no'}",
           f"  fixed step: {f'{rep.fixed_step_s:g} s (the macro step must be a whole multiple)' if rep.fixed_step_s else 'no'}"]
    if rep.default_step_s:
        out.append(f"  default experiment step: {rep.default_step_s:g} s")
    for group in ("parameter", "input", "output", "independent"):
        rows = rep.variables.get(group, [])
        if not rows:
            continue
        out.append(f"{group}s ({len(rows)}):")
        width = max(len(r[0]) for r in rows)
        for name, typ, unit, desc in rows:
            out.append(f"  {name:<{width}}  {typ:<8} {unit or '-':<8} {desc}")
    lines = _grouped(rep.suggestions)
    found = [s for _, s in lines if s.variable is not None]
    sure = [s for s in found if s.sure]
    out.append("")
    if rep.layout == "strut":
        out.append("# layout: ONE strut in this FMU -> use one instance per cylinder (strut{i}, for: {i: 1..6});")
        out.append("# each instance maps its variables onto cylinder[{i}]'s ports, the default connections do the rest")
    elif rep.layout == "unknown":
        out.append("# layout: no variable fits the chassis ports by name and unit: write the mapping by hand")
    else:
        out.append("# layout: one FMU for the six cylinders (variables numbered per cylinder)")
    out.append(f"# confidence: {len(found)} port(s) found by name and unit; signs of {len(sure)} read from the "
               f"descriptions (sure), {len(found) - len(sure)} guessed (check them: a wrong sign makes the run diverge)")
    out.append("# suggested mapping (check signs and units), paste into the scenario:")
    out.append("units:")
    if rep.layout == "strut":
        out.append("  strut{i}:")
        out.append("    for: {i: 1..6}          # one FMU instance per cylinder")
        unit_name = "strut{i}"
    else:
        out.append("  hydraulics:")
        unit_name = "hydraulics"
    out.append("    type: fmu")
    out.append(f"    path: {_yaml_str(str(rep.path))}")
    out.append("    mapping:")
    missing = []
    for key, s in lines:
        if s.variable is None:
            missing.append(s)
            continue
        out.append(f"      {key}: {_entry(s)}  # {s.note}")
    for s in missing:
        out.append(f"      # {s.port}: ?  ({s.note})")
    notes = []
    if not rep.can_rollback:
        notes.append("# master.algorithm: jacobi or gauss-seidel (the FMU cannot roll back)")
    if rep.fixed_step_s:
        notes.append(f"# master.macro_step_s: a whole multiple of {rep.fixed_step_s:g} s (fixed-step FMU)")
    if rep.layout == "strut":
        out.append("  chassis: {type: pybullet}")
        out.append("connections: [default]")
        has_tension = any(s.port.startswith("tension.") and s.variable for s in rep.suggestions)
        held = [] if has_tension else ["chassis.tension.force"]
        held += [f"{unit_name}.{v}" for v in rep.unmapped_inputs]
        if held:
            out.append("hold:                       # inputs nothing drives, left at their start values")
            for h in held:
                out.append(f"  - {_yaml_str(h)}")
        return "\n".join(out + notes) + "\n"
    if rep.unmapped_inputs:
        out.append("hold:                         # the FMU's other inputs: hold them, or set them by events")
        for v in rep.unmapped_inputs:
            out.append(f"  - {_yaml_str(f'{unit_name}.{v}')}")
    mapped = [k for k, s in lines if s.variable is not None and k.rpartition(".")[2] == "force"]
    out.append("outputs:")
    out.append("  variables:")
    for name in _CHASSIS_OUTPUTS + tuple(f"hydraulics.{k}" for k in mapped):
        out.append(f"    - {_yaml_str(name)}")
    return "\n".join(out + notes) + "\n"
