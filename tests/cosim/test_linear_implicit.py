"""The linear-implicit coupling (cosim.algorithms.linear_implicit) on scripted units.

Checks against: the exact solution (matrix exponential of the monolithic system) of a
wheel pushed by a stiff Maxwell element, stable and convergent at steps where explicit
coupling diverges (c h / m = 5), and of two masses joined by a soft spring, more
accurate than gauss-seidel at equal step; an elastic wall contact, whose
exact rebound speed equals the impact speed (energy conserved), with and without the
step refinement; the scripted unit's exact closed-loop step under a law against the
same system written as one LTI unit; capability errors naming the unit.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.algorithms.linear_implicit import LinearImplicit
from cosim.connections import connect
from cosim.errors import BadInput, CapabilityError
from cosim.master import Master, System
from cosim.observers import MemoryRecorder
from cosim.units.base import InputLaw
from scipy.linalg import expm

from cosim.units.scripted import LinearUnit, TwoMassParameters, two_mass_exact_series, two_mass_split
from cosim_analytic import Wall

# a 20 kg wheel on a 2e5 N/m spring, pushed by a stiff Maxwell element (2e7 N/m in series with
# 5e4 N.s/m: relaxes in 2.5 ms, then acts as a damper; explicit coupling needs h < 2 m / c = 0.8 ms),
# the shape of a cylinder's oil column behind its damping pipe
M, K1, KS, CS = 20.0, 2.0e5, 2.0e7, 5.0e4


def _maxwell(algorithm, h: float, t_end: float = 0.1, extrapolation: str = "linear"):
    mass = LinearUnit(name="wheel", a=[[0, 1], [-K1 / M, 0]], b=[[0], [1 / M]], c=[[1, 0], [0, 1]], d=[[0], [0]],
                      x0=[0.0, 1.0], inputs=[("force", "N")], outputs=[("position", "m"), ("velocity", "m/s")])
    # element force on the wheel f: f' = -KS v - (KS / CS) f
    elem = LinearUnit(name="element", a=[[-KS / CS]], b=[[-KS]], c=[[1]], d=[[0]], x0=[0.0],
                      inputs=[("port_velocity", "m/s")], outputs=[("force", "N")])
    system = System(units=[mass, elem], connections=connect("element.force", "wheel.force")
                    + connect("wheel.velocity", "element.port_velocity"))
    rec = MemoryRecorder()
    res = Master(system, algorithm=algorithm, macro_step=h, observers=[rec], extrapolation=extrapolation).run(t_end)
    f = rec.frame()
    mono = np.array([[0, 1, 0], [-K1 / M, 0, 1 / M], [0, -KS, -KS / CS]])
    ex = np.array([expm(mono * t) @ np.array([0.0, 1.0, 0.0]) for t in f["time"]])
    err = float(np.sqrt(np.mean((f["wheel.velocity"] - ex[:, 1]) ** 2)))
    return err, res, f


def test_stiff_damper_stable_and_convergent_where_explicit_coupling_fails() -> None:
    """c h / m = 5 at 2 ms: gauss-seidel is off by more than the 1 m/s the wheel starts with (or
    blows up) with either extrapolation; linear-implicit (linear extrapolation: the element gets
    the step mean of the wheel's velocity) follows the exact solution and converges at second
    order as h halves; at 1 ms it beats gauss-seidel's best."""
    for ex in ("constant", "linear"):
        err_gs, res_gs, _ = _maxwell("gauss-seidel", 2e-3, extrapolation=ex)
        assert not (res_gs.ok and err_gs < 0.3), (ex, err_gs)
    errs = {}
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        e, res, _ = _maxwell(LinearImplicit(receiver="wheel"), h)
        assert res.ok, res.message
        errs[h] = e
    assert errs[2e-3] < 0.1, errs
    assert errs[1e-3] / errs[5e-4] > 3.0 and errs[5e-4] / errs[2.5e-4] > 3.0, errs
    gs_best = min(_maxwell("gauss-seidel", 1e-3, extrapolation=ex)[0] for ex in ("constant", "linear"))
    assert errs[1e-3] < 0.7 * gs_best, (errs, gs_best)


def _run(p: TwoMassParameters, algorithm, h: float, t_end: float = 0.2, extrapolation: str = "constant"):
    a, b = two_mass_split(p, coupling="force-displacement")
    system = System(units=[a, b], connections=connect("mass2.force", "mass1.force")
                    + connect("mass1.position", "mass2.port_position"))
    rec = MemoryRecorder()
    res = Master(system, algorithm=algorithm, macro_step=h, extrapolation=extrapolation, observers=[rec],
                 feedthrough=["mass2"]).run(t_end)
    return rec.frame(), res


def _err(frame, p: TwoMassParameters) -> float:
    ex = two_mass_exact_series(p, frame["time"])
    return float(np.sqrt(np.mean((frame["mass1.position"] - ex[:, 0]) ** 2 + (frame["mass2.position"] - ex[:, 2]) ** 2)))


def test_more_accurate_than_gauss_seidel_at_equal_step() -> None:
    """On the default (soft) two-mass system at 2 ms: the law carries the spring over the step."""
    p = TwoMassParameters()
    e_li = _err(_run(p, LinearImplicit(receiver="mass1"), 2e-3, t_end=4.0)[0], p)
    e_gs = _err(_run(p, "gauss-seidel", 2e-3, t_end=4.0)[0], p)
    assert e_li < 0.5 * e_gs, (e_li, e_gs)


def _bounce(algorithm, h: float = 1e-2, t_end: float = 0.3):
    """A free 1 kg mass at 1 m/s hits the wall (k = 4e5 N/m: 5 ms contact). Returns v after."""
    mass = LinearUnit(name="mass", a=[[0, 1], [0, 0]], b=[[0], [1]], c=[[1, 0], [0, 1]], d=[[0], [0]],
                      x0=[-0.105, 1.0], inputs=[("force", "N")], outputs=[("position", "m"), ("velocity", "m/s")])
    system = System(units=[mass, Wall(4e5)], connections=connect("wall.force", "mass.force")
                    + connect("mass.position", "wall.position"))
    rec = MemoryRecorder()
    res = Master(system, algorithm=algorithm, macro_step=h, observers=[rec], feedthrough=["wall"]).run(t_end)
    assert res.ok, res.message
    return float(rec.frame()["mass.velocity"].iloc[-1]), res


def test_refinement_catches_a_contact_inside_the_step() -> None:
    """Exact: the mass leaves at -1 m/s. A 10 ms step holds a 5 ms contact: without refinement the
    law only learns of the wall after the step that hit it; halving the step where the law's force
    misses the wall's brings the rebound speed close to the exact one."""
    v_plain, _ = _bounce(LinearImplicit(receiver="mass", max_refinements=0))
    algo = LinearImplicit(receiver="mass", max_refinements=6, refine_rel_tol=0.01, refine_abs_tol=1.0)
    v_ref, res = _bounce(algo)
    assert res.algorithm["refinements"] > 0
    assert abs(v_ref + 1.0) < 0.05, v_ref
    assert abs(v_ref + 1.0) < 0.5 * abs(v_plain + 1.0), (v_ref, v_plain)


def test_scripted_unit_steps_a_law_exactly() -> None:
    """mass1 under F = f0 + r t + g (x - x0) must equal the LTI unit with that spring built in."""
    k, f0, r = 50.0, 2.0, -3.0
    law_unit = LinearUnit(name="m", a=[[0, 1], [0, 0]], b=[[0], [1]], c=[[1, 0], [0, 1]], d=[[0], [0]],
                          x0=[0.1, 0.0], inputs=[("force", "N")], outputs=[("position", "m"), ("velocity", "m/s")])
    law_unit.set({"force": f0})
    law_unit.set_input_law(InputLaw(terms=(("force", "position", -k, 0.1),), rates=(("force", r),), t_start_s=0.0))
    # the same system: x'' = f0 + r t - k (x - 0.1), with t as a state (t' = 1, 1' = 0)
    ref = LinearUnit(name="ref", a=[[0, 1, 0, 0], [-k, 0, r, f0 + 0.1 * k], [0, 0, 0, 1], [0, 0, 0, 0]],
                     b=[[0]] * 4, c=[[1, 0, 0, 0]], d=[[0]], x0=[0.1, 0.0, 0.0, 1.0],
                     inputs=[("u", "1")], outputs=[("x", "m")])
    for n in range(10):
        law_unit.step(n * 0.05, 0.05)
        ref.step(n * 0.05, 0.05)
    assert law_unit.state[0] == pytest.approx(ref.state[0], rel=1e-9, abs=1e-12)
    assert law_unit.state[1] == pytest.approx(ref.state[1], rel=1e-9, abs=1e-12)


def test_capabilities_are_checked_with_the_unit_named() -> None:
    a, b = two_mass_split(TwoMassParameters(), coupling="force-displacement", mass2_can_rollback=False)
    system = System(units=[a, b], connections=connect("mass2.force", "mass1.force")
                    + connect("mass1.position", "mass2.port_position"))
    with pytest.raises(CapabilityError, match="mass2.*cannot save and restore"):
        Master(system, algorithm=LinearImplicit(receiver="mass1"), macro_step=1e-3)
    with pytest.raises(BadInput, match="receiver 'nope' is not a unit"):
        Master(system, algorithm=LinearImplicit(receiver="nope"), macro_step=1e-3)
    with pytest.raises(CapabilityError, match="'wall'.*does not accept input laws"):
        mass = LinearUnit(name="mass", a=[[0]], b=[[1]], c=[[1]], d=[[0]], x0=[0.0],
                          inputs=[("force", "N")], outputs=[("position", "m")])
        s2 = System(units=[mass, Wall(1.0)], connections=connect("mass.position", "wall.position")
                    + connect("wall.force", "mass.force"))
        Master(s2, algorithm=LinearImplicit(receiver="wall"), macro_step=1e-3)
    with pytest.raises(BadInput, match="jacobian"):
        LinearImplicit(jacobian="diagonal")
    assert math.isfinite(LinearImplicit().perturbation)
