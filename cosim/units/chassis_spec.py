"""``type: pybullet``: the PyBullet tracked chassis (package ``chassis``) as a scenario unit.

Fields: ``track`` (band | chain), ``parameters`` (chassis.ChassisParameters, SI; the speed
comes from the scenario's ``speed_kmh`` and the road from its ``road``), ``for``. The
chassis leads (steps first in gauss-seidel's default order) and rides (the ride metrics,
the divergence watch and the ``default`` connections are about it). Its cylinder
displacements start at ``static_compression_m`` (every wheel on flat ground at rest):
that value flows into the FMU inputs they drive unless the scenario sets them.
"""
from __future__ import annotations

from typing import Any, ClassVar, Literal

from pydantic import Field, field_validator

from chassis.params import ChassisParameters
from cosim.units.unit_spec import UnitContext, UnitSpec

__all__ = ["PybulletChassisSpec"]


class PybulletChassisSpec(UnitSpec):
    """The PyBullet in-plane tracked chassis."""

    type: Literal["pybullet"] = "pybullet"
    track: Literal["band", "chain"] = Field(
        "band", description="band: continuous band model (fast); chain: shoes joined by hinges (slow)."
    )
    parameters: ChassisParameters = Field(
        default_factory=ChassisParameters,
        description="chassis.ChassisParameters (SI units); the speed comes from the scenario's speed_kmh",
    )

    leads: ClassVar[bool] = True
    rides: ClassVar[bool] = True

    @field_validator("parameters")
    @classmethod
    def _no_speed(cls, v: ChassisParameters) -> ChassisParameters:
        if "speed_m_per_s" in v.model_fields_set:
            raise ValueError("set the speed with the scenario's top-level speed_kmh, not parameters.speed_m_per_s")
        return v

    def scenario_problems(self, scenario: Any, key: str) -> list[tuple[tuple, str]]:
        """The macro step must be a whole multiple of the physics step."""
        h = scenario.master.macro_step_s
        dt = self.parameters.physics_step_s
        k = h / dt
        if abs(k - round(k)) > 1e-6 * max(1.0, k) or round(k) < 1:
            return [(("master", "macro_step_s"),
                     f"master.macro_step_s = {h:g} s must be a whole multiple of the chassis' physics step "
                     f"(units.{key}.parameters.physics_step_s = {dt:g} s): e.g. {max(1, round(k)) * dt:g} s, or "
                     "set physics_step_s to a divisor of the macro step")]
        return []

    def chassis_parameters(self, scenario: Any) -> ChassisParameters:
        """The parameters with the scenario's speed (km/h -> m/s)."""
        return self.parameters.model_copy(update={"speed_m_per_s": scenario.speed_kmh / 3.6})

    def build(self, ctx: UnitContext) -> Any:
        from cosim.errors import RunFailed

        try:
            from cosim.units.chassis import ChassisUnit
        except ImportError as exc:
            raise RunFailed(f"the PyBullet chassis unit (cosim.units.chassis) is not available: {exc}") from None
        return ChassisUnit(name=ctx.name, params=self.chassis_parameters(ctx.scenario),
                           road=ctx.scenario.road.to_chassis_road(), track=self.track)

    def initial_outputs(self, ctx: UnitContext) -> dict[str, float]:
        x0 = self.parameters.static_compression_m
        return {f"cylinder[{i}].displacement": x0 for i in range(1, 7)}
