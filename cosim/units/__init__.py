"""Units: the interface (base) and its implementations (scripted, FMU on fmpy, chassis)."""
from cosim.units.base import Unit, UnitBase, VariableInfo

__all__ = ["Unit", "UnitBase", "VariableInfo"]
