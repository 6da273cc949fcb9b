"""Physical units of FMU variables: dimension and the affine map onto SI.

A unit is read as ``SI = factor * value + offset`` with a dimension vector of exponents
of (kg, m, s, A, K, mol, cd, rad). The model description's ``UnitDefinitions`` (FMI 2.0
and 3.0 ``BaseUnit`` with ``factor``/``offset``) win; a unit the FMU names but does not
define is looked up in :data:`KNOWN_UNITS` (mm, bar, kN, l/min ...). Pressures in bar,
kPa ... are whatever the FMU says (absolute or gauge is not a unit: a gauge pressure
needs an explicit offset of 101325 Pa in the mapping).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = [
    "Dim",
    "SIUnit",
    "KNOWN_UNITS",
    "DIM_NAMES",
    "si_unit",
    "unit_definitions",
    "dim_text",
]

DIM_NAMES = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
Dim = tuple[int, int, int, int, int, int, int, int]


def _d(kg: int = 0, m: int = 0, s: int = 0, K: int = 0, rad: int = 0) -> Dim:
    return (kg, m, s, 0, K, 0, 0, rad)


@dataclass(frozen=True)
class SIUnit:
    """A unit as its SI dimension and affine map: SI value = factor * value + offset."""

    name: str
    dim: Dim
    factor: float = 1.0
    offset: float = 0.0

    def compatible(self, other: "SIUnit") -> bool:
        """Same dimension (convertible into each other)."""
        return self.dim == other.dim


_LENGTH, _VEL, _FORCE, _PRESS = _d(m=1), _d(m=1, s=-1), _d(kg=1, m=1, s=-2), _d(kg=1, m=-1, s=-2)
_VOL, _FLOW = _d(m=3), _d(m=3, s=-1)

# name -> (dimension, factor to SI, offset to SI)
KNOWN_UNITS: dict[str, tuple[Dim, float, float]] = {
    "1": (_d(), 1.0, 0.0), "": (_d(), 1.0, 0.0), "-": (_d(), 1.0, 0.0),
    "m": (_LENGTH, 1.0, 0.0), "cm": (_LENGTH, 1e-2, 0.0), "mm": (_LENGTH, 1e-3, 0.0), "km": (_LENGTH, 1e3, 0.0),
    "m/s": (_VEL, 1.0, 0.0), "mm/s": (_VEL, 1e-3, 0.0), "cm/s": (_VEL, 1e-2, 0.0), "km/h": (_VEL, 1 / 3.6, 0.0),
    "m/s2": (_d(m=1, s=-2), 1.0, 0.0), "m/s^2": (_d(m=1, s=-2), 1.0, 0.0),
    "N": (_FORCE, 1.0, 0.0), "kN": (_FORCE, 1e3, 0.0), "daN": (_FORCE, 10.0, 0.0), "MN": (_FORCE, 1e6, 0.0),
    "Pa": (_PRESS, 1.0, 0.0), "kPa": (_PRESS, 1e3, 0.0), "MPa": (_PRESS, 1e6, 0.0),
    "bar": (_PRESS, 1e5, 0.0), "mbar": (_PRESS, 1e2, 0.0), "psi": (_PRESS, 6894.757293168361, 0.0),
    "s": (_d(s=1), 1.0, 0.0), "ms": (_d(s=1), 1e-3, 0.0), "min": (_d(s=1), 60.0, 0.0), "h": (_d(s=1), 3600.0, 0.0),
    "kg": (_d(kg=1), 1.0, 0.0), "g": (_d(kg=1), 1e-3, 0.0), "t": (_d(kg=1), 1e3, 0.0),
    "m3": (_VOL, 1.0, 0.0), "l": (_VOL, 1e-3, 0.0), "L": (_VOL, 1e-3, 0.0), "cm3": (_VOL, 1e-6, 0.0),
    "mm3": (_VOL, 1e-9, 0.0),
    "m3/s": (_FLOW, 1.0, 0.0), "l/min": (_FLOW, 1e-3 / 60, 0.0), "L/min": (_FLOW, 1e-3 / 60, 0.0),
    "l/s": (_FLOW, 1e-3, 0.0), "L/s": (_FLOW, 1e-3, 0.0), "cm3/s": (_FLOW, 1e-6, 0.0),
    "rad": (_d(rad=1), 1.0, 0.0), "deg": (_d(rad=1), 3.141592653589793 / 180, 0.0),
    "rad/s": (_d(s=-1, rad=1), 1.0, 0.0), "rad/s2": (_d(s=-2, rad=1), 1.0, 0.0), "deg/s": (_d(s=-1, rad=1), 3.141592653589793 / 180, 0.0),
    "K": (_d(K=1), 1.0, 0.0), "degC": (_d(K=1), 1.0, 273.15),
    "N/m": (_d(kg=1, s=-2), 1.0, 0.0), "N/mm": (_d(kg=1, s=-2), 1e3, 0.0), "kN/m": (_d(kg=1, s=-2), 1e3, 0.0),
    "kN/mm": (_d(kg=1, s=-2), 1e6, 0.0),
    "N.s/m": (_d(kg=1, s=-1), 1.0, 0.0), "N/(m/s)": (_d(kg=1, s=-1), 1.0, 0.0),
    "N.s/mm": (_d(kg=1, s=-1), 1e3, 0.0), "kN.s/m": (_d(kg=1, s=-1), 1e3, 0.0),
    "mm2": (_d(m=2), 1e-6, 0.0), "cm2": (_d(m=2), 1e-4, 0.0), "m2": (_d(m=2), 1.0, 0.0),
    "kg/m3": (_d(kg=1, m=-3), 1.0, 0.0), "Pa.s": (_d(kg=1, m=-1, s=-1), 1.0, 0.0),
    "W": (_d(kg=1, m=2, s=-3), 1.0, 0.0), "kW": (_d(kg=1, m=2, s=-3), 1e3, 0.0), "J": (_d(kg=1, m=2, s=-2), 1.0, 0.0),
}


def unit_definitions(md) -> dict[str, SIUnit]:
    """The units an fmpy model description defines (``UnitDefinitions``), by name."""
    out: dict[str, SIUnit] = {}
    for u in getattr(md, "unitDefinitions", None) or []:
        b = u.baseUnit
        if b is None:
            continue
        dim = tuple(int(getattr(b, k, 0) or 0) for k in DIM_NAMES)
        out[u.name] = SIUnit(u.name, dim, float(b.factor or 1.0), float(b.offset or 0.0))  # type: ignore[arg-type]
    return out


def si_unit(name: str | None, definitions: Mapping[str, SIUnit] | None = None) -> SIUnit | None:
    """The SIUnit of a unit name: the FMU's definition first, then KNOWN_UNITS; None if unknown.

    A variable with no declared unit (None) is taken as dimensionless only by callers
    that say so; here it is unknown.
    """
    if name is None:
        return None
    if definitions and name in definitions:
        return definitions[name]
    known = KNOWN_UNITS.get(name.strip())
    if known is None:
        return None
    return SIUnit(name, known[0], known[1], known[2])


def dim_text(dim: Dim) -> str:
    """A dimension as text, e.g. 'kg.m.s-2' ('1' when dimensionless)."""
    parts = [f"{n}{'' if e == 1 else e}" for n, e in zip(DIM_NAMES, dim) if e]
    return ".".join(parts) or "1"
