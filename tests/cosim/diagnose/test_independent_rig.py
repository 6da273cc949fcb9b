"""The independent rig model (the hidden-effect tests' truth) against references of its own.

- Its gas-pressure ODE (LSODA) against the closed-form polytropic law p0 (V0/V)^n, and the
  heat-transfer limits: isothermal p V = const for tau -> 0, adiabatic p V^gamma = const
  for tau -> infinity.
- Against the diagnosis' rig model (cosim/diagnose/rig.py, written separately: fixed
  step, other states, the FMU's component laws), both driven by the exact shaker motion
  with the same parameters, every effect: two independent codes of the same physics
  agree to a fraction of the sensor noise. (The diagnosis' model at 4 sub-steps per
  sample, so its own step error does not hide a disagreement.)
"""
from __future__ import annotations

import numpy as np
import pytest
from independent_rig import EFFECTS, NOMINAL, draw_truth, shaker, simulate

from cosim.diagnose.rig import RigParameters, simulate_runs

A1 = np.pi / 4 * 0.060**2
V0 = 2.64e-4


def test_polytropic_pressure_ode_is_the_closed_form():
    truth = draw_truth(5, "none")
    t = np.arange(4001) * 1e-3
    x, _, _, p1, _, _ = simulate(truth, t, 2.0, 0.03)
    expected = truth["gas_precharge_pressure_pa"] * (V0 / (V0 - A1 * x)) ** truth["polytropic_index"]
    np.testing.assert_allclose(p1, expected, rtol=1e-6)


@pytest.mark.parametrize("tau,index", [(1e-4, 1.0), (1e5, 1.4)])
def test_heat_transfer_limits(tau, index):
    truth = draw_truth(5, "gas_heat_transfer")
    truth["gas_thermal_time_constant_s"] = tau
    t = np.arange(3001) * 1e-3
    x, _, _, p1, _, _ = simulate(truth, t, 1.0, 0.04)
    expected = truth["gas_precharge_pressure_pa"] * (V0 / (V0 - A1 * x)) ** index
    np.testing.assert_allclose(p1, expected, rtol=2e-3)


class _Run:
    def __init__(self, x, v, a):
        self.x, self.v, self.a = x, v, a


@pytest.mark.parametrize("effect", EFFECTS)
def test_agrees_with_the_diagnosis_rig_model(effect):
    truth = draw_truth(11, effect)
    params = RigParameters(**{k: v for k, v in truth.items() if k != "effect"})
    ext = () if effect == "none" else (effect,)
    t = np.arange(4001) * 1e-3
    noise = NOMINAL["sensor_noise_std"]
    mu = 1.0
    runs, outs = [], []
    for f, amp in ((0.5, 0.045), (4.0, 0.006)):
        x, v, force, p1, p2, mu = simulate(truth, t, f, amp, mu0=mu)
        runs.append(_Run(*shaker(t, f, amp)))
        outs.append((force, p1, p2))
    mine = simulate_runs(runs, 1e-3, params, ext, substeps=4)
    for (force, p1, p2), o in zip(outs, mine):
        for ours, theirs, sigma in ((o[0], force, noise["force_n"]), (o[1], p1, noise["pressure_pa"]),
                                    (o[2], p2, noise["pressure_pa"])):
            rms = np.sqrt(np.mean((ours - theirs) ** 2))
            assert rms < 0.3 * sigma, (effect, rms, sigma)
    # and the effect is there: the models differ from the paper's by much more than that
    if effect != "none":
        base = simulate_runs(runs, 1e-3, params, (), substeps=4)
        worst = max(np.sqrt(np.mean((b[c] - o[c]) ** 2)) / (noise["force_n"] if c == 0 else noise["pressure_pa"])
                    for b, o in zip(base, mine) for c in range(3))
        assert worst > 0.5, (effect, worst)
