"""The step-size study with stand-in units (test_run_fakes.py).

Checks against: the closed form of the normalised RMS error of two phase-shifted sines
(2 |sin(d/2)|); the convergence order coupling theory gives as the macro step halves
on a smooth problem whose units integrate on the same internal grid in every run. The
compared signal is the hull acceleration averaged over each interval of the study's
grid (from the velocity change): holding the forces over a step is a first-order error
(ratio ~2 per doubling for constant extrapolation); linear extrapolation removes
jacobi's own first-order coupling term, so it is smaller at equal step and converges
faster (ratio 2-3.5 here, the gauss-seidel part staying first order); explicit coupling of a stiff spring (h omega >> 2)
diverging while small steps stay stable; a unit without rollback refusing 'iterative'.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from cosim.errors import BadInput
from cosim.scenario import scenario_from_dict
from cosim.step_study import largest_step_within, normalised_rms_error, run_study, write_study
from test_run_fakes import fake_units


def flat(end: float = 1.0):
    # the chassis' physics step must divide every macro step of the study
    return scenario_from_dict({"master": {"end_time_s": end}, "road": {"type": "flat"},
                               "units": {"chassis": {"parameters": {"physics_step_s": 2.5e-5}}},
                               "outputs": {"variables": ["chassis.hull.*"]},
                               "events": [{"time_s": 0.0, "mode": "road"}]})


def test_normalised_rms_error_of_shifted_sines() -> None:
    t = np.linspace(0, 10, 20001)
    d = 0.1
    grid = np.linspace(0, 10, 5001)
    e = normalised_rms_error(t, np.sin(2 * np.pi * t + d), t, np.sin(2 * np.pi * t), grid)
    assert e == pytest.approx(2 * abs(math.sin(d / 2)), rel=1e-3)
    assert normalised_rms_error(t, np.sin(t), t, np.sin(t), grid) == 0.0


def test_convergence_order_of_constant_and_linear_extrapolation() -> None:
    sc = flat(1.0)
    res = run_study(sc, macro_steps=[1e-3, 2e-3, 4e-3], algorithms=["jacobi", "gauss-seidel"],
                    extrapolations=["constant", "linear"], reference=("iterative", "quadratic", 2.5e-4),
                    units_factory=lambda s: fake_units(s, c=3000.0, z0_m=0.01, pitch0_rad=0.004, dt_max_s=2.5e-5))
    err = {(r["algorithm"], r["extrapolation"], r["macro_step_s"]): r["error"] for r in res.rows}
    assert all(r["status"] == "ok" for r in res.rows)
    for alg in ("jacobi", "gauss-seidel"):
        for h in (1e-3, 2e-3):
            r0 = err[(alg, "constant", 2 * h)] / err[(alg, "constant", h)]
            assert 1.6 < r0 < 2.6, (alg, h, r0)
            r1 = err[(alg, "linear", 2 * h)] / err[(alg, "linear", h)]
            assert 1.6 < r1 < 3.5, (alg, h, r1)
    for h in (1e-3, 2e-3, 4e-3):
        # linear extrapolation removes jacobi's own first-order coupling term
        assert err[("jacobi", "linear", h)] < 0.7 * err[("jacobi", "constant", h)]
    assert all(r["ef_deviation"] == pytest.approx(r["ef"] - res.reference.EF) for r in res.rows)


def test_divergence_is_a_row_not_a_crash(tmp_path) -> None:
    """k = 1e8 N/m, c = 5e4 N s/m on 1250 kg (omega = 693 rad/s): jacobi at 10 ms (h omega = 6.9) must diverge, 0.1 ms not."""
    sc = flat(0.3)
    res = run_study(sc, macro_steps=[1e-4, 1e-2], algorithms=["jacobi"], reference=("gauss-seidel", "constant", 1e-4),
                    units_factory=lambda s: fake_units(s, k=1e8, z0_m=1e-4, c=5e4))
    status = {r["macro_step_s"]: r for r in res.rows}
    assert status[1e-4]["status"] == "ok" and math.isfinite(status[1e-4]["error"])
    assert status[1e-2]["status"] == "diverged" and math.isnan(status[1e-2]["error"])
    assert "diverged" in status[1e-2]["message"]
    files = write_study(res, tmp_path)
    assert "diverged" in files["markdown"].read_text()
    assert largest_step_within(res.rows, 1.0) == {("jacobi", "constant"): 1e-4}


def test_iterative_without_rollback_is_refused() -> None:
    sc = flat(0.2)
    res = run_study(sc, macro_steps=[1e-3], algorithms=["jacobi", "iterative"], reference=("jacobi", "constant", 1e-3),
                    units_factory=lambda s: fake_units(s, z0_m=0.01, can_rollback=False))
    by = {r["algorithm"]: r for r in res.rows}
    # (jacobi's error here is against itself, the reference: the error itself is checked by
    # test_normalised_rms_error_of_shifted_sines and test_convergence_order_*)
    assert by["jacobi"]["status"] == "ok"
    assert by["iterative"]["status"] == "refused" and "cannot save and restore" in by["iterative"]["message"]
    with pytest.raises(BadInput, match="--reference"):
        run_study(sc, macro_steps=[1e-3], algorithms=["jacobi"],
                  units_factory=lambda s: fake_units(s, z0_m=0.01, can_rollback=False))
