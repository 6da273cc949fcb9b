"""`cosim fmu inspect`: what an FMU offers, and a suggested mapping onto the chassis ports.

:func:`inspect_fmu` reads an FMU's model description (never loads its binary) into an
:class:`FMUReport`: FMI version, co-simulation capabilities (state rollback, variable
communication step, fixed step), parameters / inputs / outputs with units, and for each
port the chassis exchanges with the hydraulic unit (``cylinder[i].displacement`` and
``.velocity`` in, ``cylinder[i].force`` out, ``tension.*``) the vendor variable that
fits best by causality, dimension (from its unit) and name. :func:`render_report`
prints it, ending with a YAML block (``units.hydraulics`` with its ``mapping``, see
cosim.fmi.mapping) ready to paste into a scenario.

Guessing is only a start: the sign is read from the variable's description
("extension positive" -> ``sign: -1``) when it says, otherwise left at +1 with a comment.
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from pathlib import Path

from cosim.fmi.description import fixed_step_s, read_description, unit_of
from cosim.fmi.units import SIUnit, si_unit, unit_definitions

__all__ = ["FMUReport", "Suggestion", "inspect_fmu", "suggest_mapping", "render_report", "CHASSIS_PORTS"]

# our hydraulic port -> (causality, SI unit) for the ports the chassis connects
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
}
_TENSION_WORDS = {"tension", "tensioner", "idler", "adjuster", "tensioning", "track"}
_CHASSIS_OUTPUTS = ("chassis.hull.x", "chassis.hull.z", "chassis.hull.vz", "chassis.hull.az", "chassis.hull.pitch",
                    "chassis.hull.pitch_rate", "chassis.hull.pitch_acc", "chassis.cylinder[1..6].displacement",
                    "chassis.cylinder[1..6].velocity", "chassis.tension.displacement",
                    "chassis.wheel[1..6].contact_force")
_NOT_MAIN_FORCE = {"friction", "stop", "seal", "gas", "oil", "spring", "damper", "damping", "contact"}


@dataclass(frozen=True)
class Suggestion:
    """The vendor variable suggested for one of our ports (None: nothing fits)."""

    port: str
    variable: str | None
    unit: str | None
    sign: int = 1
    note: str = ""


@dataclass
class FMUReport:
    """What `cosim fmu inspect` shows (all read from modelDescription.xml)."""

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


def _tokens(name: str) -> list[str]:
    name = re.sub(r"([a-z])([A-Z])", r"\1_\2", name)
    return [t for t in re.split(r"[^A-Za-z0-9]+|(?<=[A-Za-z])(?=\d)|(?<=\d)(?=[A-Za-z])", name.lower()) if t]


def _numbers(name: str) -> list[int]:
    return [int(n) for n in re.findall(r"\d+", name)]


def _score(port: str, var, unit: SIUnit | None, want: SIUnit) -> float | None:
    """How well vendor variable var fits port (None: it cannot)."""
    group, _, quantity = port.rpartition(".")
    toks = set(_tokens(var.name))
    if unit is not None and unit.dim != want.dim:
        return None
    if group == "tension":
        if not toks & _TENSION_WORDS:
            return None
    else:
        i = int(group[len("cylinder["):-1])
        if toks & _TENSION_WORDS or _numbers(var.name) != [i]:
            return None
    words = _QUANTITY_WORDS[quantity]
    score = 2.0 * len(toks & words)
    if unit is None:
        score -= 1.0  # no unit to check: only the name speaks for it
        if not toks & words:
            return None
    if quantity == "displacement" and toks & _QUANTITY_WORDS["velocity"]:
        score -= 3.0  # 'stroke_rate' is a velocity
    if quantity == "force" and toks & _NOT_MAIN_FORCE:
        score -= 1.5
    stripped = re.sub(r"\d+", "", var.name.lower())
    return score + difflib.SequenceMatcher(None, stripped, quantity).ratio()


def _sign(description: str) -> tuple[int, str]:
    d = description.lower().replace("-", " ")
    if "extension positive" in d or "tension positive" in d or "positive in extension" in d:
        return -1, "description says extension/tension positive"
    if "compression positive" in d or "positive in compression" in d:
        return 1, "description says compression positive"
    return 1, "sign not stated: use -1 if the vendor counts extension positive"


def suggest_mapping(md) -> list[Suggestion]:
    """For each chassis port the best-fitting vendor variable (see module docstring)."""
    defs = unit_definitions(md)
    out = []
    for port, (causality, unit) in CHASSIS_PORTS.items():
        want = si_unit(unit)
        best, best_score = None, None
        for v in md.modelVariables:
            if v.causality != causality or v.type not in ("Real", "Float64", "Float32"):
                continue
            vu = si_unit(unit_of(v), defs)
            s = _score(port, v, vu, want)
            if s is not None and (best_score is None or s > best_score):
                best, best_score = v, s
        if best is None:
            out.append(Suggestion(port, None, None, 1, f"no {causality} with a fitting name and unit ({unit})"))
            continue
        sign, why = _sign(best.description or "")
        vu_name = unit_of(best)
        vu = si_unit(vu_name, defs)
        conv = (f"{vu_name} -> {unit}: x {vu.factor:g}" if vu is not None and vu.factor != 1 else
                f"in {unit}" if vu is not None else "unit not declared: add unit: or gain:")
        out.append(Suggestion(port, best.name, vu_name, sign, f"{conv}; {why}"))
    return out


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
    rep.suggestions = suggest_mapping(md)
    return rep


def _yaml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _grouped(sugs: list[Suggestion]) -> list[tuple[str, Suggestion]]:
    """Merge cylinder[1..6] suggestions that follow one name template into one pattern line."""
    lines: list[tuple[str, Suggestion]] = []
    by_q: dict[str, list[Suggestion]] = {}
    for s in sugs:
        if s.port.startswith("cylinder["):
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
            templates.add((re.sub(rf"(?<!\d){i}(?!\d)", "{i}", s.variable), s.sign, s.unit))
        if len(templates) == 1 and None not in templates and len(group) == 6:
            tpl, sign, unit = next(iter(templates))
            first = group[0]
            cyl_lines.append((f"cylinder[1..6].{q}", Suggestion(f"cylinder[1..6].{q}", tpl, unit, sign, first.note)))
        else:
            cyl_lines += [(s.port, s) for s in group]
    return cyl_lines + lines


def render_report(rep: FMUReport) -> str:
    """The report as text, ending with a YAML block for a scenario's units.hydraulics."""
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
    out.append("")
    out.append("# suggested mapping (check signs and units), paste into the scenario:")
    out.append("units:")
    out.append("  hydraulics:")
    out.append("    type: fmu")
    out.append(f"    path: {_yaml_str(str(rep.path))}")
    out.append("    mapping:")
    missing = []
    for key, s in _grouped(rep.suggestions):
        if s.variable is None:
            missing.append(s)
            continue
        sign = ", sign: -1" if s.sign == -1 else ""
        out.append(f"      {key}: {{variable: {_yaml_str(s.variable)}{sign}}}  # {s.note}")
    for s in missing:
        out.append(f"      # {s.port}: ?  ({s.note})")
    notes = []
    if not rep.can_rollback:
        notes.append("# master.algorithm: jacobi or gauss-seidel (the FMU cannot roll back)")
    if rep.fixed_step_s:
        notes.append(f"# master.macro_step_s: a whole multiple of {rep.fixed_step_s:g} s (fixed-step FMU)")
    mapped = [k for k, s in _grouped(rep.suggestions) if s.variable is not None and k.rpartition(".")[2] == "force"]
    out.append("outputs:")
    out.append("  variables:")
    for name in _CHASSIS_OUTPUTS + tuple(f"hydraulics.{k}" for k in mapped):
        out.append(f"    - {_yaml_str(name)}")
    return "\n".join(out + notes) + "\n"

