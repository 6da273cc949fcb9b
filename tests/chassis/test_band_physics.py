"""Band chassis on flat ground against hand-computed statics and the 2-DOF bounce/pitch model.

The track tension is set to 0 here so that the suspension springs are the only stiffness
between hull and wheels (the band's tension pull on the end wheels is tested separately).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from chassis_testlib import G, spring_loop


def hung_weight(p) -> float:
    """Weight hung on the hull besides its own (N): top run (idler to sprocket, one shoe per
    pitch), idler and sprocket."""
    top_run = p.shoe_mass_kg * abs(p.idler_x_m - p.sprocket_x_m) / p.sprocket_pitch_m
    return (top_run + p.idler_mass_kg + p.sprocket_mass_kg) * G


def test_static_sag_matches_hand_equilibrium(make_chassis):
    """Linear springs as external forces vs hand statics: the wheels carry the hull weight
    plus W (top run, idler, sprocket; half of W at the idler, half at the sprocket, which
    sit 0.02 m off-centre); force and moment balance on the hull give
    F_i = (M g + W) / 6 + M_W x_i / sum(x^2), M_W = W / 2 (x_idler + x_sprocket),
    so x_i = x_free + F_i / k; the hull's centre drops by the mean of x_i - x_static and
    pitches by -sum(dx_i x_i) / sum(x^2); each road contact carries F_i + m_w g."""
    ch = make_chassis()
    p = ch.params
    ch.set_value("tension.force", 0.0)
    k = 150e3
    w = hung_weight(p)
    share = (p.hull_mass_kg * G + w) / 6
    xs = np.array(p.wheel_x_m)
    forces = share + 0.5 * w * (p.idler_x_m + p.sprocket_x_m) * xs / np.sum(xs**2)
    x_free = p.static_compression_m + 0.020 - share / k
    x_hand = x_free + forces / k
    c = 2 * 1.0 * math.sqrt(k * p.hull_mass_kg / 6)  # critical for the bounce mode
    spring_loop(ch, k=k, c=c, x_free=x_free, t_end=4.0)
    for i in range(1, 7):
        assert ch.get_value(f"cylinder[{i}].displacement") == pytest.approx(x_hand[i - 1], abs=1e-6)
        assert ch.get_value(f"wheel[{i}].contact_force") == pytest.approx(forces[i - 1] + p.wheel_assembly_mass_kg * G, rel=1e-4)
    assert ch.get_value("hull.z") == pytest.approx(-0.020, abs=1e-6)
    pitch_hand = -float(np.sum((x_hand - x_hand.mean()) * xs) / np.sum(xs**2))
    assert ch.get_value("hull.pitch") == pytest.approx(pitch_hand, abs=2e-6)
    # the band keeps its length: the front and rear runs (centre lines idler - wheel 1 and
    # wheel 6 - sprocket, hull frame) shorten as the wheels come up; the idler takes up
    # half the length change (compression positive = pushed in)

    def runs(q1: float, q6: float) -> float:
        front = math.hypot(p.idler_x_m - xs[0], p.idler_z_m - (p.wheel_centre_z_m + q1))
        rear = math.hypot(p.sprocket_x_m - xs[5], p.sprocket_z_m - (p.wheel_centre_z_m + q6))
        return front + rear

    x0 = p.static_compression_m
    d_idler = 0.5 * (runs(x_hand[0], x_hand[5]) - runs(x0, x0))
    # the spans between wheels change too, by the tiny pitch-induced differences
    spans = sum(math.hypot(xs[i] - xs[i + 1], x_hand[i] - x_hand[i + 1]) - (xs[i] - xs[i + 1]) for i in range(5))
    assert ch.get_value("tension.displacement") == pytest.approx(d_idler + 0.5 * spans, abs=1e-6)
    assert ch.get_value("tension.displacement") < -0.005


def _frequency(signal: np.ndarray, h: float) -> float:
    """Angular frequency (rad/s) from the mean spacing of zero crossings of a free oscillation."""
    s = signal - signal.mean()
    idx = np.nonzero(np.diff(np.signbit(s)))[0]
    # linear interpolation of the crossing instants
    tc = (idx + s[idx] / (s[idx] - s[idx + 1])) * h
    half_periods = np.diff(tc)
    return math.pi / half_periods.mean()


@pytest.mark.parametrize("mode", ["bounce", "pitch"])
def test_natural_frequencies_match_two_dof_model(make_chassis, mode):
    """Free bounce and pitch with undamped linear springs vs the 2-DOF analytic model:
    w_b^2 = 6 k_e / M, w_p^2 = k_e sum(x_i^2) / I, k_e = k k_c / (k + k_c) (spring in series
    with the road contact), I = hull pitch inertia + the wheels' swing sum(m_w z_w^2) (the
    wheels sit 0.4 m below the centre of mass). Unsprung-mass effects are < 0.5 % here."""
    ch = make_chassis()
    p = ch.params
    ch.set_value("tension.force", 0.0)
    k = 150e3
    share = (p.hull_mass_kg * G + hung_weight(p)) / 6
    x_free = p.static_compression_m - share / k  # start exactly in equilibrium
    xs = np.array(p.wheel_x_m)
    if mode == "bounce":
        push = [500.0] * 6
        name = "hull.z"
    else:
        push = list(500.0 * xs / xs[0])
        name = "hull.pitch"
    kick = lambda s, i: push[i] if s < 10 else 0.0  # noqa: E731 - 10 ms push, then free
    h = p.physics_step_s
    rec = spring_loop(ch, k=k, c=0.0, x_free=x_free, t_end=3.0, extra=kick, record=[name])
    w_sim = _frequency(rec[name][50:], h)
    k_e = k * p.band_contact_stiffness_n_per_m / (k + p.band_contact_stiffness_n_per_m)
    if mode == "bounce":
        w_ref = math.sqrt(6 * k_e / p.hull_mass_kg)
    else:
        z_w = p.wheel_centre_z_m + p.static_compression_m
        inertia = p.pitch_inertia_kgm2 + 6 * p.wheel_assembly_mass_kg * z_w**2
        w_ref = math.sqrt(k_e * float(np.sum(xs**2)) / inertia)
    assert w_sim == pytest.approx(w_ref, rel=0.01)


def test_measured_accelerations_follow_newton(make_chassis):
    """A force step on the cylinders at rest: in that step the hull feels only the extra
    cylinder forces, so hull.az = sum dF / M and hull.pitch_acc = sum(dF_i x_i) / I (Newton),
    measured as the integrator's velocity change, no differentiation of positions."""
    ch = make_chassis()
    p = ch.params
    f0 = ch.static_cylinder_forces()
    h = p.physics_step_s
    ch.do_step(0.0, h)
    az0, pa0 = ch.get_value("hull.az"), ch.get_value("hull.pitch_acc")
    # at rest: near static equilibrium (the tension's small pitch moment is not balanced)
    assert abs(az0) < 1e-3 and abs(pa0) < 0.05
    xs = np.array(p.wheel_x_m)
    df = 1000.0 + 300.0 * xs  # bounce and pitch at once
    for i in range(6):
        ch.set_value(f"cylinder[{i + 1}].force", f0[i] + df[i])
    ch.do_step(h, h)
    assert ch.get_value("hull.az") - az0 == pytest.approx(df.sum() / p.hull_mass_kg, rel=1e-5)
    # the wheels hang 0.4 m below the centre of mass and swing with the pitch
    z_w = p.wheel_centre_z_m + p.static_compression_m
    inertia = p.pitch_inertia_kgm2 + 6 * p.wheel_assembly_mass_kg * z_w**2
    assert ch.get_value("hull.pitch_acc") - pa0 == pytest.approx(float(np.dot(df, xs)) / inertia, rel=2e-3)


