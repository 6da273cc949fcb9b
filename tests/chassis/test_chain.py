"""Chain track: closure, speed, force balances at rest, slack, and the numba chain against PyBullet's.

Both integrators (chain_integrator numba, the default, and pybullet, the reference) are
held to the same independent checks where they are cheap; the slow tests cross the
obstacles and compare the two over a whole crossing.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from chassis import Road
from chassis.track_chain import chain_start
from chassis_testlib import road_penetration, traverse

SPEED = 1.0 / 3.6
INTEGRATORS = ["numba", "pybullet"]


def _settle(ch, *, t_settle: float = 1.5, t_mean: float = 0.4, tension=None) -> dict:
    """Hold the chassis at rest on a stiff, critically damped spring suspension (150 kN/m about
    static_compression_m, the static forces at it) for t_settle (s), then average over t_mean
    (s): the cylinder forces applied, every output, the chain forces; at the end the shoes,
    the hinge gaps and the outputs ("end"). tension(x) (N): a spring
    law for the tension cylinder, x = tension.displacement (m); None holds the default force."""
    p = ch.params
    f0 = ch.static_cylinder_forces()
    x0 = p.static_compression_m
    k = 150e3
    c = 2.0 * math.sqrt(k * p.hull_mass_kg / 6)
    h = p.physics_step_s
    names = [v.name for v in ch.variables() if v.causality == "output"]
    n_settle, n_mean = int(round(t_settle / h)), int(round(t_mean / h))
    forces, outs = np.zeros(7), np.zeros(len(names))
    res = {"road": np.zeros(2), "idler": np.zeros(2), "sprocket": np.zeros(2)}
    hinge = None
    for s in range(n_settle + n_mean):
        f = [f0[i] + k * (ch.get_value(f"cylinder[{i + 1}].displacement") - x0)
             + c * ch.get_value(f"cylinder[{i + 1}].velocity") for i in range(6)]
        for i in range(6):
            ch.set_value(f"cylinder[{i + 1}].force", f[i])
        if tension is not None:
            ch.set_value("tension.force", tension(ch.get_value("tension.displacement")))
        ft = ch.get_value("tension.force")
        ch.do_step(s * h, h)
        if s >= n_settle:
            forces += f + [ft]
            outs += [ch.get_value(nm) for nm in names]
            cf = ch.chain_forces()
            for key in res:
                res[key] += cf[key]
            if cf["hinge_n"] is not None:
                hinge = cf["hinge_n"] if hinge is None else hinge + cf["hinge_n"]
    out = {nm: v / n_mean for nm, v in zip(names, outs)}
    out |= {"forces": forces / n_mean, "hinge": None if hinge is None else hinge / n_mean,
            **{k_: v / n_mean for k_, v in res.items()}, "shoes": ch.shoe_centres_m(), "gaps": ch.hinge_gaps_m(),
            "end": {nm: ch.get_value(nm) for nm in names}}
    return out


def _total_mass(ch) -> float:
    p = ch.params
    return (p.hull_mass_kg + 6 * p.wheel_assembly_mass_kg + p.idler_mass_kg + p.sprocket_mass_kg
            + len(ch.shoe_centres_m()) * p.shoe_mass_kg)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_chain_layout_closes_with_shoe_pitch(make_chassis, integrator):
    """The generated chain: ~90 shoes whose consecutive centres are one pitch apart on
    straight runs (rigid shoes), and the hinges start closed (gap < 1e-6 m)."""
    ch = make_chassis(track="chain", chain_integrator=integrator)
    p = ch.params
    shoes = ch.shoe_centres_m()
    assert 80 <= len(shoes) <= 100
    d = np.linalg.norm(np.diff(np.vstack([shoes, shoes[:1]]), axis=0), axis=1)
    assert np.all(d <= p.sprocket_pitch_m + 1e-6)
    assert np.median(d) == pytest.approx(p.sprocket_pitch_m, abs=1e-6)
    assert ch.hinge_gaps_m().max() < 1e-6


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_chain_flat_run_holds_together(make_chassis, integrator):
    """2 s on flat ground with a spring-damper suspension: the chain stays closed (every hinge
    gap < 4 mm; numba's hinges are solved exactly: < 0.1 mm), the speed is held at 1 km/h
    (+-1 %), the shoes stay on the road (< 5 mm into it), the sprocket turns with the chain
    (its mean rate over the last 0.2 s is v / r_pitch within 0.5 %: the teeth keep it in
    mesh, nothing drives it) and the idler's force balance holds: with both runs leaving the
    idler (~180 deg wrap) the measured track tension is tension.force / 2 within 20 %."""
    ch = make_chassis(track="chain", chain_integrator=integrator)
    p = ch.params
    res = traverse(ch, t_end=2.0, every=50, shoes=True)
    assert res["gap_max"] < (0.004 if integrator == "pybullet" else 1e-4)
    assert np.all(np.abs(res["vx"] - SPEED) < 1e-2 * SPEED)
    pen = road_penetration(Road(kind="flat"), res["shoe_centres"], 0.5 * p.shoe_thickness_m)
    assert pen.max() < 0.005
    tensions, rates = [], []
    for s in range(200):  # average over the teeth's mesh ripple
        ch.do_step(2.0 + s * p.physics_step_s, p.physics_step_s)
        tensions.append(ch.get_value("track.tension"))
        rates.append(ch.chain_forces()["sprocket_rate_rad_per_s"])
    assert np.mean(tensions) == pytest.approx(0.5 * ch.get_value("tension.force"), rel=0.2)
    assert np.mean(rates) == pytest.approx(SPEED / p.sprocket_pitch_radius_m, rel=5e-3)
    assert math.isnan(make_chassis(track="band").get_value("track.tension"))


@pytest.fixture(scope="module")
def settled():
    """Both integrators settled at rest on flat ground (see _settle), built once."""
    from chassis import ChassisParameters, TrackedChassis

    out = {}
    for integ in INTEGRATORS:
        with TrackedChassis(params=ChassisParameters(chain_integrator=integ), road=Road(kind="flat"),
                            track="chain") as ch:
            out[integ] = (_settle(ch, t_settle=1.5, t_mean=0.4), ch.params, _total_mass(ch))
    return out


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_chain_wheel_loads_balance_the_cylinders(settled, integrator):
    """At rest on flat ground each wheel's contact force output carries what Newton says its
    prismatic joint needs: cylinder force + wheel weight, within 2 % on the inner wheels
    2-5, whose shoe contacts are horizontal; the end wheels, where the chain bends up
    towards idler and sprocket, see tilted normals: their force is at least that load and
    within 8 % of it. Checks the contact outputs against the forces the test applied."""
    s, p, _ = settled[integrator]
    loads = np.array([s[f"wheel[{i}].contact_force"] for i in range(1, 7)])
    need = s["forces"][:6] + p.wheel_assembly_mass_kg * p.gravity_m_per_s2
    ratio = loads / need
    assert np.all(np.abs(ratio[1:5] - 1.0) < 0.02), ratio
    assert np.all((ratio[[0, 5]] >= 1.0) & (ratio[[0, 5]] < 1.08)), ratio


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_chain_at_rest_the_road_carries_the_weight(settled, integrator):
    """At rest the loads sum to the weight: the road's vertical force on the shoes equals the
    whole vehicle's weight (hull, wheels, idler, sprocket, every shoe; masses x g) within
    0.5 %, and the hull with idler and sprocket hangs on what holds it: the six cylinder
    forces plus the shoes' vertical pushes on idler and sprocket equal their weight within
    1 %. Independent of the contact model: Newton on two free bodies."""
    s, p, m_total = settled[integrator]
    g = p.gravity_m_per_s2
    assert s["road"][1] == pytest.approx(m_total * g, rel=5e-3)
    hung = sum(s["forces"][:6]) + s["idler"][1] + s["sprocket"][1]
    assert hung == pytest.approx((p.hull_mass_kg + p.idler_mass_kg + p.sprocket_mass_kg) * g, rel=1e-2)


def test_chain_numba_settles_as_pybullet(settled):
    """The numba chain at rest against PyBullet's (both at 1 ms): each wheel load within 4 %
    (4.7-4.9 kN at the end wheels, ~2.5 kN inside) and the hull within 1.5 mm of PyBullet's
    height (PyBullet's rigid contacts, at 10 solver sweeps, let the hull sit ~1 mm lower; the
    test's 150 kN/m springs turn that into up to ~150 N per wheel); the measured track tension
    within 2 %. The idler: PyBullet's sweeps leave its hinges open (~0.3 mm each at 1 ms),
    a chain longer by their sum L, so its idler stands out by ~L / 2 (both runs leave it)
    where numba's rigid chain keeps its length: the two idlers differ by that within 3 mm."""
    a, b = settled["numba"][0], settled["pybullet"][0]
    for i in range(1, 7):
        assert a[f"wheel[{i}].contact_force"] == pytest.approx(b[f"wheel[{i}].contact_force"], rel=0.04)
    assert abs(a["hull.z"] - b["hull.z"]) < 1.5e-3
    assert a["track.tension"] == pytest.approx(b["track.tension"], rel=0.02)
    stretch = b["gaps"].sum()
    assert stretch > 0.01 and a["gaps"].sum() < 1e-3
    assert abs((a["tension.displacement"] - b["tension.displacement"]) - 0.5 * stretch) < 3e-3


def _idler_cut(ch, s: dict) -> tuple[float, float, float]:
    """(tension cylinder force, x force of the chain cut on both sides of the idler wrap,
    ratio of the two cut tensions) at rest. Free body: the idler, the shoes wrapped on it and
    one more on each side, cut at the hinges beyond (numba's hinge forces); the idler found
    from the start geometry and the outputs (hull pose, tension.displacement)."""
    p = ch.params
    start = chain_start(p)
    e = s["end"]  # the pose the shoes were read at
    th = e["hull.pitch"]
    X, Z = e["hull.x"], e["hull.z"] + start.z0
    a = p.idler_x_m - (start.idler + e["tension.displacement"])
    cx = X + a * math.cos(th) - p.idler_z_m * math.sin(th)
    cz = Z + a * math.sin(th) + p.idler_z_m * math.cos(th)
    sh = s["shoes"]
    idx = np.flatnonzero(np.hypot(sh[:, 0] - cx, sh[:, 1] - cz)
                         < p.idler_radius_m + 0.5 * p.shoe_thickness_m + 5e-4)
    assert len(idx) >= 4 and idx[-1] - idx[0] == len(idx) - 1, "the wrap is one run of consecutive shoes"
    n = len(sh)
    hf = s["hinge"]
    # hinge k's force acts on shoe k's front end (and reversed on shoe k+1's rear end)
    on_rear = -hf[(idx[0] - 2) % n]
    on_front = hf[(idx[-1] + 1) % n]
    return (s["forces"][6], float(-(on_rear[0] + on_front[0])),
            float(np.linalg.norm(on_rear) / np.linalg.norm(on_front)))


@pytest.mark.parametrize("preload", [4000.0, 8000.0])
def test_chain_tension_at_rest_balances_the_tensioner(make_chassis, preload):
    """The tension cylinder as a spring F = F0 + 200 kN/m x (x its compression), at rest: the
    chain's own tension (hinge forces) balances it. Free body: the idler with the shoes
    wrapped on it, cut at a hinge on each side; along the idler's axis (world x at zero
    pitch) the spring's force equals the x force the two cut hinges carry, within 1 %, and
    the two cuts carry equal tension within 5 % (the idler is frictionless; what differs is
    the weight of the wrapped shoes). So the chain's tension is the tensioner's force over
    the sum of the two runs' direction cosines (~1.75 here): the median hinge force is
    0.5-0.65 of the spring's force at both preloads."""
    ch = make_chassis(track="chain")
    s = _settle(ch, t_settle=1.5, t_mean=0.3, tension=lambda x: preload + 2e5 * x)
    f_spring, f_cut, ratio = _idler_cut(ch, s)
    assert f_spring == pytest.approx(preload + 2e5 * s["tension.displacement"], rel=1e-3)
    assert f_cut == pytest.approx(f_spring, rel=0.01)
    assert ratio == pytest.approx(1.0, abs=0.05)
    top = np.linalg.norm(s["hinge"], axis=1)
    assert 0.5 * f_spring < np.median(top) < 0.65 * f_spring


def test_chain_goes_slack_without_tension(make_chassis):
    """Slack: with the tension cylinder's force taken away the chain carries no tension the
    tensioner would give it (its median hinge force falls below 15 % of the tensioned
    chain's, what remains is the runs' own weight), the idler is pushed in by the chain's
    weight as it sags, and the road still carries the whole weight within 1.5 % (the slack
    runs flap as the chain turns: the average over 0.2 s is not at rest)."""
    taut = _settle(make_chassis(track="chain"), t_settle=1.0, t_mean=0.2)
    ch = make_chassis(track="chain")
    slack = _settle(ch, t_settle=1.0, t_mean=0.2, tension=lambda x: 0.0)
    t_taut = np.median(np.linalg.norm(taut["hinge"], axis=1))
    t_slack = np.median(np.linalg.norm(slack["hinge"], axis=1))
    assert t_slack < 0.15 * t_taut
    assert slack["tension.displacement"] > taut["tension.displacement"] + 0.01
    assert slack["road"][1] == pytest.approx(_total_mass(ch) * ch.params.gravity_m_per_s2, rel=0.015)


def _crossing(make_chassis, t_end: float, every: int, **params) -> np.ndarray:
    """Spring-damper suspension (chassis_testlib.traverse's law) over the trapezoid; rows of
    hull z, pitch, idler displacement, track tension, wheel 1 and wheel 5 loads every
    `every` physics steps."""
    ch = make_chassis(track="chain", road=Road(kind="trapezoid", obstacle_start_m=params.pop("start", 2.5)),
                      **params)
    p = ch.params
    f0 = ch.static_cylinder_forces()
    h = p.physics_step_s
    names = ["hull.z", "hull.pitch", "tension.displacement", "track.tension", "wheel[1].contact_force",
             "wheel[5].contact_force"]
    rows = []
    for s in range(int(round(t_end / h))):
        for i in range(6):
            x = ch.get_value(f"cylinder[{i + 1}].displacement")
            v = ch.get_value(f"cylinder[{i + 1}].velocity")
            ch.set_value(f"cylinder[{i + 1}].force", f0[i] + 60e3 * (x - p.static_compression_m) + 4e3 * v)
        ch.do_step(s * h, h)
        if s % every == every - 1:
            rows.append([ch.get_value(n) for n in names])
    return np.array(rows)


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a * a)))


