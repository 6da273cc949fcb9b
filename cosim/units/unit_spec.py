"""The base of a unit type's YAML spec: one entry of a scenario's ``units`` section.

A unit type is a :class:`UnitSpec` subclass with a ``type`` literal (the YAML tag), its
own fields, and :meth:`UnitSpec.build` turning the spec into a :class:`cosim.units.base.Unit`
(raising :class:`cosim.errors.ScenarioError` with every problem located under
``units.<name>``). The registry (cosim.units.registry) lists the types; the scenario's
``units`` union is built from it.

Instances: a unit key with placeholders and a ``for`` binding stands for several units
of one spec, ``strut{i}: {for: {i: 1..6}, type: fmu, path: strut.fmu}`` is ``strut1`` ..
``strut6`` (cosim.patterns). In each instance every ``{i}`` of the spec's strings (path,
mapping keys and variables, parameter names) is replaced by the instance's value, so a
mapping ``cylinder[{i}].force: {variable: rod_force}`` maps strut3's force onto
``cylinder[3].force``.

Roles a type may declare (class attributes): ``leads`` (steps first in gauss-seidel's
default order: the multibody side whose kinematics drive the others), ``rides`` (the
chassis: the ride metrics, the divergence watch and the ``default`` connections are
about it; it takes the scenario's road and speed).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Union

from pydantic import Field

from cosim.errors import Problem, ScenarioError
from cosim.patterns import expand_bindings, placeholders, substitute
from cosim.spec import SpecModel

__all__ = ["UnitSpec", "UnitContext", "IndexValues"]

IndexValues = Union[int, str, list[int]]


@dataclass(frozen=True)
class UnitContext:
    """What a unit spec may know when it builds: its names, the scenario, where it is written.

    name: the unit's (instance's) name; key: its key under ``units`` (the template for
    instances); binding: the instance's placeholder values; scenario: the whole
    validated scenario (master settings, road, speed); source: its SourceMap.
    """

    name: str
    key: str
    scenario: Any
    binding: Mapping[str, int] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)  # found while building, the unit still built

    @property
    def loc(self) -> tuple:
        return ("units", self.key)

    def problem(self, rel: tuple, message: str) -> Problem:
        """A Problem at units.<key>.<rel...>, with the instance named when there are several."""
        from cosim.scenario.source import located

        prefix = f"{self.name}: " if self.binding else ""
        return located(self.scenario.source, self.loc + tuple(rel), prefix + message)

    def fail(self, problems: list[Problem]) -> ScenarioError:
        return ScenarioError(self.scenario.source.path, problems)


class UnitSpec(SpecModel):
    """Base of every unit type's spec (module docstring)."""

    type: str
    for_: dict[str, IndexValues] | None = Field(
        None, alias="for", description="several units of this spec: placeholder -> values (1..6, [1, 3], 4); the "
        "unit's key holds the placeholders, e.g. strut{i} with for: {i: 1..6} is strut1 .. strut6")

    leads: ClassVar[bool] = False
    rides: ClassVar[bool] = False
    start_field: ClassVar[str] = "parameters"  # where start_values() are written (for located problems)

    def instances(self, key: str) -> list[tuple[str, dict[str, int], "UnitSpec"]]:
        """(name, binding, spec with the binding substituted) of every unit this entry stands for.

        ValueError (the message for units.<key>) when the key and ``for`` do not match.
        """
        names = placeholders(key)
        bound = list(self.for_ or {})
        if sorted(names) != sorted(bound):
            if names and not bound:
                raise ValueError(f"the name {key!r} has placeholders {names}; give their values with for: "
                                 f"{{{names[0]}: 1..6}}")
            raise ValueError(f"the name {key!r} must hold each placeholder of for ({bound}) once; it has {names}")
        if not bound:
            return [(key, {}, self)]
        out = []
        for binding in expand_bindings(self.for_):
            data = _substituted(self.model_dump(mode="json", by_alias=True, exclude_unset=True, exclude={"for_"}), binding)
            out.append((substitute(key, binding), binding, type(self).model_validate(data)))
        return out

    def scenario_problems(self, scenario: Any, key: str) -> list[tuple[tuple, str]]:
        """Problems between this unit and the rest of the scenario: (key path, message)."""
        return []

    def start_values(self) -> dict[str, Any]:
        """Start values of the unit's variables the user wrote (an input among them counts as set)."""
        return {}

    def build(self, ctx: UnitContext) -> Any:  # pragma: no cover - each type builds its own
        """The unit (not yet set up); ScenarioError when no unit can be made (its problems located under
        units.<key>), problems that leave the variables readable appended to ctx.problems."""
        raise NotImplementedError

    def substeps(self, ctx: UnitContext, unit: Any) -> int:
        """Sub-steps per macro step the master gives this unit (1: one step per macro step)."""
        return 1

    def initial_outputs(self, ctx: UnitContext) -> dict[str, float]:
        """Output values the unit starts at, known before it is built (start values flow from
        them along connections into inputs the user left unset; e.g. the chassis' static
        cylinder compression into an FMU's displacement inputs)."""
        return {}


def _substituted(x: Any, binding: Mapping[str, int]) -> Any:
    if isinstance(x, str):
        return substitute(x, binding)
    if isinstance(x, dict):
        return {_substituted(k, binding): _substituted(v, binding) for k, v in x.items()}
    if isinstance(x, list):
        return [_substituted(v, binding) for v in x]
    return x
