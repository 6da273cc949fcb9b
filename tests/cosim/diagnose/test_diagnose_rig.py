"""The rig model against analytic limits, each checked against a formula written here.

Independent references: the polytropic/isothermal/adiabatic gas laws, the paper's pipe
loss formula (section 3.2.3) coded in numpy, the LuGre steady-sliding curve, the exact
solution of the seal-leak ODE at rest, the inertance term rho l / Ac dQ/dt.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.diagnose.rig import RigParameters, simulate_run
from cosim.diagnose.synthetic import excitation

H = 1e-3


def _sine(f, amp, dur, ramp=1):
    t = np.arange(int(round(dur / H)) + 1) * H
    x, v, a = excitation(t, f, amp, ramp)
    return t, x, v, a


def _paper_pipe_dp(q, p: RigParameters):
    """Paper 3.2.3 (sign: dp of the flow direction), laminar 80/Re, Blasius above 2000."""
    ac = math.pi / 4 * p.pipe_diameter_m**2
    vc = np.abs(q) / ac
    re = p.oil_density_kg_m3 * vc * p.pipe_diameter_m / p.oil_viscosity_pa_s
    lam = np.where(re < 2000, 80 / np.maximum(re, 1e-12), 0.3164 * np.maximum(re, 1e-12) ** -0.25)
    xi = np.where(q >= 0, p.pipe_xi_outflow, p.pipe_xi_inflow)
    return np.sign(q) * (xi + lam * p.pipe_length_m / p.pipe_diameter_m) * p.oil_density_kg_m3 * vc**2 / 2, re


def test_quasi_static_force_is_gas_law_plus_friction_plateau():
    """Slow sine: F = (p1 - patm) A1 - (p2 - patm) A2 + Stribeck plateau (steady LuGre)."""
    p = RigParameters()
    t, x, v, a = _sine(0.1, 0.03, 20.0)
    f, p1, p2, _ = simulate_run(x, v, a, H, p)
    gas = p.gas_precharge_pressure_pa * (p.gas_precharge_volume_m3 / (p.gas_precharge_volume_m3 - p.bore_area_m2 * x)) ** p.polytropic_index
    np.testing.assert_allclose(p1, gas, rtol=1e-12)
    dp, _ = _paper_pipe_dp(-p.annulus_area_m2 * v, p)
    g = p.lugre_fc + (p.lugre_fs - p.lugre_fc) * np.exp(-((v / p.lugre_vs) ** 2))
    plateau = np.sign(v) * g + p.lugre_sigma2 * v
    expected = (gas - p.ambient_pressure_pa) * p.bore_area_m2 - (p.tank_pressure_pa + dp - p.ambient_pressure_pa) * p.annulus_area_m2 + plateau
    # steady sliding: after the ramp, away from the reversals (bristles settle within ~mm)
    sliding = (t > 10.0) & (np.abs(v) > 0.01)
    assert sliding.sum() > 4000
    err = np.abs(f - expected)[sliding]
    assert err.max() < 1.0, err.max()
    # the plateau is the physics here: friction is hundreds of newtons
    assert np.abs(plateau[sliding]).min() > 100.0


@pytest.mark.parametrize("speed", [0.02, 0.08, 0.2, 0.5, 0.8])
def test_oil_pressure_is_the_paper_pipe_law(speed):
    """Constant-speed strokes: p_oil = p_tank + dp(q = -A2 v) of the paper's formula."""
    p = RigParameters()
    n = 400
    for sgn in (1.0, -1.0):
        v = np.full(n, sgn * speed)
        x = sgn * speed * H * np.arange(n)
        _, _, p2, _ = simulate_run(x, v, np.zeros(n), H, p)
        q = -p.annulus_area_m2 * sgn * speed
        dp, re = _paper_pipe_dp(np.array([q]), p)
        if abs(re[0] - 2000) < 0.06 * 2000:
            continue  # inside the stated blend band the law is deliberately smoothed
        # cavitation: the chamber cannot fall below the clamp (stated model choice)
        expected = max(p.tank_pressure_pa + dp[0], p.cavitation_pressure_pa)
        assert p2[-1] == pytest.approx(expected, rel=1e-9)
        # compression (v > 0) draws oil in: the chamber is below tank pressure
        assert (p2[-1] < p.tank_pressure_pa) == (sgn > 0)


