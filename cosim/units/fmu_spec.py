"""``type: fmu``: an FMI 2.0/3.0 co-simulation FMU as a scenario unit, optionally a vendor's
FMU seen through a port mapping.

Fields: ``path`` (the .fmu, relative to the scenario file, or ``builtin``: the project's
hydropneumatic FMU built on demand into the cache, :func:`builtin_fmu_path`),
``parameters`` (start values), ``step_s`` (the unit's internal step: the master gives it
whole sub-steps), ``mapping`` (cosim.fmi.mapping: our port names onto the vendor's
variables) and ``for`` (several instances, cosim.units.unit_spec: one extraction of the
file, one FMU instance each).

The rule for values (stated once, here and in the schema): **parameters are in the FMU's
own names and units**, as its model description declares them (`cosim fmu inspect`
lists them). A vendor's ``damping`` in N.s/mm is written in N.s/mm. The mapping converts
only its ports: a start value given under one of our port names (``cylinder[1].
displacement``, SI, compression positive) is converted into the vendor's variable, unit
and sign; every other name is passed to the FMU as written. Inputs may be given a start
value the same way (it then counts as set, see the scenario's input rule).

Checked before anything is instantiated, every problem located under ``units.<name>``:
the file (cosim.fmi.description: archive, FMI version, co-simulation, this platform's
binary), the mapping (both sides named), each parameter (exists, is a parameter or an
input, type, a finite number inside the min/max the description declares; for the
project's own FMU also fmus.params.CircuitParameters' own rules), the capabilities the
scenario's algorithm needs (``iterative`` rolls back) and a fixed-step FMU's step
(``step_s`` equal to it, the macro step a whole multiple of it).
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Literal, Union

from pydantic import Field, ValidationInfo, field_validator

from cosim.errors import CosimError, Problem
from cosim.fmi.mapping import PortMapSpec
from cosim.units.unit_spec import UnitContext, UnitSpec

__all__ = ["FmuUnitSpec", "builtin_fmu_path", "resolve_path"]


def builtin_fmu_path() -> Path:
    """The project's hydropneumatic FMU, built on demand into the cache.

    Cache: $COSIM_CACHE_DIR or ~/.cache/hydrocosim, one folder per source digest, so a
    changed physics source builds a new FMU. A file lock keeps parallel runs (sweeps) from
    building the same FMU twice. Raises fmus.build.FMUBuildError if building fails.
    """
    from fmus.build import FMU_NAME, build_fmu, source_digest

    root = Path(os.environ.get("COSIM_CACHE_DIR") or Path.home() / ".cache" / "hydrocosim")
    folder = root / "fmu" / source_digest()[:16]
    dest = folder / f"{FMU_NAME}.fmu"
    if dest.exists():
        return dest
    folder.mkdir(parents=True, exist_ok=True)
    import fcntl

    with open(folder / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not dest.exists():
                built = build_fmu(folder, force=False)
                if built != dest:
                    os.replace(built, dest)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return dest


def resolve_path(value: Any, info: ValidationInfo) -> Any:
    """Resolve a relative path against the scenario file's folder (context 'base_dir')."""
    if isinstance(value, (str, Path)) and str(value) != "builtin":
        p = Path(value).expanduser()
        base = (info.context or {}).get("base_dir")
        if not p.is_absolute():
            p = (Path(base) if base is not None else Path.cwd()) / p
        return p.resolve()
    return value


_DESCRIPTIONS: dict[tuple[str, float], Any] = {}


def _description(path: Path):
    """The model description of path, read once per file version (N instances, one read)."""
    from cosim.fmi.description import read_description

    key = (os.path.realpath(path), os.path.getmtime(path))
    md = _DESCRIPTIONS.get(key)
    if md is None:
        md = _DESCRIPTIONS[key] = read_description(path)
    return md


def _is_ours(md: Any) -> bool:
    """Whether md describes the project's hydropneumatic FMU (built by fmus.build, here or elsewhere)."""
    from fmus.build import FMU_NAME

    return md.modelName == FMU_NAME and getattr(md, "author", None) == "hydrocosim"


