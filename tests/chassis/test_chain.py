"""Chain track: closure, speed, tension balance at the idler, geometry over a 20 s traverse."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chassis import Road
from chassis_testlib import road_penetration, traverse

SPEED = 1.0 / 3.6


def test_chain_layout_closes_with_shoe_pitch(make_chassis):
    """The generated chain: ~90 shoes whose consecutive centres are one pitch apart on
    straight runs (rigid shoes), and the hinge constraints start closed (gap < 1e-6 m)."""
    ch = make_chassis(track="chain")
    p = ch.params
    shoes = ch.shoe_centres_m()
    assert 80 <= len(shoes) <= 100
    d = np.linalg.norm(np.diff(np.vstack([shoes, shoes[:1]]), axis=0), axis=1)
    assert np.all(d <= p.sprocket_pitch_m + 1e-6)
    assert np.median(d) == pytest.approx(p.sprocket_pitch_m, abs=1e-6)
    assert ch.hinge_gaps_m().max() < 1e-6


def test_chain_flat_run_holds_together(make_chassis):
    """2 s on flat ground with a spring-damper suspension: the chain stays closed (every hinge
    gap < 4 mm), the speed is held at 1 km/h (+-1 %: the velocity motor competes with
    the contacts in 10 solver iterations), the shoes stay on the road (< 5 mm
    into it) and the idler's force balance holds: with both runs leaving the idler
    (~180 deg wrap) the measured track tension is tension.force / 2 within 20 %."""
    ch = make_chassis(track="chain")
    p = ch.params
    res = traverse(ch, t_end=2.0, every=50, shoes=True)
    assert res["gap_max"] < 0.004
    assert np.all(np.abs(res["vx"] - SPEED) < 1e-2 * SPEED)
    pen = road_penetration(Road(kind="flat"), res["shoe_centres"], 0.5 * p.shoe_thickness_m)
    assert pen.max() < 0.005
    tensions = []
    for s in range(200):  # average over the teeth's mesh ripple
        ch.do_step(2.0 + s * p.physics_step_s, p.physics_step_s)
        tensions.append(ch.get_value("track.tension"))
    assert np.mean(tensions) == pytest.approx(0.5 * ch.get_value("tension.force"), rel=0.2)
    assert math.isnan(make_chassis(track="band").get_value("track.tension"))


def test_chain_wheel_loads_balance_the_cylinders(make_chassis):
    """At rest on flat ground (a stiff, critically damped spring suspension, 1.5 s to settle,
    then 0.4 s averaged) each wheel's contact force output carries what Newton says its
    prismatic joint needs: cylinder force + wheel weight, within 2 % on the inner wheels
    2-5, whose shoe contacts are horizontal; the end wheels, where the chain bends up
    towards idler and sprocket, see tilted normals: their force is at least that load and
    within 8 % of it. Checks the contact outputs against the forces the test applied."""
    ch = make_chassis(track="chain")
    p = ch.params
    f0 = ch.static_cylinder_forces()
    x0 = p.static_compression_m
    k = 150e3
    c = 2.0 * math.sqrt(k * p.hull_mass_kg / 6)
    h = p.physics_step_s
    loads, forces = np.zeros(6), np.zeros(6)
    for s in range(1900):
        f = [f0[i] + k * (ch.get_value(f"cylinder[{i + 1}].displacement") - x0)
             + c * ch.get_value(f"cylinder[{i + 1}].velocity") for i in range(6)]
        for i in range(6):
            ch.set_value(f"cylinder[{i + 1}].force", f[i])
        ch.do_step(s * h, h)
        if s >= 1500:
            loads += [ch.get_value(f"wheel[{i}].contact_force") for i in range(1, 7)]
            forces += f
    need = forces / 400 + p.wheel_assembly_mass_kg * 9.81
    ratio = loads / 400 / need
    assert np.all(np.abs(ratio[1:5] - 1.0) < 0.02), ratio
    assert np.all((ratio[[0, 5]] >= 1.0) & (ratio[[0, 5]] < 1.08)), ratio


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["trapezoid", "step"])
def test_chain_traverse_20s(make_chassis, kind):
    """20 s over the obstacle at 1 km/h: the chain's closure gap stays below 6 mm at every
    hinge, no wheel passes its hard limit (never through the hull), shoes dip into the road
    by less than 30 mm where the chain drapes over a corner (prototype: ~26 mm), the speed
    is held (+-1 %) and the hull rose over the obstacle."""
    road = Road(kind=kind)
    ch = make_chassis(track="chain", road=road)
    p = ch.params
    res = traverse(ch, t_end=20.0, every=20, shoes=True)
    assert res["gap_max"] < 0.006, f"hinge gap {res['gap_max'] * 1e3:.1f} mm"
    assert res["x_max"] < p.wheel_travel_max_m + 1e-3
    pen = road_penetration(road, res["shoe_centres"], 0.5 * p.shoe_thickness_m)
    assert pen.max() < 0.030, f"shoe penetration {pen.max() * 1e3:.1f} mm"
    assert np.all(np.abs(res["vx"] - SPEED) < 1e-2 * SPEED)
    assert res["z_max"] > 0.05
