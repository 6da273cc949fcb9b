"""chassis.band_kernel / chain_kernel (the compiled step a master's compiled loop calls) against TrackedChassis.do_step.

Checks against: the chassis' own do_step on a second chassis built alike, fed the same
spring-damper forces: every output the same bits after each step (band and chain, on a
step barrier so the wheels hit it), time_s counted by ``advanced``; a step that is not a
whole number of physics steps refused; no kernel on PyBullet or under an input law.
"""
from __future__ import annotations

import importlib

import numpy as np
import pytest

from chassis import Road


@pytest.mark.parametrize("track", ["band", "chain"])
def test_kernel_steps_are_do_steps(make_chassis, track):
    # the step 0.12 m ahead of the front wheel's centre: the band meets it within the run
    road = Road(kind="step", obstacle_start_m=1.4 + 0.12, height_m=0.06)
    a, b = (make_chassis(track=track, road=road, physics_step_s=2.5e-4) for _ in range(2))
    k = b.kernel()
    assert k is not None and k.module == f"chassis.{track}_kernel"
    mod = importlib.import_module(k.module)
    kstep, kout = mod.kstep, mod.kout
    names = list(k.output_slots)
    y = np.zeros(k.n_outputs)
    f0 = np.array(a.static_cylinder_forces())
    h = 1e-3
    peak = 0.0
    for n in range(800):
        x = np.array([a.get_value(f"cylinder[{i}].displacement") for i in range(1, 7)])
        v = np.array([a.get_value(f"cylinder[{i}].velocity") for i in range(1, 7)])
        f = f0 + 60e3 * (x - a.params.static_compression_m) + 4e3 * v
        for i in range(6):
            a.set_value(f"cylinder[{i + 1}].force", f[i])
            k.inputs[k.input_slots[f"cylinder[{i + 1}].force"]] = f[i]
        a.do_step(n * h, h)
        assert kstep(k.state, k.fpar, k.ipar, k.inputs, h, n * h) == 0
        kout(k.state, k.fpar, k.ipar, k.inputs, y)
        got = [a.get_value(nm) for nm in names]
        assert np.array_equal(np.array(got), y[[k.output_slots[nm] for nm in names]], equal_nan=True), n
        peak = max(peak, abs(a.get_value("hull.pitch")))
    assert peak > 0.01  # the hull pitched up onto the step (rad)
    b.advanced(800 * h)
    assert b.time_s == pytest.approx(a.time_s)


def test_kernel_refuses_a_step_that_is_not_whole_physics_steps(make_chassis):
    ch = make_chassis(physics_step_s=2.5e-4)
    k = ch.kernel()
    kstep = importlib.import_module(k.module).kstep
    assert kstep(k.state, k.fpar, k.ipar, k.inputs, 3e-4, 0.0) == 1
    assert kstep(k.state, k.fpar, k.ipar, k.inputs, 5e-4, 0.0) == 0


def test_no_kernel_on_pybullet_or_under_an_input_law(make_chassis):
    assert make_chassis(band_integrator="pybullet").kernel() is None
    ch = make_chassis()
    z = np.zeros(7)
    ch.set_force_law(rate=z, stiffness=z, damping=z, x_ref=z, v_ref=z, t_start=0.0)
    assert ch.kernel() is None
    ch.clear_force_law()
    assert ch.kernel() is not None