def test_chain_numba_converges_in_its_sub_step(make_chassis):
    """The numba chain climbing the trapezoid (4 s, the front on the ramp from ~0.5 s) at its
    0.25 ms sub-step against itself at 0.0625 ms: the hull's height and pitch within 0.3 mm
    and 0.3 mrad RMS (their motion: ~20 mm, ~40 mrad), the idler within 0.3 mm RMS. What the
    0.25 ms step of the shipped scenarios leaves is well below the model's difference from
    PyBullet's chain (test_chain_crossing_numba_matches_pybullet)."""
    coarse = _crossing(make_chassis, 4.0, 5, start=2.05)
    fine = _crossing(make_chassis, 4.0, 5, start=2.05, chain_substep_max_s=6.25e-5)
    assert np.ptp(fine[:, 0]) > 0.01  # it climbed
    assert _rms(coarse[:, 0] - fine[:, 0]) < 3e-4
    assert _rms(coarse[:, 1] - fine[:, 1]) < 3e-4
    assert _rms(coarse[:, 2] - fine[:, 2]) < 3e-4


@pytest.mark.slow
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("kind", ["trapezoid", "step"])
def test_chain_traverse_20s(make_chassis, kind, integrator):
    """20 s over the obstacle at 1 km/h: the chain's closure gap stays below 6 mm at every
    hinge, no wheel passes its hard limit (never through the hull), shoes dip into the road
    by less than 30 mm where the chain drapes over a corner (prototype: ~26 mm), the speed
    is held (+-1 %) and the hull rose over the obstacle."""
    road = Road(kind=kind)
    ch = make_chassis(track="chain", road=road, chain_integrator=integrator)
    p = ch.params
    res = traverse(ch, t_end=20.0, every=20, shoes=True)
    assert res["gap_max"] < 0.006, f"hinge gap {res['gap_max'] * 1e3:.1f} mm"
    assert res["x_max"] < p.wheel_travel_max_m + 1e-3
    pen = road_penetration(road, res["shoe_centres"], 0.5 * p.shoe_thickness_m)
    assert pen.max() < 0.030, f"shoe penetration {pen.max() * 1e3:.1f} mm"
    assert np.all(np.abs(res["vx"] - SPEED) < 1e-2 * SPEED)
    assert res["z_max"] > 0.05


