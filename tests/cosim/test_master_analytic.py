"""Master + scripted units against the exact solution of two masses joined by a spring.

The monolithic system is linear, so its exact solution is expm(A t) x0; each unit
integrates exactly for held inputs, so every error measured here is the coupling's.
Orders are measured between h = 2 ms and 1 ms over 4 s (about 8 periods of the fast mode)
and asserted within a band around the theory: zero-order-hold coupling is first order,
linear extrapolation (the step mean of the line through the last two samples, i.e.
Adams-Bashforth 2) second order, and quadratic is capped at second order too because a
unit holding one input value per step has an O(h^3) local error whatever the value.
"""
from __future__ import annotations

import pytest

from cosim.algorithms import EnergyCorrection, GaussSeidel, Iterative
from cosim_analytic import energy_drift, order, rms_error, run_two_mass

H = (2e-3, 1e-3)

BANDS = {
    ("jacobi", "constant"): (0.85, 1.35),
    ("jacobi", "linear"): (1.8, 2.2),
    ("jacobi", "quadratic"): (1.8, 2.3),
    ("gauss-seidel", "constant"): (0.85, 1.2),
    ("gauss-seidel", "linear"): (1.8, 2.2),
    ("gauss-seidel", "quadratic"): (1.8, 2.3),
    ("iterative", "constant"): (0.75, 1.2),
    ("iterative", "linear"): (1.8, 2.2),
    ("iterative", "quadratic"): (1.8, 2.3),
}


@pytest.mark.parametrize("algorithm,extrapolation", sorted(BANDS))
def test_convergence_order_force_velocity(algorithm, extrapolation):
    """Measured order of the position error vs the exact solution, as h halves."""
    errs = [rms_error(run_two_mass(algorithm=algorithm, extrapolation=extrapolation, h=h)[0]) for h in H]
    lo, hi = BANDS[(algorithm, extrapolation)]
    p = order(*errs)
    assert lo <= p <= hi, f"{algorithm}/{extrapolation}: order {p:.2f}, errors {errs}"


@pytest.mark.parametrize("algorithm", ["jacobi", "iterative"])
def test_convergence_force_displacement_coupling(algorithm):
    """Force/displacement split (mass2's force output feeds through its position input):
    constant first order, linear second order against the exact solution, once the
    feedthrough unit's outputs are re-read with the inputs at t_n+1."""
    kw = dict(algorithm=algorithm, coupling="force-displacement", feedthrough=["mass2"])
    e0 = [rms_error(run_two_mass(h=h, **kw)[0]) for h in H]
    e1 = [rms_error(run_two_mass(h=h, extrapolation="linear", **kw)[0]) for h in H]
    assert 0.8 <= order(*e0) <= 1.35
    assert 1.8 <= order(*e1) <= 2.2


def test_higher_extrapolation_and_iteration_are_more_accurate():
    """At one step the error falls with extrapolation order and with gauss-seidel / iterative."""
    h = 2e-3
    e = {
        (a, x): rms_error(run_two_mass(algorithm=a, extrapolation=x, h=h)[0])
        for a in ("jacobi", "iterative")
        for x in ("constant", "linear", "quadratic")
    }
    assert e[("jacobi", "linear")] < e[("jacobi", "constant")] / 10
    assert e[("jacobi", "quadratic")] < e[("jacobi", "linear")]
    assert e[("iterative", "linear")] < e[("jacobi", "linear")]


def test_gauss_seidel_order_reversed_still_converges():
    """Either order of gauss-seidel reaches the exact solution at first order (constant)."""
    errs = [rms_error(run_two_mass(algorithm=GaussSeidel(order=["mass2", "mass1"]), h=h)[0]) for h in H]
    assert 0.85 <= order(*errs) <= 1.35


def test_iterative_converges_within_cap_and_tolerance():
    """Each macro step's fixed point is reached (the coupled step is a contraction at this h)."""
    alg = Iterative(rel_tol=1e-12, abs_tol=1e-14, max_iterations=30)
    _, result = run_two_mass(algorithm=alg, extrapolation="linear", h=2e-3, t_end=1.0)
    assert result.algorithm["not_converged_steps"] == 0
    assert result.algorithm["iterations_max"] < 30


def test_iterative_relaxation_reaches_the_same_fixed_point():
    """Relaxation changes the path, not the fixed point: same trajectory as w = 1 to 1e-9 m."""
    f1, _ = run_two_mass(algorithm=Iterative(rel_tol=1e-13, abs_tol=1e-15, max_iterations=60), extrapolation="linear", h=2e-3, t_end=1.0)
    f2, r2 = run_two_mass(algorithm=Iterative(rel_tol=1e-13, abs_tol=1e-15, max_iterations=60, relaxation=0.7), extrapolation="linear", h=2e-3, t_end=1.0)
    assert r2.algorithm["not_converged_steps"] == 0
    assert (f1["mass1.position"] - f2["mass1.position"]).abs().max() < 1e-9


