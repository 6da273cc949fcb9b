"""The chassis' force law (set_force_law), used by the master's linear-implicit coupling.

Checks against: the same forces applied by hand through the public API, one physics step
per do_step, computed from the displacement and velocity read before each step (the
law is defined at the physics step's middle: x + v h / 2); a zero law equal to no law
bit for bit; the law kept across get_state / set_state; the unit adapter's mapping of
(input, output) terms onto cylinders and its refusal of terms it cannot apply.
"""
from __future__ import annotations

import numpy as np
import pytest

from cosim.units.base import InputLaw
from cosim.units.chassis import ChassisUnit

H = 1e-3  # physics step
N = 40


def _kick(ch):
    f = ch.static_cylinder_forces()
    f[1] += 800.0
    f[4] -= 500.0
    for i, v in enumerate(f):
        ch.set_value(f"cylinder[{i + 1}].force", v)
    return f


def _outputs(ch):
    return np.array([ch.get_value(n) for n in ("hull.z", "hull.vz", "hull.pitch", "cylinder[2].displacement",
                                               "cylinder[2].velocity", "cylinder[5].displacement")])


def _law(**kw):
    base = dict(rate=np.zeros(7), stiffness=np.zeros(7), damping=np.zeros(7), x_ref=np.zeros(7), v_ref=np.zeros(7),
                t_start=0.0)
    base.update(kw)
    return base


def test_zero_law_equals_no_law_bit_for_bit(make_chassis):
    a, b = make_chassis(physics_step_s=H), make_chassis(physics_step_s=H)
    _kick(a)
    _kick(b)
    b.set_force_law(**_law())
    for n in range(N):
        a.do_step(n * 5 * H, 5 * H)
        b.do_step(n * 5 * H, 5 * H)
    assert np.array_equal(_outputs(a), _outputs(b))


def test_law_equals_the_same_forces_applied_by_hand(make_chassis):
    """Rate on cylinder 2, stiffness and damping on cylinder 5: 5 physics steps per do_step."""
    a, b = make_chassis(physics_step_s=H), make_chassis(physics_step_s=H)
    f0 = _kick(a)
    _kick(b)
    k, c, r = 4.0e5, 3.0e3, -2.0e4
    x5, v5 = a.get_value("cylinder[5].displacement"), a.get_value("cylinder[5].velocity")
    rate, stiff, damp, xr, vr = (np.zeros(7) for _ in range(5))
    rate[1], stiff[4], damp[4], xr[4], vr[4] = r, k, c, x5, v5
    a.set_force_law(rate=rate, stiffness=stiff, damping=damp, x_ref=xr, v_ref=vr, t_start=0.0)
    means = []
    for n in range(N // 5):
        a.do_step(n * 5 * H, 5 * H)
        means.append(a.applied_forces())
    by_hand = []
    for m in range(N):
        t_mid = (m + 0.5) * H
        x, v = b.get_value("cylinder[5].displacement"), b.get_value("cylinder[5].velocity")
        b.set_value("cylinder[2].force", f0[1] + r * t_mid)
        b.set_value("cylinder[5].force", f0[4] + k * (x + 0.5 * H * v - x5) + c * (v - v5))
        by_hand.append(b.get_value("cylinder[5].force"))
        b.do_step(m * H, H)
    np.testing.assert_allclose(_outputs(a), _outputs(b), rtol=1e-9, atol=1e-12)
    # the applied mean over the last do_step: rate term exact, the spring as applied by hand
    assert means[-1][1] == pytest.approx(f0[1] + r * (N - 2.5) * H, rel=1e-12)
    assert means[-1][4] == pytest.approx(np.mean(by_hand[-5:]), rel=1e-9)


def test_law_survives_save_and_restore(make_chassis):
    ch = make_chassis(physics_step_s=H)
    _kick(ch)
    stiff = np.zeros(7)
    stiff[0] = 3e5
    ch.set_force_law(**_law(stiffness=stiff, x_ref=np.full(7, ch.get_value("cylinder[1].displacement"))))
    token = ch.get_state()
    ch.do_step(0.0, 10 * H)
    first = _outputs(ch)
    ch.clear_force_law()
    ch.set_state(token)
    ch.do_step(0.0, 10 * H)
    assert np.array_equal(first, _outputs(ch))


def test_unit_maps_terms_onto_cylinders_and_refuses_the_rest(make_chassis):
    a, b = make_chassis(physics_step_s=H), make_chassis(physics_step_s=H)
    ua = ChassisUnit(chassis=a)
    _kick(a)
    _kick(b)
    x3 = a.get_value("cylinder[3].displacement")
    ua.set_input_law(InputLaw(terms=(("cylinder[3].force", "cylinder[3].displacement", 2e5, x3),),
                              rates=(("tension.force", 1e3),), t_start_s=0.0))
    stiff, xr, rate = np.zeros(7), np.zeros(7), np.zeros(7)
    stiff[2], xr[2], rate[6] = 2e5, x3, 1e3
    b.set_force_law(**_law(stiffness=stiff, x_ref=xr, rate=rate))
    ua.step(0.0, 10 * H)
    b.do_step(0.0, 10 * H)
    assert np.array_equal(_outputs(a), _outputs(b))
    assert ua.input_law_problems([("cylinder[1].force", "cylinder[1].velocity"), ("tension.force", "tension.displacement")]) == []
    bad = ua.input_law_problems([("cylinder[1].force", "cylinder[2].velocity"), ("cylinder[1].force", "hull.z")])
    assert len(bad) == 2 and "own port" in bad[0]
    with pytest.raises(Exception, match="cannot depend on cylinder\\[2\\].velocity"):
        ua.set_input_law(InputLaw(terms=(("cylinder[1].force", "cylinder[2].velocity", 1.0, 0.0),)))
