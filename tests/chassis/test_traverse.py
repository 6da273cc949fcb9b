"""Band traverses of the paper's obstacles: geometry (no wheel in the road or through the hull),
speed held, the 200 mm step climbed; references are the road geometry and the parameters."""
from __future__ import annotations

import numpy as np
import pytest

from chassis import Road
from chassis_testlib import road_penetration, traverse

SPEED = 1.0 / 3.6


@pytest.mark.parametrize("kind", ["trapezoid", "step", "crts"])
def test_band_traverse_geometry_and_speed(make_chassis, kind):
    """20 s over the obstacle at 1 km/h with a spring-damper suspension:
    - no wheel (radius + band thickness) penetrates the road by more than 15 mm (penalty
      contact: the deepest seen is the peak contact force / stiffness, a few mm);
    - no wheel goes past its hard compression limit, so never through the hull frame;
    - hull.vx = 1 km/h to 1e-4 (the drive holds the speed), hull.x = v t to 1 mm."""
    road = Road(kind=kind)
    ch = make_chassis(road=road)
    p = ch.params
    res = traverse(ch, t_end=20.0, every=10)
    r_eff = p.wheel_radius_m + p.shoe_thickness_m
    pen = road_penetration(road, res["wheel_centres"], r_eff)
    assert pen.max() < 0.015, f"max wheel penetration {pen.max() * 1e3:.1f} mm"
    assert res["x_max"] < p.wheel_travel_max_m + 1e-3
    assert res["x_min"] > p.wheel_travel_min_m - 1e-3
    assert np.all(np.abs(res["vx"] - SPEED) < 1e-4 * SPEED)
    assert res["hull_x_end"] == pytest.approx(SPEED * 20.0, abs=1e-3)
    # the obstacle was really crossed: the hull rose over it
    assert res["z_max"] > 0.05


def test_band_climbs_the_200mm_step(make_chassis):
    """Step 200 mm (paper Fig. 11c) staying up: after 20 s the whole vehicle is on top, so the
    hull sits at the step height above its start (reference: the road geometry) with all
    wheels back near their static compression."""
    ch = make_chassis(road=Road(kind="step"))
    p = ch.params
    traverse(ch, t_end=20.0, every=100)
    assert ch.get_value("hull.z") == pytest.approx(0.200, abs=0.002)
    assert abs(ch.get_value("hull.pitch")) < 2e-3
    for i in range(1, 7):
        assert ch.get_value(f"cylinder[{i}].displacement") == pytest.approx(p.static_compression_m, abs=0.003)
