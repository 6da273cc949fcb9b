"""Calibration machinery against independent routes.

- The chord leave-one-run-out refit (reusing the full fit's Jacobian) against a full
  least_squares refit on the same training runs: same held-out error within a few %.
- Calibration of a no-effect synthetic set recovers the generator's pre-charge and
  friction plateau from nominal starting values, with fewer model runs than the GA.
"""
from __future__ import annotations

import numpy as np
import pytest

from cosim.diagnose.calibrate import CalibrationProblem, fit, refit_without
from cosim.diagnose.dataset import load_dataset
from cosim.diagnose.rig import rig_parameters_from_experiment
from cosim.diagnose.synthetic import true_parameters, write_dataset


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    write_dataset(d, seed=13, effect="none", runs=((0.5, 0.03), (2.0, 0.015), (4.0, 0.006)), duration_s=4.0)
    ds = load_dataset(d)
    nom = rig_parameters_from_experiment(ds.experiment)
    return CalibrationProblem(runs=ds.runs, h=ds.h, base=nom, noise=(4.0, 1500.0)), nom


def test_calibration_recovers_generator_truth(problem):
    p, nom = problem
    fr = fit(p, starts=[nom], use=[0, 1, 2], max_nfev=25)
    truth = true_parameters(13, "none")
    for name, tol in (("gas_precharge_pressure_pa", 0.002), ("polytropic_index", 0.005), ("lugre_fs", 0.03), ("lugre_fc", 0.03)):
        assert abs(fr.values[name] / getattr(truth, name) - 1) < tol, (name, fr.values[name], getattr(truth, name))
    assert fr.n_sims < 400
    # at the sensor-noise level: normalised residual RMS ~ 1
    r = np.concatenate(p.residuals_per_run(fr.u, full=True))
    assert np.sqrt(np.mean(r * r)) < 1.05


def test_chord_refit_matches_full_refit(problem):
    p, nom = problem
    full = fit(p, starts=[nom], use=[0, 1, 2], max_nfev=25)
    for held in (0, 2):
        u_chord, _ = refit_without(p, full, held, iterations=2)
        ref = fit(p, starts=[full.u], use=[i for i in range(3) if i != held], max_nfev=25)
        e_chord = np.sqrt(np.mean(p.residuals_per_run(u_chord, full=True)[held] ** 2))
        e_full = np.sqrt(np.mean(p.residuals_per_run(ref.u, full=True)[held] ** 2))
        assert e_chord == pytest.approx(e_full, rel=0.05)
