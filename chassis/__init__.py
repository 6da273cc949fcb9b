"""In-plane tracked chassis (the multibody side): see docs/architecture.md, Chassis API.

The parameter and road models import without the simulation (numba, PyBullet): a
scenario can be loaded and checked without paying for them; ``TrackedChassis`` and its
companions load on first use.
"""
from chassis.params import ChassisParameters
from chassis.road import Road

__all__ = ["ChassisParameters", "ChassisState", "Road", "TrackedChassis", "Variable"]

_LAZY = {"ChassisState", "TrackedChassis", "Variable"}


def __getattr__(name: str):
    if name in _LAZY:
        from chassis import model

        return getattr(model, name)
    raise AttributeError(f"module 'chassis' has no attribute {name!r}")
