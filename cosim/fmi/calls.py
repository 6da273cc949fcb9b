"""The FMI 2.0 / 3.0 call tables this master uses: status names and the typed get/set functions.

:data:`STATUS` names an fmi2Status / fmi3Status by its value. :func:`value_call` gives, for
an exchanged type (Real, Integer, Boolean), the C function's name, the ctypes type of its
value array, and whether FMI 3.0's extra ``nValues`` argument follows (FMI 3.0 names them
by width: Float64, Int32; FMI 2.0's Boolean is an int). cosim.units.fmu calls them.
"""
from __future__ import annotations

import ctypes

__all__ = ["STATUS", "value_call"]

STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

_FMI3_NAME = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
_FMI3_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int32, "Boolean": ctypes.c_bool}
_FMI2_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}


def value_call(fmi3: bool, typ: str, write: bool) -> tuple[str, type, bool]:
    """(C function name, ctypes value type, takes nValues) to get or set values of one type."""
    if fmi3:
        return ("fmi3Set" if write else "fmi3Get") + _FMI3_NAME[typ], _FMI3_CTYPE[typ], True
    return ("fmi2Set" if write else "fmi2Get") + typ, _FMI2_CTYPE[typ], False
