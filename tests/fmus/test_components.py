"""Component laws against closed-form references written out independently here."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fmus.physics import components as C

RHO, MU, D, LEN, XI_OUT, XI_IN = 870.0, 8.7e-3, 7.5e-3, 0.5, 1.0, 0.5
AC = math.pi / 4 * D**2


def _paper_dp(q: float) -> float:
    """The paper's pipe law with a hard switch at Re = 2000 (reference, no blend)."""
    vc = abs(q) / AC
    re = RHO * vc * D / MU
    lam = 80.0 / re if re < 2000 else 0.3164 * re**-0.25
    xi = XI_OUT if q > 0 else XI_IN
    return math.copysign((xi + lam * LEN / D) * RHO * vc**2 / 2, q)


def test_gas_pressure_is_polytropic():
    """p V^n stays p0 V0^n (paper 3.2.2) and dp/dx matches a central difference."""
    p0, v0, a1, n = 801325.0, 2.64e-4, 2.827e-3, 1.3
    for x in (-0.05, 0.0, 0.02, 0.06):
        p, dp = C.gas_pressure(x, p0, v0, a1, n, 1e-9)
        assert p * (v0 - a1 * x) ** n == pytest.approx(p0 * v0**n, rel=1e-12)
        num = (C.gas_pressure(x + 1e-7, p0, v0, a1, n, 1e-9)[0]
               - C.gas_pressure(x - 1e-7, p0, v0, a1, n, 1e-9)[0]) / 2e-7
        assert dp == pytest.approx(num, rel=1e-6)


@pytest.mark.parametrize("q", [1e-7, 1e-5, -3e-5, 1.5e-4, -4e-4, 1e-3, -2e-3])
def test_pipe_drop_matches_paper_law_away_from_switch(q):
    """Away from the blend band the pressure drop is the paper's law exactly."""
    re = RHO * abs(q) / AC * D / MU
    assert not 1900 < re < 2100, "choose test flows outside the blend band"
    dp, _ = C.pipe_pressure_drop(q, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)
    assert dp == pytest.approx(_paper_dp(q), rel=1e-12)


def test_pipe_blend_is_continuous_and_monotone():
    """The paper's law jumps by ~18 % at Re = 2000; the blend must leave no jump and keep
    dp increasing with flow (else the implicit solve could have two roots)."""
    re = np.linspace(1500, 2500, 4001)
    q = re * MU / (RHO * D) * AC
    dp = np.array([C.pipe_pressure_drop(v, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)[0] for v in q])
    assert np.all(np.diff(dp) > 0)
    steps = np.diff(dp) / dp[:-1]
    assert steps.max() < 5 * np.median(steps)  # no jump, only a steeper rise in the band
    hard = np.array([_paper_dp(v) for v in q])
    jump = np.max(np.abs(np.diff(hard)) / hard[:-1])
    assert jump > 0.1  # the reference does jump: the test can tell the two apart


def test_pipe_derivative_matches_difference():
    for q in (2e-6, 8e-5, 3e-4, 1.2e-3, -6e-4):
        dp, d = C.pipe_pressure_drop(q, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)
        h = abs(q) * 1e-6
        num = (C.pipe_pressure_drop(q + h, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)[0]
               - C.pipe_pressure_drop(q - h, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)[0]) / (2 * h)
        assert d == pytest.approx(num, rel=1e-5)


def test_pipe_laminar_limit_is_linear():
    """At vanishing flow only the laminar term remains: dp = 40 mu l Vc / d^2."""
    q = 1e-9
    dp, d = C.pipe_pressure_drop(q, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)
    assert dp == pytest.approx(40 * MU * LEN * (q / AC) / D**2, rel=1e-4)


@pytest.mark.parametrize("dp", [1.0, 50.0, 3e3, 8e4, 6e5, 5e6, -2.0, -7e4, -3e6])
def test_pipe_flow_inverts_drop(dp):
    q, g = C.pipe_flow(dp, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)
    back, d = C.pipe_pressure_drop(q, RHO, MU, D, LEN, XI_OUT, XI_IN, 2000.0, 0.05)
    assert back == pytest.approx(dp, rel=1e-10)
    assert g == pytest.approx(1.0 / d, rel=1e-10)


