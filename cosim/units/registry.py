"""The one registry of unit types a scenario can name (``units.<name>.type``).

Adding a unit type is one module (a :class:`cosim.units.unit_spec.UnitSpec` subclass with
a ``type`` literal and ``build``) plus one line in :data:`UNIT_SPECS`. The scenario's
``units`` union and its JSON Schema come from here.
"""
from __future__ import annotations

from cosim.units.chassis_spec import PybulletChassisSpec
from cosim.units.fmu_spec import FmuUnitSpec
from cosim.units.scripted_spec import ScriptedUnitSpec
from cosim.units.unit_spec import UnitSpec

__all__ = ["UNIT_SPECS", "UNIT_TYPES", "UnitSpec"]

UNIT_SPECS: tuple[type[UnitSpec], ...] = (
    FmuUnitSpec,
    PybulletChassisSpec,
    ScriptedUnitSpec,
)

UNIT_TYPES: dict[str, type[UnitSpec]] = {s.model_fields["type"].default: s for s in UNIT_SPECS}
