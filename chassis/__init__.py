"""In-plane tracked chassis in PyBullet (the multibody side): see docs/architecture.md, Chassis API."""
from chassis.model import ChassisState, TrackedChassis, Variable
from chassis.params import ChassisParameters
from chassis.road import Road

__all__ = ["ChassisParameters", "ChassisState", "Road", "TrackedChassis", "Variable"]