def test_orifice_is_turbulent_law_at_large_drop():
    """q -> cd A sqrt(2 dp / rho) once dp >> the transition pressure."""
    area, cd = 1e-4, 0.7
    for dp in (1e6, -4e6):
        q, _ = C.orifice_flow(dp, area, cd, RHO, 1e3)
        ref = math.copysign(cd * area * math.sqrt(2 * abs(dp) / RHO), dp)
        assert q == pytest.approx(ref, rel=1e-6)
    assert C.orifice_flow(1e5, 0.0, cd, RHO, 1e3) == (0.0, 0.0)


def test_lugre_steady_state_is_stribeck_curve():
    """At constant velocity LuGre settles to g(v) sign(v) + sigma2 v (paper's static law)."""
    s0, s1, s2, fc, fs, vs = 5e6, 30.0, 0.8, 100.0, 400.0, 0.02
    for v in (1e-3, 0.02, 0.1, -0.05):
        z = C.lugre_z_update(0.0, v, 10.0, s0, fc, fs, vs)
        f = C.lugre_force(z, v, s0, s1, s2, fc, fs, vs)
        g = fc + (fs - fc) * math.exp(-(v / vs) ** 2)
        assert f == pytest.approx(math.copysign(g, v) + s2 * v, rel=1e-9)


def test_lugre_exact_update_matches_fine_rk4():
    """The exponential z update equals a fine RK4 integration of dz/dt for constant v."""
    s0, fc, fs, vs = 5e6, 100.0, 400.0, 0.02
    v, h, z0 = 0.003, 2e-4, -3e-5
    n = 20000
    dt = h / n
    z = z0
    g = fc + (fs - fc) * math.exp(-(v / vs) ** 2)

    def f(zz):
        return v - s0 * abs(v) * zz / g

    for _ in range(n):
        k1 = f(z)
        k2 = f(z + dt / 2 * k1)
        k3 = f(z + dt / 2 * k2)
        k4 = f(z + dt * k3)
        z += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert C.lugre_z_update(z0, v, h, s0, fc, fs, vs) == pytest.approx(z, rel=1e-9)


def test_lugre_update_is_stable_at_any_step():
    """Even a step 1e6 times the bristle time constant lands on the steady state, bounded."""
    z = C.lugre_z_update(1e-3, 0.5, 1.0, 5e6, 100.0, 400.0, 0.02)
    assert abs(z) <= 400.0 / 5e6 + 1e-15


def test_end_stops_push_never_pull():
    k, c = 2e7, 2e4
    assert C.end_stop_force(0.0, 1.0, 0.07, -0.07, k, c) == (0.0, 0)
    f, flag = C.end_stop_force(0.071, 0.0, 0.07, -0.07, k, c)
    assert flag == 1 and f == pytest.approx(k * 0.001)
    f, flag = C.end_stop_force(0.0701, -1.0, 0.07, -0.07, k, c)  # separating fast
    assert flag == 1 and f == 0.0
    f, flag = C.end_stop_force(-0.072, 0.0, 0.07, -0.07, k, c)
    assert flag == -1 and f == pytest.approx(-k * 0.002)


def test_liquid_node_cavitates_at_floor():
    p, d = C.liquid_pressure(0.5e-4, 1e-4, 1.5e9, 101325.0, 5e3)
    assert p == 5e3 and d == 0.0
    p, d = C.liquid_pressure(1e-4 * (1 + 1e5 / 1.5e9), 1e-4, 1.5e9, 101325.0, 5e3)
    assert p == pytest.approx(201325.0)


def test_accumulator_is_continuous_monotone_and_polytropic():
    dead, vg, ppre, n, k = 1e-5, 5e-4, 5e6, 1.3, 1.5e9
    s_full = dead * (1 + (ppre - 101325.0) / k)
    s = np.linspace(0.5 * dead, s_full + 0.9 * vg, 20001)
    p = np.array([C.accumulator_pressure(v, dead, vg, ppre, n, k, 101325.0, 5e3)[0] for v in s])
    assert np.all(np.diff(p) >= 0)
    left = C.accumulator_pressure(s_full * (1 - 1e-12), dead, vg, ppre, n, k, 101325.0, 5e3)[0]
    right = C.accumulator_pressure(s_full * (1 + 1e-12), dead, vg, ppre, n, k, 101325.0, 5e3)[0]
    assert left == pytest.approx(right, rel=1e-6)
    oil = 2e-4
    p, _ = C.accumulator_pressure(s_full + oil, dead, vg, ppre, n, k, 101325.0, 5e3)
    assert p * (vg - oil) ** n == pytest.approx(ppre * vg**n, rel=1e-12)
