"""A vendor FMU seen through a port mapping: our names, our signs, SI units.

Wraps :class:`cosim.units.fmu.FMUUnit`. Each mapped port is exposed under our name
(docs/architecture.md) with ``ours = gain * vendor + offset`` (cosim.fmi.mapping resolves
the gains from the declared units, signs and explicit gains); inputs are written as
``vendor = (ours - offset) / gain``. Unmapped vendor variables stay visible under their
own names and units (record them, set parameters); the mapped vendor names are hidden
so nothing drives a port twice. Start values may be given under either name: a name of
ours is converted, a vendor name is passed as is (vendor units).
"""
from __future__ import annotations

import os
from pathlib import Path
from collections.abc import Mapping, Sequence

from cosim.errors import BadInput
from cosim.fmi.mapping import PortMap, PortMapSpec, resolve_mapping
from cosim.units.base import UnitBase, Value, VariableInfo
from cosim.units.fmu import FMUUnit

__all__ = ["MappedFMUUnit", "mapped_variables"]


def mapped_variables(vendor: Mapping[str, VariableInfo], ports: Sequence[PortMap]) -> dict[str, VariableInfo]:
    """The variables of the mapped unit: our ports plus the vendor's unmapped variables."""
    hidden = {p.variable for p in ports}
    out = {n: v for n, v in vendor.items() if n not in hidden}
    for p in ports:
        v = vendor[p.variable]
        start = v.start
        if start is not None and p.type == "Real":
            start = p.gain * float(start) + p.offset
        out[p.port] = VariableInfo(p.port, p.causality, p.type, p.unit or None,
                                   f"{v.description} [vendor {p.variable!r} in {p.vendor_unit}]".strip(), start)
    return out


class MappedFMUUnit(UnitBase):
    """An FMU whose variables are mapped onto our port names and units.

    path: the .fmu; mapping: our port (pattern) -> PortMapSpec; name: unit name;
    parameters: start values (our port names are converted, other names are the vendor's
    in its units); logging: FMU debug logging. BadInput lists every mapping problem.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        mapping: Mapping[str, PortMapSpec],
        name: str = "hydraulics",
        parameters: Mapping[str, Value] | None = None,
        logging: bool = False,
    ) -> None:
        from cosim.fmi.units import unit_definitions
        from cosim.fmi.description import read_description, read_fmu_variables

        md = read_description(path, need_binary=False)
        vendor = read_fmu_variables(path)
        ports, problems = resolve_mapping(mapping, vendor, definitions=unit_definitions(md), fmu=str(path))
        if problems:
            raise BadInput(f"{path}: mapping problems:\n" + "\n".join(f"  {p.key}: {p.message}" for p in problems),
                           field="mapping")
        self.ports = {p.port: p for p in ports}
        self._vars = mapped_variables(vendor, ports)
        self.inner = FMUUnit(path, name=name, parameters=self._converted(parameters or {}), logging=logging)
        self.name = self.inner.name
        self.can_rollback = self.inner.can_rollback
        self.md = self.inner.md

    def _converted(self, values: Mapping[str, Value]) -> dict[str, Value]:
        """Start values at the vendor's names: a port of ours converted, a vendor name as written."""
        out = {}
        for k, v in values.items():
            p = self.ports.get(k)
            out[p.variable if p else k] = self._to_vendor(p, v) if p else v
        return out

    def add_start_values(self, values: Mapping[str, Value]) -> None:
        """More start values (our port names converted, vendor names as written); before setup."""
        self.inner.add_start_values(self._converted(values))

    @staticmethod
    def _to_vendor(p: PortMap, value: Value) -> Value:
        if p.type != "Real":
            return value
        return (float(value) - p.offset) / p.gain

    def _vendor_name(self, name: str) -> str:
        p = self.ports.get(name)
        if p is not None:
            return p.variable
        if name not in self._vars:
            from cosim.connections import closest

            raise BadInput(f"unit {self.name!r} has no variable {name!r}; closest: {', '.join(closest(name, self._vars))}",
                           field=name)
        return name

    # --- the unit interface: delegated, values converted ---------------------------
    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    @property
    def direct_feedthrough(self) -> bool | None:
        """The FMU's own (ModelStructure), see FMUUnit.direct_feedthrough: a mapping is affine per port."""
        return self.inner.direct_feedthrough

    def setup(self, start_time: float) -> None:
        self.inner.setup(start_time)

    def initialize(self) -> None:
        self.inner.initialize()

    def terminate(self) -> None:
        self.inner.terminate()

    def step(self, t: float, h: float) -> None:
        self.inner.step(t, h)

    def make_stepper(self):
        return self.inner.make_stepper()

    def set(self, values: dict[str, Value]) -> None:
        if values:
            self.make_setter(list(values))(list(values.values()))

    def get(self, names: list[str]) -> list[Value]:
        return self.make_getter(names)() if names else []

    def _affine(self, names: Sequence[str]) -> tuple[list[str], list[tuple[int, float, float]]]:
        vendor_names = [self._vendor_name(n) for n in names]
        conv = []
        for k, n in enumerate(names):
            p = self.ports.get(n)
            if p is not None and p.type == "Real" and not p.is_identity:
                conv.append((k, p.gain, p.offset))
        return vendor_names, conv

    def make_getter(self, names: Sequence[str]):
        vendor_names, conv = self._affine(names)
        raw = self.inner.make_getter(vendor_names)
        if not conv:
            return raw

        def get() -> list[Value]:
            vals = raw()
            for k, g, o in conv:
                vals[k] = g * vals[k] + o
            return vals

        return get

    def make_setter(self, names: Sequence[str]):
        vendor_names, conv = self._affine(names)
        raw = self.inner.make_setter(vendor_names)
        if not conv:
            return raw
        def set_(values: Sequence[Value]) -> None:
            vals = list(values)
            for k, g, o in conv:
                vals[k] = (vals[k] - o) / g
            raw(vals)

        return set_

    def save_state(self) -> object:
        return self.inner.save_state()

    def restore_state(self, s: object) -> None:
        self.inner.restore_state(s)

    def free_state(self, s: object) -> None:
        self.inner.free_state(s)