class FmuUnitSpec(UnitSpec):
    """An FMU unit (FMI 2.0/3.0 co-simulation); see the module docstring for the value rule."""

    type: Literal["fmu"] = "fmu"
    path: Union[Literal["builtin"], Path] = Field(
        "builtin",
        description="FMU file, relative to the scenario file; 'builtin' = the project's "
        "hydropneumatic FMU, built on demand into the cache (COSIM_CACHE_DIR).",
    )
    parameters: dict[str, Union[bool, int, float, str]] = Field(
        default_factory=dict,
        description="Start values by name, in the FMU's own names and units as its model description declares "
        "them (`cosim fmu inspect`); with a mapping, a name of ours (a mapped port) is given in our SI unit and "
        "sign and converted. Inputs given here count as set.",
    )
    step_s: float | None = Field(
        None, gt=0, description="Internal step the unit takes inside each macro step (s); default: the macro step."
    )
    mapping: dict[str, PortMapSpec] = Field(
        default_factory=dict,
        description="Another vendor's FMU in place of ours: our port name (index patterns allowed) -> "
        "{variable, sign, unit | gain, offset}; see cosim.fmi.mapping and `cosim fmu inspect`.",
    )

    _abs_path = field_validator("path", mode="before")(resolve_path)

    @field_validator("parameters", mode="before")
    @classmethod
    def _finite(cls, v: Any) -> Any:
        if isinstance(v, dict):
            bad = [k for k, x in v.items() if isinstance(x, float) and not math.isfinite(x)]
            if bad:
                raise ValueError(f"{', '.join(map(str, bad))}: a parameter is a finite number "
                                 f"(got {', '.join(repr(v[k]) for k in bad)})")
        return v

    def start_values(self) -> dict[str, Any]:
        return dict(self.parameters)

    # ---------------------------------------------------------------- building
    def fmu_path(self, ctx: UnitContext) -> Path:
        """The FMU file (builtin: built on demand); ScenarioError located at its path."""
        from cosim.fmi.description import fmu_problem
        from fmus.build import FMUBuildError

        if self.path == "builtin":
            try:
                return builtin_fmu_path()
            except (CosimError, FMUBuildError) as exc:
                raise ctx.fail([ctx.problem(("path",), f"building the builtin FMU failed: {exc}")]) from None
        why = fmu_problem(self.path)
        if why:
            raise ctx.fail([ctx.problem(("path",), why)])
        return Path(self.path)

    def variables(self, ctx: UnitContext, path: Path) -> tuple[dict[str, Any], list[Problem], dict[str, Any]]:
        """(variables as the scenario sees them, mapping problems, resolved ports by our name)."""
        from cosim.fmi.description import variable_infos
        from cosim.fmi.mapping import resolve_mapping
        from cosim.fmi.units import unit_definitions

        md = _description(path)
        vendor = variable_infos(md)[0]
        if not self.mapping:
            return vendor, [], {}
        from cosim.units.mapped import mapped_variables  # a mapped FMU's module: only with a mapping

        ports, problems = resolve_mapping(self.mapping, vendor, definitions=unit_definitions(md), fmu=path.name)
        located = [ctx.problem(("mapping", p.key), p.message) for p in problems]
        return mapped_variables(vendor, ports), located, {p.port: p for p in ports}

    def _parameter_problems(self, ctx: UnitContext, md: Any, variables: dict[str, Any]) -> list[Problem]:
        """Values outside the min/max the description declares, and the builtin FMU's own rules (names
        and types of all start values are checked with the references, cosim.scenario.references)."""
        out: list[Problem] = []
        described = {v.name: v for v in md.modelVariables}
        for pname, value in self.parameters.items():
            d, v = variables.get(pname), described.get(pname)
            if d is None or v is None or d.type != "Real" or isinstance(value, (bool, str)):
                continue
            for bound, too_far, word in ((v.min, lambda a, b: a < b, "at least"), (v.max, lambda a, b: a > b, "at most")):
                try:
                    b = float(bound) if bound is not None else None
                except (TypeError, ValueError):
                    b = None
                if b is not None and too_far(float(value), b):
                    out.append(ctx.problem(("parameters", pname), f"'{pname}' = {value!r} must be {word} {b:g}"
                                           + (f" {d.unit}" if d.unit else "") + " (the FMU's declared range)"))
        if self.path == "builtin" or _is_ours(md):
            out += self._builtin_parameter_problems(ctx)
        return out

    def _builtin_parameter_problems(self, ctx: UnitContext) -> list[Problem]:
        """The builtin FMU's parameters against fmus.params.CircuitParameters (its ranges and rules)."""
        from pydantic import ValidationError

        from fmus.params import CircuitParameters

        known = {k: v for k, v in self.parameters.items() if k in CircuitParameters.model_fields}
        try:
            CircuitParameters(**known)
        except ValidationError as exc:
            out = []
            for err in exc.errors(include_url=False):
                name = str(err["loc"][0]) if err["loc"] else ""
                msg = err["msg"].removeprefix("Value error, ")
                rel = ("parameters", name) if name in known else ("parameters",)
                out.append(ctx.problem(rel, f"{name + ': ' if name and name not in known else ''}{msg}"
                                       + (f" (got {err['input']!r})" if name in known else "")))
            return out
        return []

    def _capability_problems(self, ctx: UnitContext, md: Any, path: Path) -> list[Problem]:
        from cosim.fmi.description import fixed_step_s

        out: list[Problem] = []
        m = ctx.scenario.master
        name = path.name
        if m.algorithm.type == "iterative" and not md.coSimulation.canGetAndSetFMUstate:
            from cosim.scenario.source import located

            out.append(located(ctx.scenario.source, ("master", "algorithm"),
                               f"'iterative' rolls every unit back each macro step, but the FMU of unit "
                               f"{ctx.name!r} ({name}) does not declare canGetAndSetFMUstate; use jacobi or "
                               "gauss-seidel"))
        fixed = fixed_step_s(md)
        if fixed:
            if self.step_s is not None and not math.isclose(self.step_s, fixed, rel_tol=1e-9):
                out.append(ctx.problem(("step_s",), f"the FMU ({name}) takes only its fixed step {fixed:g} s, not "
                                       f"{self.step_s:g} s; remove step_s or set it to the fixed step"))
            k = m.macro_step_s / fixed
            if round(k) < 1 or abs(k - round(k)) > 1e-6 * max(1.0, k):
                from cosim.scenario.source import located

                out.append(located(ctx.scenario.source, ("master", "macro_step_s"),
                                   f"macro_step_s = {m.macro_step_s:g} s is not a whole multiple of the fixed step "
                                   f"{fixed:g} s of unit {ctx.name!r}'s FMU ({name}): e.g. "
                                   f"{max(1, round(k)) * fixed:g} s"))
        return out

    def build(self, ctx: UnitContext) -> Any:
        path = self.fmu_path(ctx)
        md = _description(path)
        variables, problems, _ = self.variables(ctx, path)
        if problems:  # without the mapping the unit's variables are unknown
            raise ctx.fail(problems)
        ctx.problems.extend(self._parameter_problems(ctx, md, variables))
        ctx.problems.extend(self._capability_problems(ctx, md, path))
        # start values with a name the unit lacks are left to the references' check (located, closest names)
        writable = ("parameter", "input", "structuralParameter")
        starts = {k: v for k, v in self.parameters.items()
                  if k in variables and variables[k].causality in writable}
        try:
            if self.mapping:
                from cosim.units.mapped import MappedFMUUnit

                return MappedFMUUnit(path, mapping=self.mapping, name=ctx.name, parameters=starts)
            from cosim.units.fmu import FMUUnit

            return FMUUnit(path, name=ctx.name, parameters=starts)
        except CosimError as exc:  # the checks above should leave nothing; a located fallback all the same
            raise ctx.fail([ctx.problem(("path",), str(exc))]) from None

    def substeps(self, ctx: UnitContext, unit: Any) -> int:
        from cosim.fmi.description import fixed_step_s

        h = ctx.scenario.master.substep_reference_s
        md = getattr(unit, "md", None)  # a unit given ready-made may not be an FMU
        step = (fixed_step_s(md) if md is not None else None) or self.step_s
        if step is not None and step < h:
            return max(1, math.ceil(h / step - 1e-9))  # the internal step never exceeds the one asked for
        return 1
