"""The circuit as a compiled step on flat arrays, for a compiled master loop.

The same two functions every compiled unit offers (cosim's compiled coupling calls them
from one numba loop): ``kstep(st, fp, ip, u, h, t) -> int`` advances the circuit state
``st`` over h (s) with the inputs ``u`` held (0 ok, 1 the implicit solve failed even
after subdivision: the FMU slave's Discard), ``kout(st, fp, ip, u, y)`` writes the outputs
(layout.OUT_*, direct feedthrough of u) into y. fp: the parameter vector (layout order),
ip: unused. Bundled into the FMU with the rest of the physics, so a master stepping these
runs exactly the code the FMU's doStep runs (circuit.circuit_step / circuit_outputs).
"""
from __future__ import annotations

from numba import njit

from .circuit import circuit_outputs, circuit_step

__all__ = ["kstep", "kout"]


@njit(cache=True)
def kstep(st, fp, ip, u, h, t):
    """Advance by h (s) with inputs u held (t unused: the circuit is time invariant)."""
    return circuit_step(st, fp, u, h)


@njit(cache=True)
def kout(st, fp, ip, u, y):
    """Outputs at the current state and inputs into y."""
    circuit_outputs(st, fp, u, y)
