"""A circuit kernel that fails on purpose, for the compiled loop's failure tests.

The circuit's own kstep/kout (fmus.physics.kernel), except from t >= ip[1] * 1e-3 s on:
ip[0] = 1: kstep returns 1 (the solve failed); ip[0] = 2: the first chamber's oil amount
becomes NaN after the step (the force it gives the chassis is then not finite).
"""
import math

from numba import njit

from fmus.physics import layout as L
from fmus.physics.kernel import kout as _kout
from fmus.physics.kernel import kstep as _kstep


@njit(cache=True)
def kstep(st, fp, ip, u, h, t):
    late = t >= ip[1] * 1e-3 - 1e-12
    if late and ip[0] == 1:
        return 1
    status = _kstep(st, fp, ip, u, h, t)
    if late and ip[0] == 2:
        st[L.ST_S] = math.nan
    return status


@njit(cache=True)
def kout(st, fp, ip, u, y):
    _kout(st, fp, ip, u, y)
