"""The numba chassis as a compiled step on flat arrays, for a compiled master loop: what both tracks share.

A co-simulation master that steps several models from one compiled loop (cosim's compiled
coupling) calls each model through the same two functions, here one module per track
(chassis.band_kernel, chassis.chain_kernel, so a band run never loads the chain's code):

``kstep(st, fp, ip, u, h, t) -> int``: advance the state ``st`` from t to t + h (s) on the
inputs ``u``; 0 on success, 1 if h is not a positive whole number of physics steps.
``kout(st, fp, ip, u, y)``: the outputs at the current state into ``y`` (this module's).

Here ``st`` is the chassis' work vector itself (chassis.band_dynamics / chain_dynamics:
the state, the held force inputs u at W_U, the outputs at W_OUT), so ``u`` is a view of it
and a step is exactly ``TrackedChassis.do_step`` without an input law. ``fp`` packs the
physics step (s), the parameter vector, the road polyline (2 x m, m) and a zero input law;
``ip`` the lengths and the integer parameters (band: circles and convex flags; chain:
convex flags). Units and signs: chassis.model.
"""
from __future__ import annotations

import numba
import numpy as np

from chassis.band_dynamics import N_OUT, W_OUT

__all__ = ["kout", "pack", "unpack", "physics_steps"]

# ip: len(par), road points, len(int parameters), then the int parameters
_I_NPAR, _I_NROAD, _I_NINT, _I_0 = 0, 1, 2, 3
# fp: physics step, then par, road (2 x m), law (5 x 7)
_F_H, _F_0 = 0, 1


def pack(par: np.ndarray, road: np.ndarray, ints: np.ndarray, physics_step_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(fp, ip) for kstep: par: the dynamics' parameter vector; road: 2 x m polyline (m);
    ints: band: circles + convex flags (BandDynamics.ipar), chain: convex flags;
    physics_step_s: the chassis' physics step (s)."""
    fp = np.concatenate([[physics_step_s], par, np.ascontiguousarray(road, dtype=np.float64).ravel(),
                         np.zeros(35)])
    ip = np.concatenate([[len(par), road.shape[1], len(ints)], np.asarray(ints, dtype=np.int64)]).astype(np.int64)
    return fp, ip


@numba.njit(cache=True)
def physics_steps(fp, h):
    """Physics steps in h (s), or 0 if h is not a positive whole number of them."""
    hp = fp[_F_H]
    n = int(round(h / hp))
    if n < 1 or abs(n * hp - h) > 1e-9 * max(1.0, h):
        return 0
    return n


@numba.njit(cache=True)
def unpack(fp, ip):
    """(physics step s, par, road 2 x m, law 5 x 7, int parameters): views of fp and ip."""
    npar = ip[_I_NPAR]
    nroad = ip[_I_NROAD]
    nint = ip[_I_NINT]
    par = fp[_F_0:_F_0 + npar]
    road = fp[_F_0 + npar:_F_0 + npar + 2 * nroad].reshape(2, nroad)
    law = fp[_F_0 + npar + 2 * nroad:_F_0 + npar + 2 * nroad + 35].reshape(5, 7)
    return fp[_F_H], par, road, law, ip[_I_0:_I_0 + nint]


@numba.njit(cache=True)
def kout(st, fp, ip, u, y):
    """The outputs (chassis.band_dynamics.OUT order) of the last step into y."""
    for i in range(N_OUT):
        y[i] = st[W_OUT + i]
