"""The band chassis' numba multibody (chassis.band_dynamics) against PyBullet's integrator.

Reference: the same chassis with band_integrator="pybullet" (PyBullet's Featherstone
solver stepping the URDF's hull and wheels, the band's forces from the same numba
contact code), driven by the same suspension law computed from each chassis' own state.
Both are semi-implicit Euler on the same Lagrangian, so they may differ only by rounding
(and by the solvers' treatment of the travel limits, not reached here); a wrong mass
matrix term, sign or velocity-product term shows as a millimetre within a second.
"""
from __future__ import annotations

import numpy as np
import pytest

from chassis import Road

K, C = 60e3, 4e3  # spring-damper suspension around the static forces
STATE_NAMES = ([f"cylinder[{i}].{q}" for i in range(1, 7) for q in ("displacement", "velocity")]
               + ["hull.x", "hull.z", "hull.vz", "hull.pitch", "hull.pitch_rate", "tension.displacement"])


def _pair(make_chassis, **params):
    road = Road(kind="trapezoid", obstacle_start_m=2.0)  # wheels 1-2 cross it within the run
    return (make_chassis(road=road, band_integrator="numba", **params),
            make_chassis(road=road, band_integrator="pybullet", **params))


def _spring(ch):
    f0 = ch.static_cylinder_forces()
    x0 = ch.params.static_compression_m
    for i in range(6):
        x = ch.get_value(f"cylinder[{i + 1}].displacement")
        v = ch.get_value(f"cylinder[{i + 1}].velocity")
        ch.set_value(f"cylinder[{i + 1}].force", f0[i] + K * (x - x0) + C * v)


def _values(ch, names):
    return np.array([ch.get_value(n) for n in names])


def test_numba_band_follows_pybullet_over_the_barrier(make_chassis):
    """6 s at 1 ms across the trapezoid (wheels 1 and 2 cross it, the front run
    bridges the corner): states agree to 1e-7, road forces to 1e-3 N, accelerations to 1e-4."""
    a, b = _pair(make_chassis, physics_step_s=1e-3)
    assert a._dyn is not None and b._dyn is None
    h = 1e-3
    climbed = 0.0
    worst = 0.0
    for s in range(6000):
        _spring(a)
        _spring(b)
        a.do_step(s * h, h)
        b.do_step(s * h, h)
        if s % 50 == 0:
            worst = max(worst, float(np.max(np.abs(_values(a, STATE_NAMES) - _values(b, STATE_NAMES)))))
            climbed = max(climbed, a.get_value("hull.z"))
    assert climbed > 0.03  # the run did go over the edge
    assert worst < 1e-7
    forces = [f"wheel[{i}].contact_force" for i in range(1, 7)]
    np.testing.assert_allclose(_values(a, forces), _values(b, forces), atol=1e-3)
    np.testing.assert_allclose(_values(a, ["hull.az", "hull.pitch_acc"]), _values(b, ["hull.az", "hull.pitch_acc"]),
                               atol=1e-4)


def test_numba_band_law_follows_pybullet(make_chassis):
    """A stiff linear force law (the linear-implicit coupling's: 6e5 N/m, 1e4 N s/m and a
    rate on every cylinder, one on the tension) over do_steps of 4 physics steps: states
    and the applied mean forces agree with PyBullet's."""
    a, b = _pair(make_chassis, physics_step_s=2.5e-4)
    h = 1e-3
    f0 = a.static_cylinder_forces()
    x0 = a.params.static_compression_m
    for ch in (a, b):
        for i in range(6):
            ch.set_value(f"cylinder[{i + 1}].force", f0[i] + 300.0 * (i - 2))
        ch.set_force_law(rate=np.full(7, 50.0), stiffness=np.array([6e5] * 6 + [2e4]),
                         damping=np.array([1e4] * 6 + [500.0]), x_ref=np.array([x0] * 6 + [0.0]),
                         v_ref=np.zeros(7), t_start=0.0)
    for s in range(1500):
        a.do_step(s * h, h)
        b.do_step(s * h, h)
    np.testing.assert_allclose(_values(a, STATE_NAMES), _values(b, STATE_NAMES), atol=1e-8)
    assert a.applied_forces() == pytest.approx(b.applied_forces(), rel=1e-7)
