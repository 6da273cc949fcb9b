"""The linear-implicit coupling (cosim.algorithms.linear_implicit) on scripted units.

Checks against: the exact solution (matrix exponential of the monolithic system) of a
wheel pushed by a stiff Maxwell element, stable and convergent at steps where explicit
coupling diverges (c h / m = 5), and of two masses joined by a soft spring, more
accurate than gauss-seidel at equal step; an elastic wall contact, whose
exact rebound speed equals the impact speed (energy conserved), with and without the
step refinement; the scripted unit's exact closed-loop step under a law against the
same system written as one LTI unit; capability errors naming the unit; ``jacobian: full``
against the exact solution of two masses cross-coupled by a spring (to round-off, where
``ports`` leaves the cross terms out), ``refresh_every`` against the probe count its
definition gives and a DOP853 reference of a hardening (nonlinear) coupling spring.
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
from cosim.units.base import InputLaw, UnitBase, VariableInfo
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


# two 20 kg masses, each on a 2e5 N/m spring to ground, joined by a coupling spring: the force
# on each depends on both positions (cross-port terms a ports-only Jacobian leaves out)
MC, KG, KC = 20.0, 2.0e5, 5.0e5


class CouplingSprings(UnitBase):
    """Stateless springs: a.force = -KG xa - fc, b.force = -KG xb + fc, fc = KC (d + cubic d^3 / d0^2),
    d = xa - xb (N, m); cubic = 0 is linear."""

    can_rollback = True

    def __init__(self, cubic: float = 0.0, d0: float = 0.01) -> None:
        self.name = "springs"
        self.cubic, self.d0 = cubic, d0
        self.x = [0.0, 0.0]

    def variables(self):
        return {**{f"{p}.position": VariableInfo(f"{p}.position", "input", "Real", "m") for p in "ab"},
                **{f"{p}.force": VariableInfo(f"{p}.force", "output", "Real", "N") for p in "ab"}}

    def set(self, values):
        self.x = [float(values.get("a.position", self.x[0])), float(values.get("b.position", self.x[1]))]

    def forces(self, xa: float, xb: float) -> tuple[float, float]:
        d = xa - xb
        fc = KC * (d + self.cubic * d**3 / self.d0**2)
        return -KG * xa - fc, -KG * xb + fc

    def get(self, names):
        fa, fb = self.forces(*self.x)
        return [fa if n == "a.force" else fb for n in names]

    def step(self, t, h):
        pass

    def save_state(self):
        return list(self.x)

    def restore_state(self, s):
        self.x = list(s)


def _coupled(algorithm, h: float, *, cubic: float = 0.0, t_end: float = 0.2):
    """(RMS position error of both masses against the monolithic reference (m), run result)."""
    masses = LinearUnit(name="masses", a=[[0, 1, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0]],
                        b=[[0, 0], [1 / MC, 0], [0, 0], [0, 1 / MC]], c=np.eye(4).tolist(), d=[[0, 0]] * 4,
                        x0=[0.01, 0.0, 0.0, 0.0], inputs=[("a.force", "N"), ("b.force", "N")],
                        outputs=[("a.position", "m"), ("a.velocity", "m/s"), ("b.position", "m"), ("b.velocity", "m/s")])
    springs = CouplingSprings(cubic)
    conns = (connect("springs.a.force", "masses.a.force") + connect("springs.b.force", "masses.b.force")
             + connect("masses.a.position", "springs.a.position") + connect("masses.b.position", "springs.b.position"))
    rec = MemoryRecorder()
    res = Master(System(units=[masses, springs], connections=conns), algorithm=algorithm, macro_step=h,
                 observers=[rec], extrapolation="constant", feedthrough=["springs"]).run(t_end)
    assert res.ok, res.message
    f = rec.frame()
    y0 = np.array([0.01, 0.0, 0.0, 0.0])
    if cubic == 0.0:
        mono = np.array([[0, 1, 0, 0], [-(KG + KC) / MC, 0, KC / MC, 0], [0, 0, 0, 1], [KC / MC, 0, -(KG + KC) / MC, 0]])
        ref = np.array([expm(mono * t) @ y0 for t in f["time"]])
    else:
        from scipy.integrate import solve_ivp

        def rhs(t, y):
            fa, fb = springs.forces(y[0], y[2])
            return [y[1], fa / MC, y[3], fb / MC]

        ref = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-15, t_eval=f["time"]).y.T
    err = float(np.sqrt(np.mean((f["masses.a.position"] - ref[:, 0]) ** 2 + (f["masses.b.position"] - ref[:, 2]) ** 2)))
    return err, res


def test_full_jacobian_keeps_the_cross_terms_exactly() -> None:
    """Linear springs, constant extrapolation: with ``full`` the law is the providers' exact
    response (u = D y), and the receiver steps exactly under a law, so the result equals the
    matrix exponential of the monolithic system to round-off; ``ports`` pairs a.force with
    a's outputs only and misses the coupling spring's pull from b."""
    for h in (2e-3, 1e-3):
        e_full, res = _coupled(LinearImplicit(receiver="masses", jacobian="full"), h, t_end=0.1)
        e_ports, _ = _coupled(LinearImplicit(receiver="masses", jacobian="ports"), h, t_end=0.1)
        assert e_full < 1e-12, (h, e_full)
        assert e_ports > 1e-5, (h, e_ports)  # of a 10 mm oscillation


def test_refresh_every_reuses_the_jacobian() -> None:
    """On linear springs the Jacobian is constant, so refreshing it every 5 steps gives the
    same run to round-off, at the probe count the definition gives: one prediction per step
    plus one probe per receiver output driving the springs (2) at steps 0, 5, 10, ..."""
    h, t_end = 1e-3, 0.1
    n = int(round(t_end / h))
    e1, r1 = _coupled(LinearImplicit(receiver="masses", jacobian="full", refresh_every=1), h, t_end=t_end)
    e5, r5 = _coupled(LinearImplicit(receiver="masses", jacobian="full", refresh_every=5), h, t_end=t_end)
    assert abs(e5 - e1) < 1e-12
    assert r1.algorithm["refinements"] == r5.algorithm["refinements"] == 0
    assert r1.algorithm["probes_total"] == n + 2 * n
    assert r5.algorithm["probes_total"] == n + 2 * math.ceil(n / 5)


def test_stale_jacobian_still_converges_on_a_nonlinear_provider() -> None:
    """A hardening coupling spring (stiffness doubles at 10 mm): against a DOP853 reference,
    refresh_every = 10 converges as the step falls (the staleness spans less time) but costs
    accuracy against a fresh Jacobian every step at equal step."""
    e_stale = {h: _coupled(LinearImplicit(receiver="masses", jacobian="full", refresh_every=10), h, cubic=1.0,
                           t_end=0.1)[0] for h in (1e-3, 2.5e-4)}
    e_fresh, _ = _coupled(LinearImplicit(receiver="masses", jacobian="full"), 2.5e-4, cubic=1.0, t_end=0.1)
    assert e_stale[2.5e-4] < 0.25 * e_stale[1e-3], e_stale  # at least first order in the step (4x shorter)
    assert e_fresh < e_stale[2.5e-4], (e_fresh, e_stale)
    assert e_fresh < 1e-4  # of a 10 mm oscillation
