"""95 % intervals of a calibrated rig model that say what the data support.

What an interval means: under the data set's sensor noise (output sensors and the
displacement/velocity sensors that drive the model) and the model's own numerical
error at the sample step, the interval holds the parameter's true value with ~95 %
probability *if the model's form is the rig's*. Checked on data sets from an
independent rig model (bench/study_diagnose_coverage.py). A parameter whose interval
spans more than a factor of 2 either way (log-scaled parameters) or +-50 % of its value
(the others), or that sits on its admissible bound, is flagged unidentifiable: the data
do not pin it, and its interval (clipped to the admissible range) says how little.

Three parts, computed at the optimum u (the fit's variables: log10 or value/scale) from
its Jacobian J (block-mean rows, see CalibrationProblem) and residuals r:

1. Block-robust ("cluster sandwich") covariance: (J'J)^-1 [sum_b g_b g_b'] (J'J)^-1,
   g_b = J_b' r_b over time blocks of BLOCK_S seconds (all three channels of a block
   together). Residuals correlated within a block, by noise or by what the model cannot
   explain, count as one piece of evidence, weighted where the parameter is sensitive,
   not as independent samples (a single N/N_eff inflation would not).
2. Parametric bootstrap of the estimator's bias and spread (N_BOOT replicates, one
   Gauss-Newton step each with the fit's J): "true" inputs = the measured displacement
   and velocity smoothed (Savitzky-Golay, PROXY_WINDOW_S, cubic); "truth" = the model at
   the fitted parameters on those inputs with FINE_SUBSTEPS sub-steps per sample; each
   replicate adds the stated sensor noise to the inputs and the outputs and runs the
   diagnosis' model as it runs on data (noisy inputs, one step per sample). The mean
   step is the estimator's bias (errors-in-variables through the bristle state,
   numerical error of the sample step); the fitted value is corrected by it.
3. The correction's own uncertainty is taken as HEDGE times its size.

Half-width = 1.96 sqrt(max(var_sandwich, var_bootstrap) + (HEDGE bias)^2) around the
corrected value (around the optimum for a parameter flagged unidentifiable: there the
linear steps mean nothing), mapped back to the parameter's units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.signal import savgol_filter

from cosim.diagnose.calibrate import FIT_SPECS, bounds_u, from_u
from cosim.diagnose.dataset import Run, estimate_acceleration
from cosim.diagnose.rig import simulate_runs

__all__ = ["MEANING", "BLOCK_S", "N_BOOT", "HEDGE", "PROXY_WINDOW_S", "FINE_SUBSTEPS", "Intervals", "analyse", "block_groups", "sandwich_variance"]

BLOCK_S = 0.25
N_BOOT = 8
HEDGE = 0.5
PROXY_WINDOW_S = 0.051
FINE_SUBSTEPS = 4
MEANING = ("95 % interval: holds the rig's true value with ~95 % probability if the named model's form is the "
           "rig's, accounting for the sensor noise (the output sensors and the displacement/velocity sensors that "
           "drive the model), residual autocorrelation and structure the model leaves (block-robust sandwich, "
           f"{BLOCK_S:g} s blocks), and the estimator's bias from input noise and the sample step (parametric "
           "bootstrap; 'value' is corrected by it, 'fitted' is the least-squares optimum the plots use). "
           "identifiable = false: the interval spans more than a factor 2 either way (log-scaled parameters) or "
           "+-50 % (others), or the estimate sits on its bound: the data do not pin the parameter. Coverage measured "
           "on an independent rig model: bench/study_diagnose_coverage.py.")
_Z95 = 1.959963984540054
_HUGE = 1e30


@dataclass
class Intervals:
    """Per-parameter results of analyse (dicts keyed by parameter name)."""

    values: dict = field(default_factory=dict)      # bias-corrected values
    fitted: dict = field(default_factory=dict)      # the least-squares optimum
    intervals: dict = field(default_factory=dict)   # [lo, hi] 95 %
    identifiable: dict = field(default_factory=dict)
    parts: dict = field(default_factory=dict)       # sd of each part and the bias, in fit variables
    model_runs: int = 0


def block_groups(problem, use, block_s=BLOCK_S):
    """Row indices (into the concatenated block-mean residuals of runs ``use``) of each
    time block of block_s seconds, the three channels of the block together."""
    groups = []
    pos = 0
    per = max(1, int(round(block_s / (problem.h * problem.block))))
    for i in use:
        m = len(problem.runs[i].x) // problem.block
        for a in range(0, m, per):
            b = min(a + per, m)
            groups.append(np.concatenate([pos + c * m + np.arange(a, b) for c in range(3)]))
        pos += 3 * m
    return groups


def _bread(j):
    """(J'J)^-1 on the identified subspace and the basis of the unidentified directions."""
    _, s, vt = np.linalg.svd(j, full_matrices=False)
    keep = s > (s[0] * 1e-9 if s.size and s[0] > 0 else np.inf)
    vk = vt[keep].T
    bread = (vk / s[keep] ** 2) @ vk.T
    return bread, vt[~keep].T


def _block_means(d, n, block):
    m = n // block
    return d.reshape(3, n)[:, :m * block].reshape(3, m, block).mean(axis=2).ravel() * math.sqrt(block)


def _normalised(outs, problem):
    return [np.concatenate([o[0] / problem.sig_f, o[1] / problem.sig_p, o[2] / problem.sig_p]) for o in outs]


def _run_like(r, x, v):
    return Run(name=r.name, order=r.order, excitation=r.excitation, t=r.t, x=x, v=v,
               a=estimate_acceleration(v, r.t[1] - r.t[0]), force=None, p_gas=None, p_oil=None)


def _bootstrap(problem, u, j, use, input_noise, n_boot, seed):
    """Mean and spread of one-step refits on replicates of the data (see module doc)."""
    h = problem.h
    win = max(5, int(round(PROXY_WINDOW_S / h)) | 1)
    th = problem.theta(u)
    proxies = []
    for r in problem.runs:
        if len(r.x) > win:
            proxies.append(_run_like(r, savgol_filter(r.x, win, 3), savgol_filter(r.v, win, 3)))
        else:
            proxies.append(_run_like(r, r.x.copy(), r.v.copy()))
    truth = _normalised(simulate_runs(proxies, h, th, problem.extensions, substeps=FINE_SUBSTEPS), problem)
    bread, _ = _bread(j)
    rng = np.random.default_rng(seed)
    sx, sv = input_noise
    steps = []
    for _ in range(n_boot):
        noisy = [_run_like(p, p.x + rng.normal(0.0, sx, len(p.x)), p.v + rng.normal(0.0, sv, len(p.v))) for p in proxies]
        sim = _normalised(simulate_runs(noisy, h, th, problem.extensions), problem)
        r = []
        for i in use:
            d = _block_means(sim[i] - truth[i], len(problem.runs[i].x), problem.block)
            r.append(d + rng.normal(0.0, 1.0, len(d)))  # block means of unit white noise
        steps.append(-bread @ (j.T @ np.concatenate(r)))
    steps = np.array(steps)
    return steps.mean(axis=0), steps.std(axis=0, ddof=1) if n_boot > 1 else np.zeros(len(u)), n_boot + FINE_SUBSTEPS


def sandwich_variance(j, r, groups) -> np.ndarray:
    """Block-robust variances of the least-squares estimate (fit variables).

    j: Jacobian (rows = residuals), r: residuals at the optimum, groups: row-index arrays
    of blocks taken as independent of each other. (J'J)^-1 [sum_b g_b g_b'] (J'J)^-1 with
    g_b = J_b' r_b and the usual G/(G-1) (N-1)/(N-k) small-sample factor; directions the
    Jacobian does not see get an unbounded (1e30) variance.
    """
    n, k = j.shape
    bread, null = _bread(j)
    meat = np.zeros((k, k))
    for g in groups:
        s = j[g].T @ r[g]
        meat += np.outer(s, s)
    ng = len(groups)
    small = ng / max(ng - 1, 1) * (n - 1) / max(n - k, 1)
    return np.diag(bread @ meat @ bread) * small + _HUGE * np.sum(null**2, axis=1)


def analyse(problem, u, j, *, use, input_noise, n_boot=N_BOOT, block_s=BLOCK_S, seed=0) -> Intervals:
    """Intervals of the calibrated parameters (see the module docstring).

    problem: the CalibrationProblem fitted; u: its optimum (fit variables); j: the
    Jacobian of the block-mean residuals of runs ``use`` at u; input_noise: (sigma_x m,
    sigma_v m/s) of the displacement and velocity sensors; seed: the bootstrap's.
    """
    rr = problem.residuals_per_run(u)
    r = np.concatenate([rr[i] for i in use])
    var_s = sandwich_variance(j, r, block_groups(problem, use, block_s))
    bias, sd_b, runs = _bootstrap(problem, u, j, use, input_noise, n_boot, seed)
    var = np.maximum(var_s, sd_b**2) + (HEDGE * bias) ** 2
    sd = np.sqrt(var)
    lo_b, hi_b = bounds_u(problem.names)
    out = Intervals(model_runs=runs)  # the residuals above are counted by the problem
    for i, name in enumerate(problem.names):
        spec = FIT_SPECS[name]
        at_bound = u[i] <= lo_b[i] + 1e-3 or u[i] >= hi_b[i] - 1e-3
        half = _Z95 * sd[i]
        centre = float(np.clip(u[i] - bias[i], lo_b[i], hi_b[i]))
        if spec.kind == "log":
            ok = half < math.log10(2.0)
        else:
            ok = half * spec.scale < 0.5 * abs(from_u(name, centre))
        if at_bound or not ok:
            # the linear steps say nothing about a parameter the data do not pin (or one
            # held by its bound): no correction; the interval around the optimum
            centre = float(u[i])
        a, b = max(centre - half, lo_b[i]), min(centre + half, hi_b[i])
        value = from_u(name, centre)
        out.fitted[name] = from_u(name, u[i])
        out.values[name] = value
        out.intervals[name] = [from_u(name, a), from_u(name, b)]
        out.identifiable[name] = bool(ok and not at_bound and math.isfinite(half))
        out.parts[name] = {"sd_sandwich": float(math.sqrt(var_s[i])), "sd_bootstrap": float(sd_b[i]),

                           "bias": float(bias[i]), "sd_total": float(sd[i])}
    return out
