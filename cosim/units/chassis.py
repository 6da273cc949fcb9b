"""The PyBullet tracked chassis (package ``chassis``) as a unit.

Adapts the chassis API of docs/architecture.md (``variables``, ``set_value``,
``get_value``, ``do_step``, ``get_state``/``set_state``, ``close``) to the unit
interface. Names, signs and units are the chassis's own, which already follow the
hydraulic FMU's convention (cylinder displacement/velocity/force compression positive,
SI). Failures inside the chassis (a bad value, a step it refuses) become
:class:`cosim.errors.UnitError` with the time; the state tokens are the chassis's own.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cosim.errors import UnitError
from cosim.units.base import UnitBase, Value, VariableInfo

__all__ = ["ChassisUnit"]


class ChassisUnit(UnitBase):
    """A TrackedChassis as a unit.

    name: unit name; params / road / track: passed to ``chassis.TrackedChassis``;
    chassis: an already built object with the chassis API instead (tests, fakes).
    """

    can_rollback = True

    def __init__(
        self,
        *,
        name: str = "chassis",
        params: Any = None,
        road: Any = None,
        track: str = "band",
        chassis: Any = None,
    ) -> None:
        self.name = name
        if chassis is None:
            from chassis import TrackedChassis

            chassis = TrackedChassis(params=params, road=road, track=track)
        self.chassis = chassis
        self.track = track
        self._vars = {
            v.name: VariableInfo(v.name, v.causality, "Real", v.unit, getattr(v, "description", "")) for v in chassis.variables()
        }
        self._t = 0.0
        self._closed = False

    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    def setup(self, start_time: float) -> None:
        self._t = float(start_time)

    def _fail(self, what: str, exc: BaseException) -> UnitError:
        return UnitError(f"{self.name}: {what} failed at t = {self._t:.9g} s: {exc}", unit=self.name, time=self._t)

    def set(self, values: dict[str, Value]) -> None:
        sv = self.chassis.set_value
        try:
            for k, v in values.items():
                sv(k, v)
        except (KeyError, ValueError, TypeError) as exc:
            raise self._fail("set", exc) from exc

    def get(self, names: list[str]) -> list[Value]:
        gv = self.chassis.get_value
        try:
            return [gv(n) for n in names]
        except (KeyError, ValueError, TypeError) as exc:
            raise self._fail("get", exc) from exc

    def make_getter(self, names: Sequence[str]):
        names = list(names)
        for n in names:
            if n not in self._vars:
                raise self._fail("get", KeyError(n))
        gv = self.chassis.get_value
        return lambda: [gv(n) for n in names]

    def make_setter(self, names: Sequence[str]):
        pairs = list(names)
        sv = self.chassis.set_value
        fail = self._fail

        def setter(values: Sequence[Value]) -> None:
            try:
                for n, v in zip(pairs, values):
                    sv(n, v)
            except (KeyError, ValueError, TypeError) as exc:
                raise fail("set", exc) from exc

        return setter

    def step(self, t: float, h: float) -> None:
        self._t = t
        try:
            self.chassis.do_step(t, h)
        except (ValueError, RuntimeError, ArithmeticError) as exc:
            raise self._fail("do_step", exc) from exc

    def save_state(self) -> object:
        return self.chassis.get_state()

    def restore_state(self, s: object) -> None:
        self.chassis.set_state(s)

    def terminate(self) -> None:
        if not self._closed:
            self._closed = True
            self.chassis.close()