def test_incompressible_limit_matches_compressible_node_without_gas():
    """The baseline's incompressible oil equals the implicit compressible node (K = 1.5e9, no gas)."""
    p = RigParameters()
    t, x, v, a = _sine(4.0, 0.006, 3.0)
    _, _, p2a, _ = simulate_run(x, v, a, H, p)
    _, _, p2b, _ = simulate_run(x, v, a, H, p.model_copy(update={"oil_gas_fraction": 0.0}), ("oil_compressibility",))
    assert np.max(np.abs(p2a - p2b)) < 20.0  # Pa, against swings of ~20 kPa
    assert np.ptp(p2a) > 1e4


def test_entrained_gas_delays_oil_pressure():
    """With entrained gas the oil chamber is a capacitance: p_oil lags the velocity."""
    p = RigParameters()
    t, x, v, a = _sine(4.0, 0.006, 3.0)
    _, _, p2a, _ = simulate_run(x, v, a, H, p)
    _, _, p2b, _ = simulate_run(x, v, a, H, p.model_copy(update={"oil_gas_fraction": 0.1}), ("oil_compressibility",))
    k = np.arange(1500, 2900)
    lag = np.argmax([np.dot(p2a[k - 60 + s], p2b[k]) for s in range(120)]) - 60
    assert lag > 0  # samples of delay
    assert np.max(np.abs(p2a - p2b)) > 1500


@pytest.mark.parametrize("tau,index", [(1e-5, 1.0), (1e6, 1.4)])
def test_heat_transfer_limits_are_isothermal_and_adiabatic(tau, index):
    """Fast wall exchange: isothermal p V = const; none: adiabatic p V^gamma = const."""
    p = RigParameters(gas_thermal_time_constant_s=tau)
    t, x, v, a = _sine(1.0, 0.04, 3.0)
    _, p1, _, _ = simulate_run(x, v, a, H, p, ("gas_heat_transfer",))
    ref = p.gas_precharge_pressure_pa * (p.gas_precharge_volume_m3 / (p.gas_precharge_volume_m3 - p.bore_area_m2 * x)) ** index
    np.testing.assert_allclose(p1, ref, rtol=2e-3)


def test_heat_transfer_loop_encloses_work():
    """Intermediate exchange makes the p-V loop hysteretic: net work done on the gas > 0."""
    p = RigParameters(gas_thermal_time_constant_s=0.3)
    t, x, v, a = _sine(0.5, 0.03, 8.0)
    _, p1, _, _ = simulate_run(x, v, a, H, p, ("gas_heat_transfer",))
    vol = p.gas_precharge_volume_m3 - p.bore_area_m2 * x
    last = t >= 6.0  # one full period at steady state
    work_on_gas = -np.sum(p1[last][1:] * np.diff(vol[last]))
    assert work_on_gas > 1.0  # joules per cycle; the polytropic law gives zero


def test_seal_leak_at_rest_follows_exact_decay():
    """At rest, d(m)/dt = -lambda (mu p0 - pt)/(p0 - pt): exponential towards pt/p0."""
    lam = 0.01
    p = RigParameters(seal_leak_rate_per_s=lam)
    n = 20001
    z = np.zeros(n)
    _, p1, _, m_end = simulate_run(z, z, z, H, p, ("seal_leakage",))
    p0, pt = p.gas_precharge_pressure_pa, p.tank_pressure_pa
    t = np.arange(n) * H
    mu = pt / p0 + (1 - pt / p0) * np.exp(-lam * p0 / (p0 - pt) * t)
    np.testing.assert_allclose(p1, p0 * mu, rtol=2e-4)


def test_fluid_inertia_adds_the_inertance_term():
    """p_oil(with inertia) - p_oil(without) = -rho l / Ac * A2 * a."""
    p = RigParameters(fluid_inertia_length_m=0.5)
    t, x, v, a = _sine(4.0, 0.006, 2.0)
    _, _, p2a, _ = simulate_run(x, v, a, H, p)
    _, _, p2b, _ = simulate_run(x, v, a, H, p, ("fluid_inertia",))
    ac = math.pi / 4 * p.pipe_diameter_m**2
    np.testing.assert_allclose(p2b - p2a, -p.oil_density_kg_m3 * 0.5 / ac * p.annulus_area_m2 * a, atol=1e-6)


