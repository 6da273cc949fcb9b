"""The PyBullet tracked chassis (package ``chassis``) as a unit.

Adapts the chassis API of docs/architecture.md (``variables``, ``set_value``,
``get_value``, ``do_step``, ``get_state``/``set_state``, ``close``) to the unit
interface. Names, signs and units are the chassis's own, which already follow the
hydraulic FMU's convention (cylinder displacement/velocity/force compression positive,
SI). Input laws (the linear-implicit coupling): each force input may depend on its own
port's displacement and velocity (``cylinder[i].force`` on ``cylinder[i].displacement`` /
``.velocity``, ``tension.force`` on ``tension.*``), applied at every physics step.
Failures inside the chassis (a bad value, a step it refuses) become
:class:`cosim.errors.UnitError` with the time; the state tokens are the chassis's own.
"""
from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import UnitError
from cosim.units.base import InputLaw, UnitBase, UnitKernel, Value, VariableInfo

__all__ = ["ChassisUnit"]


class ChassisUnit(UnitBase):
    """A TrackedChassis as a unit.

    name: unit name; params / road / track: passed to ``chassis.TrackedChassis``;
    chassis: an already built object with the chassis API instead (tests, fakes).
    """

    can_rollback = True
    accepts_input_law = True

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
            from cosim.startup import light_blas_check

            light_blas_check()  # before numba's first load in this process (cosim.startup)

            chassis = TrackedChassis(params=params, road=road, track=track)
        self.chassis = chassis
        self.track = track
        # the linear-implicit coupling splits a macro step only into whole physics steps
        self.step_granule_s = getattr(getattr(chassis, "params", None), "physics_step_s", None)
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
        bulk = getattr(self.chassis, "output_reader", None)  # optional in the chassis API
        if bulk is not None:
            return bulk(names)
        gv = self.chassis.get_value
        return lambda: [gv(n) for n in names]

    def make_setter(self, names: Sequence[str]):
        pairs = list(names)
        fail = self._fail
        bulk = getattr(self.chassis, "input_writer", None)  # optional in the chassis API
        if bulk is not None:
            try:
                write = bulk(pairs)
            except KeyError as exc:
                raise fail("set", exc) from exc
        else:
            sv = self.chassis.set_value

            def write(values: Sequence[Value]) -> None:
                for n, v in zip(pairs, values):
                    sv(n, v)

        def setter(values: Sequence[Value]) -> None:
            try:
                write(values)
            except (KeyError, ValueError, TypeError) as exc:
                raise fail("set", exc) from exc

        return setter

    @staticmethod
    @lru_cache(maxsize=256)
    def _force_slot(inp: str) -> int | None:
        """Slot 0..6 of a force input (cylinders 1..6, tension), else None."""
        port, _, q = inp.rpartition(".")
        if q != "force":
            return None
        if port == "tension":
            return 6
        if port.startswith("cylinder[") and port.endswith("]") and port[9:-1].isdigit() and 1 <= int(port[9:-1]) <= 6:
            return int(port[9:-1]) - 1
        return None

    @staticmethod
    @lru_cache(maxsize=256)
    def _law_slot(inp: str, out: str) -> tuple[int, int] | None:
        """(force slot 0..6, 0 displacement / 1 velocity) of a supported law term, else None."""
        slot = ChassisUnit._force_slot(inp)
        oport, _, oq = out.rpartition(".")
        if slot is None or oport != inp.rpartition(".")[0] or oq not in ("displacement", "velocity"):
            return None
        return slot, 0 if oq == "displacement" else 1

    def input_law_problems(self, pairs: Sequence[tuple[str, str]]) -> list[str]:
        return [f"{self.name}: {i} cannot depend on {o} (a force input may depend on its own port's "
                "displacement and velocity only, e.g. cylinder[1].force on cylinder[1].velocity)"
                for i, o in pairs if self._law_slot(i, o) is None]

    def set_input_law(self, law: InputLaw | None) -> None:
        if law is None:
            self.chassis.clear_force_law()
            return
        rate, k, c, xr, vr = (np.zeros(7) for _ in range(5))
        for inp, out, g, y0 in law.terms:
            got = self._law_slot(inp, out)
            if got is None:
                raise self._fail("set_input_law", ValueError(self.input_law_problems([(inp, out)])[0]))
            slot, which = got
            (k if which == 0 else c)[slot] += g
            (xr if which == 0 else vr)[slot] = y0
        for inp, r in law.rates:
            slot = self._force_slot(inp)
            if slot is None:
                raise self._fail("set_input_law", ValueError(f"{inp} is not a force input"))
            rate[slot] = r
        try:
            self.chassis.set_force_law(rate=rate, stiffness=k, damping=c, x_ref=xr, v_ref=vr, t_start=law.t_start_s)
        except ValueError as exc:
            raise self._fail("set_input_law", exc) from exc

    def applied_inputs(self, names: Sequence[str]) -> list[Value]:
        applied = self.chassis.applied_forces()
        out: list[Value] = []
        for n in names:
            slot = self._force_slot(n)
            out.append(applied[slot] if slot is not None else self.chassis.get_value(n))
        return out

    def step(self, t: float, h: float) -> None:
        self._t = t
        try:
            self.chassis.do_step(t, h)
        except (ValueError, RuntimeError, ArithmeticError) as exc:
            raise self._fail("do_step", exc) from exc

    def compiled_kernel(self) -> UnitKernel | None:
        """The numba chassis' arrays and kernels (chassis.kernel), None on PyBullet or for a
        chassis object without ``kernel()``."""
        make = getattr(self.chassis, "kernel", None)
        k = make() if make is not None else None
        if k is None:
            return None
        import chassis as pkg

        files = tuple(sorted(Path(pkg.__file__).parent.glob("*.py")))
        return UnitKernel(k.module, k.state, k.fpar, k.ipar, k.inputs, dict(k.input_slots), dict(k.output_slots),
                          k.n_outputs, files, finite_inputs=True, commit=self.chassis.advanced,
                          failure="the step is not a whole number of the chassis' physics steps")

    def save_state(self) -> object:
        return self.chassis.get_state()

    def restore_state(self, s: object) -> None:
        self.chassis.set_state(s)

    def terminate(self) -> None:
        if not self._closed:
            self._closed = True
            self.chassis.close()