def test_starts_at_rest_in_static_equilibrium(make_chassis):
    """With its default inputs (the static cylinder forces, tension included) and a stiff
    spring around them, the hull placed by the chassis stays put on flat ground: no
    settling transient larger than 0.1 mm / 1e-4 rad over 2 s (reference: rest)."""
    ch = make_chassis()
    p = ch.params
    f0 = ch.static_cylinder_forces()
    # the tension pulls the end wheels up: they need more than M g / 6 (hand: T sin(run angle))
    share = (p.hull_mass_kg * G + hung_weight(p)) / 6
    assert f0[0] > share + 0.3 * p.track_pretension_n and f0[5] > share + 0.3 * p.track_pretension_n
    assert f0[2] == pytest.approx(share, rel=1e-9)
    k = 150e3
    h = p.physics_step_s
    zs, ths = [], []
    for s in range(2000):
        for i in range(6):
            x = ch.get_value(f"cylinder[{i + 1}].displacement")
            ch.set_value(f"cylinder[{i + 1}].force", f0[i] + k * (x - p.static_compression_m))
        ch.do_step(s * h, h)
        zs.append(ch.get_value("hull.z"))
        ths.append(ch.get_value("hull.pitch"))
    assert max(abs(z) for z in zs) < 1e-4
    assert max(abs(t) for t in ths) < 1e-4


def test_hard_travel_limit_stops_the_wheels(make_chassis):
    """With no suspension force the hull falls 0.16 m onto its wheels (~1.8 m/s impact); the
    hard limit holds them: the overshoot stays below 5 mm and below the hull frame
    (wheel_travel_max_m + hull_frame_clearance_m), the geometric bound."""
    ch = make_chassis()
    p = ch.params
    rec = spring_loop(ch, k=0.0, c=0.0, x_free=0.0, t_end=2.0,
                      record=[f"cylinder[{i}].displacement" for i in range(1, 7)])
    worst = max(float(v.max()) for v in rec.values())
    assert worst > p.wheel_travel_max_m - 0.005  # it did sit down on the limit
    assert worst < p.wheel_travel_max_m + 0.005
    assert worst < p.wheel_travel_max_m + p.hull_frame_clearance_m