def test_pressure_dependent_friction_scales_the_plateau():
    """Steady sliding: the friction plateau is scaled by 1 + beta (p1 - p0)/p0."""
    beta = 0.8
    p = RigParameters(friction_pressure_gain=beta)
    t, x, v, a = _sine(0.1, 0.03, 20.0)
    f0, p1, p2, _ = simulate_run(x, v, a, H, p)
    f1, _, _, _ = simulate_run(x, v, a, H, p, ("pressure_dependent_friction",))
    g = p.lugre_fc + (p.lugre_fs - p.lugre_fc) * np.exp(-((v / p.lugre_vs) ** 2))
    scale = 1 + beta * (p1 - p.gas_precharge_pressure_pa) / p.gas_precharge_pressure_pa
    sliding = (t > 10.0) & (np.abs(v) > 0.006)
    extra = (np.sign(v) * g * (scale - 1))[sliding]
    assert np.abs(extra).max() > 100.0
    # the bristles follow a changing plateau with a lag of ~1/(sigma0 |v| / g): a few N
    np.testing.assert_allclose((f1 - f0)[sliding], extra, atol=3.0)


def test_mount_compliance_static_deflection():
    """Compliant mount: the gas sees x - y, with the mount deflection y recovered from the
    load-cell force alone: F - F_ref = k y + c_d dy/dt (body inertia negligible at 0.1 Hz)."""
    c = 2e-6
    p = RigParameters(mount_compliance_m_n=c)
    t, x, v, a = _sine(0.1, 0.03, 15.0)
    f, p1, _, _ = simulate_run(x, v, a, H, p, ("mount_compliance",))
    f_ref = (p.gas_precharge_pressure_pa - p.ambient_pressure_pa) * p.bore_area_m2
    k, cd = 1.0 / c, p.mount_damping_n_s_m
    y = np.zeros_like(x)
    decay = math.exp(-k * H / cd)
    for i in range(1, len(x)):  # exact for a force held over the step
        y[i] = (f[i] - f_ref) / k + (y[i - 1] - (f[i] - f_ref) / k) * decay
    gas = p.gas_precharge_pressure_pa * (p.gas_precharge_volume_m3 / (p.gas_precharge_volume_m3 - p.bore_area_m2 * (x - y))) ** p.polytropic_index
    late = (t > 10.0) & (np.abs(v) > 0.01)
    np.testing.assert_allclose(p1[late], gas[late], rtol=1e-4)
    _, p1_rigid, _, _ = simulate_run(x, v, a, H, p)
    assert np.max(np.abs(p1_rigid - p1)[late]) > 1e4  # the compliance is visible


def test_finer_step_agrees():
    """The 1 kHz baseline against the same model at 10 kHz (a second, finer integration)."""
    p = RigParameters()
    t, x, v, a = _sine(2.0, 0.015, 3.0)
    f, _, _, _ = simulate_run(x, v, a, H, p)
    tf = np.arange(int(3.0 / 1e-4) + 1) * 1e-4
    xf, vf, af = excitation(tf, 2.0, 0.015, 1)
    ff, _, _, _ = simulate_run(xf, vf, af, 1e-4, p)
    err = np.abs(f - ff[::10])
    assert np.sqrt(np.mean(err**2)) < 2.0  # N, against 4 N of load-cell noise


@pytest.mark.parametrize("rho", [0.0, 0.8, 0.98])
def test_effective_sample_size_of_ar1_noise(rho):
    """AR(1) noise with lag-1 correlation rho: N_eff = N (1 - rho)/(1 + rho) (theory)."""
    from cosim.diagnose.calibrate import effective_sample_size

    rng = np.random.default_rng(3)
    n = 200_000
    e = rng.normal(size=n)
    r = np.empty(n)
    r[0] = e[0]
    for i in range(1, n):
        r[i] = rho * r[i - 1] + e[i]
    expect = n * (1 - rho) / (1 + rho)
    assert effective_sample_size(r) == pytest.approx(expect, rel=0.1)