@pytest.mark.parametrize("extrapolation", ["constant", "linear"])
def test_energy_correction_reduces_drift(extrapolation):
    """Undamped system: total energy is conserved exactly; the correction must cut the drift."""
    h = 5e-3
    plain, _ = run_two_mass(extrapolation=extrapolation, h=h, t_end=5.0)
    corrected, _ = run_two_mass(extrapolation=extrapolation, h=h, t_end=5.0, correction=EnergyCorrection())
    d0, d1 = energy_drift(plain), energy_drift(corrected)
    assert d1 < d0 / 2, f"drift without {d0:.3e}, with {d1:.3e}"


def test_signal_correction_makes_held_forces_second_order():
    """mode="signal" feeds back the impulse and displacement the held inputs missed. Against
    the exact solution, jacobi/constant then converges at second order (plain: first) and is
    far more accurate, and the undamped system's energy (conserved exactly) drifts far less."""
    errs, drift = [], []
    for h in (5e-3, 2.5e-3):
        f, _ = run_two_mass(h=h, t_end=5.0, correction=EnergyCorrection(mode="signal"))
        errs.append(rms_error(f))
        drift.append(energy_drift(f))
    plain = [run_two_mass(h=h, t_end=5.0)[0] for h in (5e-3, 2.5e-3)]
    assert 1.8 <= order(*errs) <= 2.2, errs
    assert order(rms_error(plain[0]), rms_error(plain[1])) < 1.6
    assert errs[0] < 0.2 * rms_error(plain[0])
    assert drift[0] < 0.01 * energy_drift(plain[0])


def test_interface_residual_tracks_the_energy_error():
    """The interface's running energy error equals the total energy change (the only source
    of energy in an undamped split system is the coupling), to within the residual's
    trapezoid estimate (a few % at this step)."""
    from cosim_analytic import PARAMS
    from cosim.units.scripted import two_mass_energy

    f, _ = run_two_mass(h=2e-3, t_end=3.0, measure_energy=True)
    e = [two_mass_energy(PARAMS, *r) for r in zip(f["mass1.position"], f["mass1.velocity"], f["mass2.position"], f["mass2.velocity"])]
    total = f["energy[mass1.force].total_J"].iloc[-1]
    assert abs(total - (e[-1] - e[0])) < 0.05 * abs(e[-1] - e[0])


def test_substeps_keep_constant_result_and_linear_order():
    """Sub-steps with held inputs equal one exact step (the units are exact for a held
    input); with linear extrapolation, re-extrapolated per sub-step, the coupling stays
    second order against the exact solution."""
    h = 2e-3
    sub = {"mass1": 4, "mass2": 3}
    f0, _ = run_two_mass(h=h, t_end=1.0)
    f1, _ = run_two_mass(h=h, t_end=1.0, substeps=sub)
    assert (f0["mass1.position"] - f1["mass1.position"]).abs().max() < 1e-12
    errs = [rms_error(run_two_mass(h=hh, extrapolation="linear", substeps=sub)[0]) for hh in H]
    assert 1.8 <= order(*errs) <= 2.2


def test_energy_correction_with_opposing_force_convention():
    """The suspension's convention: the force input resists the velocity-side unit's
    motion (power in = -F v, port sign -1). Same physics as the two-mass system with the
    force negated on both sides; the correction with sign -1 must cut the drift, and the
    port finder pairs the ports from the units' N and m/s."""
    from cosim.algorithms import EnergyCorrection, find_power_ports
    from cosim.connections import connect
    from cosim.master import Master, System
    from cosim.observers import MemoryRecorder
    from cosim.units.scripted import LinearUnit, two_mass_split
    from cosim_analytic import PARAMS, energy_drift

    p = PARAMS

    def system():
        _, b = two_mass_split(p)
        m1, k1 = p.mass1_kg, p.wall_stiffness1_n_per_m
        a = LinearUnit(
            name="mass1", a=[[0, 1], [-k1 / m1, 0]], b=[[0], [-1 / m1]], c=[[1, 0], [0, 1]], d=[[0], [0]],
            x0=[p.x1_start_m, p.v1_start_m_per_s], inputs=[("force", "N")],
            outputs=[("position", "m"), ("velocity", "m/s")],
        )
        conns = connect("mass2.force", "mass1.force", gain=-1.0) + connect("mass1.velocity", "mass2.port_velocity")
        return System(units=[a, b], connections=conns)

    def drift(correction):
        rec = MemoryRecorder()
        r = Master(system(), macro_step=5e-3, correction=correction, observers=[rec]).run(5.0)
        assert r.ok
        return energy_drift(rec.frame())

    s = system()
    ports = find_power_ports(s.connections, s.variables, sign=-1.0)
    assert [(q.force, q.velocity, q.sign) for q in ports] == [("mass1.force", "mass1.velocity", -1.0)]
    d0, d1 = drift(None), drift(EnergyCorrection(sign=-1.0))
    assert d1 < d0 / 2, (d0, d1)


def test_best_algorithm_at_ten_times_the_step_beats_jacobi_constant():
    """The issue's accuracy target on the analytic system: gauss-seidel with quadratic
    extrapolation at h = 10 ms has a smaller error (vs the exact solution) than jacobi with
    constant extrapolation at h = 1 ms."""
    e_ref = rms_error(run_two_mass(h=1e-3)[0])
    e_best = rms_error(run_two_mass(algorithm="gauss-seidel", extrapolation="quadratic", h=1e-2)[0])
    assert e_best < e_ref / 5, (e_best, e_ref)