@pytest.mark.slow
def test_chain_crossing_numba_matches_pybullet(make_chassis):
    """The whole trapezoid crossing (20 s, spring-damper suspension, 0.25 ms physics step) on
    the numba chain against PyBullet's, sampled every 5 ms. Tolerance, from PyBullet's own
    spread (its 0.25 ms run against its 0.125 ms run differs by ~1 mm and ~1 mrad RMS): hull
    height within 3 mm RMS and pitch within 3 mrad RMS (their motion: 21 mm and 35 mrad
    RMS; measured 1.7 mm, 1.5 mrad), the idler within 3 mm RMS (1.8 mm), wheel 1's load
    within 10 % of its mean RMS (5 %), the mean track tension within 1 % (3.3 kN, 0.03 %),
    and the share of time wheel 5 is unloaded (< 50 N: the lower run slack under it on the
    obstacle) within 5 points (numba 4.7 %, PyBullet 0.7 %)."""
    nb = _crossing(make_chassis, 20.0, 20, physics_step_s=2.5e-4)
    ref = _crossing(make_chassis, 20.0, 20, physics_step_s=2.5e-4, chain_integrator="pybullet")
    assert _rms(nb[:, 0] - ref[:, 0]) < 3e-3
    assert _rms(nb[:, 1] - ref[:, 1]) < 3e-3
    assert _rms(nb[:, 2] - ref[:, 2]) < 3e-3
    assert _rms(nb[:, 4] - ref[:, 4]) < 0.1 * np.mean(ref[:, 4])
    assert np.mean(nb[:, 3]) == pytest.approx(np.mean(ref[:, 3]), rel=0.01)
    t = (np.arange(len(ref)) + 1) * 5e-3
    unl = [float(np.mean(r[t > 2, 5] < 50.0)) for r in (nb, ref)]
    assert abs(unl[0] - unl[1]) < 0.05
