"""The adaptive communication step (cosim.algorithms.adaptive) and the variable-step master.

Checks against: the exact solution (matrix exponential) of the two-mass oscillator, whose
error must fall as the tolerance is tightened, with each coupling and error estimate; an
elastic wall contact, whose exact rebound speed equals the impact speed (energy
conserved), met only by rejecting and shortening the steps at the contact while the
free flight goes at the longest step; the time grid t0 + k * tick, event times, output
grid points and the end time hit exactly (the master's own arithmetic, independent of
the algorithm); the controller's bounds; every option's validation with the field named.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.algorithms import Adaptive
from cosim.connections import connect
from cosim.errors import BadInput, CapabilityError
from cosim.master import Event, Master, System
from cosim.observers import MemoryRecorder
from cosim.units.scripted import LinearUnit
from cosim_analytic import PARAMS, Wall, build_system, rms_error


class StepLog:
    """Observer: the times of every row."""

    def __init__(self) -> None:
        self.times: list[float] = []

    def start(self, info) -> None:
        self.info = info

    def observe(self, n, t, row) -> None:
        self.times.append(t)

    def finish(self, result) -> None:
        self.result = result


def _with_probe() -> System:
    """The two masses and an integrator y' = u whose input only an event writes."""
    system, _, _ = build_system(PARAMS)
    probe = LinearUnit(name="probe", a=[[0]], b=[[1]], c=[[1]], d=[[0]], x0=[0.0], inputs=[("u", "1")],
                       outputs=[("y", "1")])
    return System(units=[*system.units, probe], connections=system.connections)


def _two_mass(algorithm: Adaptive, *, tick: float = 1e-3, t_end: float = 2.0, **master_kw):
    system, _, _ = build_system(PARAMS)
    rec, log = MemoryRecorder(), StepLog()
    res = Master(system, algorithm=algorithm, macro_step=tick, observers=[rec, log], **master_kw).run(t_end)
    assert res.ok, res.message
    return rms_error(rec.frame()), res, np.array(log.times)


@pytest.mark.parametrize("coupling, error, loose", [("gauss-seidel", "misfit", 1.0), ("linear-implicit", "misfit", 1.0),
                                                    ("gauss-seidel", "energy", 1e-3)])
def test_error_falls_with_the_tolerance(coupling, error, loose):
    """Two-mass oscillator against its exact solution (0.1 ms tick, steps up to 51 ms): a
    tolerance 30 times tighter gives a several times smaller error with more steps; the
    steps vary (the estimate drives them)."""
    kw = {"measure_energy": True} if error == "energy" else {}
    runs = []
    for abs_tol in (loose, loose / 30):
        alg = Adaptive(coupling=coupling, error=error, tolerance=1e-6, abs_tolerance=abs_tol, max_step_s=0.0512,
                       receiver="mass1")
        runs.append(_two_mass(alg, tick=1e-4, **kw))
    (e_loose, r_loose, t_loose), (e_tight, r_tight, _) = runs
    assert e_tight < 0.3 * e_loose, (e_tight, e_loose)
    assert r_tight.steps > 2 * r_loose.steps
    h = np.diff(t_loose)
    assert h.max() > 8 * h.min()


def test_rejects_and_shortens_steps_at_a_stiff_contact():
    """A 1 kg mass at 1 m/s hits an elastic wall (4e5 N/m: a 5 ms contact). Exact rebound:
    -1 m/s. In free flight the step grows to the longest (20 ms); at the contact steps are
    rejected and the smallest taken is far below the contact's duration; the rebound speed
    is exact to 3 %, where one fixed 20 ms step (linear-implicit, no refinement) is not."""
    from cosim.algorithms import LinearImplicit

    def bounce(algorithm):
        mass = LinearUnit(name="mass", a=[[0, 1], [0, 0]], b=[[0], [1]], c=[[1, 0], [0, 1]], d=[[0], [0]],
                          x0=[-0.105, 1.0], inputs=[("force", "N")], outputs=[("position", "m"), ("velocity", "m/s")])
        system = System(units=[mass, Wall(4e5)], connections=connect("wall.force", "mass.force")
                        + connect("mass.position", "wall.position"))
        rec, log = MemoryRecorder(), StepLog()
        tick = 2.5e-4 if isinstance(algorithm, Adaptive) else 2e-2
        res = Master(system, algorithm=algorithm, macro_step=tick, observers=[rec, log],
                     feedthrough=["wall"]).run(0.3)
        assert res.ok, res.message
        return float(rec.frame()["mass.velocity"].iloc[-1]), res, np.diff(log.times)

    alg = Adaptive(receiver="mass", tolerance=1e-3, abs_tolerance=20.0, max_step_s=2e-2)
    v, res, h = bounce(alg)
    assert res.algorithm["rejected"] > 0
    assert abs(v + 1.0) < 0.03, v
    assert h.max() == pytest.approx(2e-2) and h.min() <= 5e-3 / 10
    v_fixed, _, _ = bounce(LinearImplicit(receiver="mass", max_refinements=0))
    assert abs(v_fixed + 1.0) > 3 * abs(v + 1.0), (v_fixed, v)


