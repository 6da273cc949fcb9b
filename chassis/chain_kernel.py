"""The chain track's compiled step for a compiled master loop (chassis.kernel: the contract).

kstep: ``TrackedChassis.do_step`` of the numba chain (chassis.chain_dynamics.chain_do_step)
on the work vector, no input law; kout: chassis.kernel's.
"""
from __future__ import annotations

import numba

from chassis.chain_dynamics import chain_do_step
from chassis.kernel import kout, physics_steps, unpack

__all__ = ["kstep", "kout"]


@numba.njit(cache=True)
def kstep(st, fp, ip, u, h, t):
    """Advance the chain chassis from t to t + h (s); u is the force input view of st."""
    n = physics_steps(fp, h)
    if n == 0:
        return 1
    hp, par, road, law, convex = unpack(fp, ip)
    chain_do_step(st, par, road, convex, law, n, hp, t, False, 0.0)
    return 0