def test_time_grid_events_output_grid_and_end_are_hit_exactly():
    """Every row is at t0 + k * tick for an integer k (the same float the master computes);
    no step passes an event's tick (the row before the event is at the event's tick or
    earlier, the first row after it applied the value), an output grid point or the end;
    the run ends exactly at t_end; the event applies at its tick (ceil of its time)."""
    t0, tick = 0.1, 1e-3
    system = _with_probe()
    log = StepLog()
    alg = Adaptive(coupling="gauss-seidel", receiver="mass1", tolerance=1e-3, abs_tolerance=50.0, max_step_s=0.04)
    ev_time = 0.1 + 0.0371  # tick 38 after t0 (ceil of 37.1)
    res = Master(system, algorithm=alg, macro_step=tick, start_time=t0, observers=[log], output_interval=0.025,
                 events=[Event(ev_time, "probe", "u", 1.0)]).run(t0 + 0.3)
    assert res.ok, res.message
    ks = [round((t - t0) / tick) for t in log.times]
    assert all(t == t0 + k * tick for t, k in zip(log.times, ks))
    assert ks[-1] == 300 and log.times[-1] == t0 + 300 * tick and res.end_time_s == log.times[-1]
    assert 38 in ks  # the event's tick is a communication point
    for g in range(0, 301, 25):
        assert g in ks, g
    assert np.diff(ks).max() >= 16  # long steps (powers of two of the tick) between the fixed points
    assert res.steps == len(ks) - 1 and log.info.variable_step and log.info.output_interval_s == 0.025


def test_event_effect_starts_at_its_tick():
    """The probe integrates its input (y' = u): zero until the event's tick, then y = t - t_ev
    exactly (integrated over whole steps from the event's tick on)."""
    tick = 1e-3
    system = _with_probe()
    rec = MemoryRecorder(columns=["time", "probe.y"])
    alg = Adaptive(coupling="gauss-seidel", receiver="mass1", abs_tolerance=5.0, max_step_s=0.05)
    Master(system, algorithm=alg, macro_step=tick, observers=[rec], events=[Event(0.0123, "probe", "u", 1.0)]).run(0.2)
    f = rec.frame()
    t_ev = 13 * tick
    before, after = f[f["time"] <= t_ev + 1e-12], f[f["time"] > t_ev + 1e-12]
    assert (before["probe.y"] == 0.0).all()
    assert np.allclose(after["probe.y"], after["time"] - t_ev, atol=1e-12)


def test_controller_bounds_and_initial_step():
    """Accepted steps never grow by more than max_change from one to the next, never exceed
    max_step_s nor fall below min_step_s; the first step tried is initial_step_s (taken
    when the tolerance is loose)."""
    alg = Adaptive(coupling="gauss-seidel", receiver="mass1", abs_tolerance=0.05, min_step_s=2e-3, max_step_s=0.032,
                   initial_step_s=8e-3, max_change=2.0)
    _, res, t = _two_mass(alg)
    h = np.diff(t)
    assert h.max() <= 0.032 + 1e-12 and h.min() >= 2e-3 - 1e-12
    assert (h[1:] / h[:-1]).max() <= 2.0 + 1e-9
    assert res.algorithm["smallest_step_s"] >= 2e-3 - 1e-12
    loose = Adaptive(coupling="gauss-seidel", receiver="mass1", abs_tolerance=1e3, min_step_s=2e-3, max_step_s=0.032,
                     initial_step_s=8e-3, max_change=1.5)
    _, res, t = _two_mass(loose)
    h = np.diff(t)
    # steps are min_step times powers of two: the proposal grows 8 -> 12 -> 18 ms, the steps 8, 8, 16 ms
    assert h[0] == pytest.approx(8e-3) and h[1] == pytest.approx(8e-3) and h[2] == pytest.approx(16e-3)
    assert res.algorithm["largest_step_s"] == pytest.approx(0.032)


def test_rollback_off_needs_no_rollback_and_never_rejects():
    """rollback: false runs with a unit that cannot roll back (gauss-seidel coupling), rejects
    nothing and still follows the exact solution; rollback: true refuses that unit by name."""
    system, _, _ = build_system(PARAMS, mass2_can_rollback=False)
    with pytest.raises(CapabilityError, match="mass2"):
        Master(system, algorithm=Adaptive(coupling="gauss-seidel", receiver="mass1"), macro_step=1e-3)
    rec = MemoryRecorder()
    alg = Adaptive(coupling="gauss-seidel", receiver="mass1", rollback=False, abs_tolerance=0.01, max_step_s=0.02)
    res = Master(system, algorithm=alg, macro_step=1e-3, observers=[rec]).run(2.0)
    assert res.ok and res.algorithm["rejected"] == 0
    assert rms_error(rec.frame()) < 5e-3


def test_linear_implicit_options_follow_the_exact_solution():
    """Against the exact two-mass solution, at one tolerance: the extrapolated law rate with
    either Jacobian and a larger probe stays within 2 % of the 0.1 m amplitude; refreshing
    the Jacobian rarely probes less. The predicted rate (a rolled-back provider step every
    step) meets the providers' output at the step's end by construction, so the misfit sees
    less of the error: fewer steps and a larger error than extrapolated (docs/scenarios.md)."""
    runs = {}
    for rate, jac, pert, every in (("extrapolated", "ports", 1e-6, 5), ("extrapolated", "full", 1e-4, 50),
                                   ("predicted", "ports", 1e-6, 5)):
        alg = Adaptive(receiver="mass1", law_rate=rate, jacobian=jac, perturbation=pert, refresh_every=every,
                       abs_tolerance=0.05, max_step_s=0.032)
        e, res, _ = _two_mass(alg)
        runs[(rate, jac)] = (e, res.steps, res.algorithm["probes_total"])
    (e1, n1, p1), (e2, _, p2), (e3, n3, _) = runs.values()
    assert max(e1, e2) < 0.02, runs
    assert p2 < p1
    assert n3 < n1 and e3 > e1 and e3 < 0.1, runs


def test_options_are_validated_with_the_field_named():
    bad = [({"coupling": "jacobi"}, "coupling"), ({"error": "doubling"}, "error"), ({"tolerance": 0}, "tolerance"),
           ({"max_step_s": -1.0}, "max_step_s"), ({"min_step_s": 1.0, "max_step_s": 0.5}, "min_step_s"),
           ({"safety": 1.5}, "safety"), ({"min_change": 1.2}, "min_change"), ({"i_gain": 0.0}, "i_gain"),
           ({"law_rate": "held"}, "law_rate"), ({"refresh_every": 0}, "refresh_every"),
           ({"initial_step_s": 1e-4, "min_step_s": 1e-3}, "initial_step_s")]
    for kw, f in bad:
        with pytest.raises(BadInput) as e:
            Adaptive(**kw)
        assert e.value.fields["field"] == f"algorithm.{f}", (kw, e.value.fields)
    system, _, _ = build_system(PARAMS)
    with pytest.raises(BadInput, match="whole multiple of the base tick"):
        Master(system, algorithm=Adaptive(receiver="mass1", max_step_s=2.5e-3), macro_step=1e-3)
    with pytest.raises(BadInput, match="output_interval"):
        Master(system, algorithm=Adaptive(receiver="mass1"), macro_step=1e-3, output_interval=2.5e-3)
    res = Master(system, algorithm=Adaptive(receiver="mass1", error="energy"), macro_step=1e-3).run(0.01)
    assert res.status == "failed" and isinstance(res.error, BadInput) and "needs power ports" in res.message


def test_scenario_spec_problems_are_located(tmp_path):
    """The YAML spec: min/max steps off the tick and a ride grid off the tick are reported at
    their fields; a good spec builds the algorithm with its options."""
    from cosim.errors import ScenarioError
    from cosim.scenario import load_scenario

    text = """
master:
  algorithm: {type: adaptive, max_step_s: 3.5e-3, min_step_s: 2.0e-3, tolerance: 0.01}
  macro_step_s: 1.0e-3
  end_time_s: 1.0
road: {type: flat}
outputs: {ride_sample_s: 1.5e-3}
"""
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as e:
        load_scenario(p)
    msg = str(e.value)
    assert "master.algorithm.max_step_s" in msg and "outputs.ride_sample_s" in msg
    p.write_text(text.replace("3.5e-3", "5.0e-3").replace("1.5e-3", "5.0e-3"))
    sc = load_scenario(p)
    alg = sc.master.algorithm.build(["hydraulics", "chassis"])
    assert isinstance(alg, Adaptive) and alg.tolerance == 0.01 and alg.max_step_s == 5e-3
    assert sc.master.substep_reference_s == 5e-3
    assert not math.isnan(sc.outputs.ride_sample_s)
