"""Calibration of the rig model against measured runs (scipy least_squares, several starts).

Residuals are normalised by the sensor noise standard deviations of experiment.yaml, per
channel (force N, gas and oil pressure Pa), so 1.0 is "as good as the sensors allow".
Optimisation variables: log10 of positive scale parameters, value/scale of the others.
Intervals: cosim.diagnose.uncertainty (from this module's Jacobian at the optimum). The
effective sample size of autocorrelated residuals (AR(1)) serves the engine's criterion.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from cosim.diagnose.rig import EXTENSION_PARAMETERS, PARAM_NAMES, RigParameters, simulate_runs

__all__ = [
    "FitSpec",
    "FIT_SPECS",
    "BASELINE_FITTED",
    "fitted_names",
    "to_u",
    "from_u",
    "bounds_u",
    "CalibrationProblem",
    "FitResult",
    "effective_sample_size",
    "fit",
    "refit_without",
]

CHANNELS = ("force", "p_gas", "p_oil")


@dataclass(frozen=True)
class FitSpec:
    """How one parameter is optimised: 'log' (log10, positive) or 'lin' (value/scale)."""

    kind: str
    lo: float
    hi: float
    scale: float = 1.0


FIT_SPECS = {
    "gas_precharge_pressure_pa": FitSpec("lin", 1e5, 1e8, 1e5),
    "polytropic_index": FitSpec("lin", 0.9, 1.7, 0.1),
    "lugre_sigma0": FitSpec("log", 1e4, 1e9),
    "lugre_sigma1": FitSpec("log", 1e-2, 1e5),
    "lugre_sigma2": FitSpec("log", 1e-3, 1e5),
    "lugre_fs": FitSpec("log", 1.0, 2e4),
    "lugre_fc": FitSpec("log", 1.0, 2e4),
    "lugre_vs": FitSpec("log", 1e-4, 1.0),
    "gas_thermal_time_constant_s": FitSpec("log", 1e-3, 1e3),
    "oil_gas_fraction": FitSpec("lin", 0.0, 0.9, 0.01),
    "seal_leak_rate_per_s": FitSpec("lin", 0.0, 0.1, 1e-3),
    "mount_compliance_m_n": FitSpec("lin", 0.0, 1e-4, 1e-6),
    "fluid_inertia_length_m": FitSpec("lin", 0.0, 20.0, 0.1),
    "friction_pressure_gain": FitSpec("lin", -0.9, 10.0, 0.1),
}

BASELINE_FITTED = (
    "gas_precharge_pressure_pa",
    "polytropic_index",
    "lugre_sigma0",
    "lugre_sigma1",
    "lugre_sigma2",
    "lugre_fs",
    "lugre_fc",
    "lugre_vs",
)


def fitted_names(extension: str | None) -> tuple[str, ...]:
    """The calibrated parameters of the baseline plus one extension (None = baseline)."""
    names = list(BASELINE_FITTED)
    if extension == "gas_heat_transfer":
        names.remove("polytropic_index")  # the energy balance replaces the fixed index
    if extension is not None:
        names.extend(EXTENSION_PARAMETERS[extension])
    return tuple(names)


def to_u(name: str, value: float) -> float:
    s = FIT_SPECS[name]
    if s.kind == "log":
        return math.log10(min(max(value, s.lo), s.hi))
    return min(max(value, s.lo), s.hi) / s.scale


def from_u(name: str, u: float) -> float:
    s = FIT_SPECS[name]
    return 10.0 ** min(max(u, -300.0), 300.0) if s.kind == "log" else u * s.scale


def bounds_u(names):
    lo = [math.log10(FIT_SPECS[n].lo) if FIT_SPECS[n].kind == "log" else FIT_SPECS[n].lo / FIT_SPECS[n].scale for n in names]
    hi = [math.log10(FIT_SPECS[n].hi) if FIT_SPECS[n].kind == "log" else FIT_SPECS[n].hi / FIT_SPECS[n].scale for n in names]
    return np.array(lo), np.array(hi)


def effective_sample_size(r: np.ndarray, segments=None) -> float:
    """Effective sample size of a residual series under an AR(1) model: N (1-rho)/(1+rho).

    r: residuals; segments: list of (start, stop) of independent pieces (runs), whose
    lag-1 products are pooled. rho is clipped to [0, 0.9999].
    """
    if segments is None:
        segments = [(0, len(r))]
    num = 0.0
    den = 0.0
    for a, b in segments:
        seg = r[a:b] - np.mean(r[a:b])
        num += float(np.dot(seg[1:], seg[:-1]))
        den += float(np.dot(seg, seg))
    rho = num / den if den > 0 else 0.0
    rho = min(max(rho, 0.0), 0.9999)
    return len(r) * (1.0 - rho) / (1.0 + rho)


class CalibrationProblem:
    """The calibration problem: data set runs, nominal parameters, one candidate model.

    runs: list of dataset.Run in recorded order; h: sample step (s); base: RigParameters
    (nominal, and every value not fitted); noise: (sigma_force N, sigma_pressure Pa);
    extension: one name of EXTENSIONS or None (baseline); block: the fit compares means of
    ``block`` consecutive samples (scaled by sqrt(block) so white noise stays unit
    variance): the same information below ~sample_rate/(2 block), a fifth of the work.
    ``residuals_per_run(u, full=True)`` gives every sample (held-out errors, criteria).
    names: the fitted parameters (default: fitted_names(extension)).
    """

    def __init__(self, *, runs, h, base: RigParameters, noise, extension=None, block=5, names=None, substeps=1):
        self.runs = runs
        self.h = h
        self.base = base
        self.extension = extension
        self.extensions = () if extension is None else (extension,)
        self.names = tuple(names) if names is not None else fitted_names(extension)
        self.idx = [PARAM_NAMES.index(n) for n in self.names]
        self.sig_f, self.sig_p = noise
        self.block = int(block)
        self.substeps = int(substeps)
        self.n_sims = 0  # model runs: one simulation of every run of the data set
        self._meas = [np.concatenate([(r.force / self.sig_f), (r.p_gas / self.sig_p), (r.p_oil / self.sig_p)]) for r in runs]

    def theta(self, u) -> np.ndarray:
        th = self.base.vector()
        for i, n, ui in zip(self.idx, self.names, u):
            th[i] = from_u(n, ui)
        return th

    def u_of(self, params: RigParameters) -> np.ndarray:
        return np.array([to_u(n, getattr(params, n)) for n in self.names])

    def params(self, u) -> RigParameters:
        return self.base.model_copy(update={n: from_u(n, ui) for n, ui in zip(self.names, u)})

    def residuals_per_run(self, u, full=False) -> list[np.ndarray]:
        """Normalised residuals (model - measured)/sigma per run: [force | p_gas | p_oil].

        full=False: block means (see the class docstring); full=True: every sample.
        """
        self.n_sims += 1
        outs = simulate_runs(self.runs, self.h, self.theta(u), self.extensions, substeps=self.substeps)
        res = []
        for o, m in zip(outs, self._meas):
            n = o.shape[1]
            sim = np.concatenate([o[0] / self.sig_f, o[1] / self.sig_p, o[2] / self.sig_p])
            r = sim - m
            if not np.all(np.isfinite(r)):
                r = np.full(3 * n, 1e3)
            b = self.block
            if not full and b > 1:
                m = n // b
                r = r.reshape(3, n)[:, :m * b].reshape(3, m, b).mean(axis=2).ravel() * math.sqrt(b)
            res.append(r)
        return res

    def residuals(self, u, use) -> np.ndarray:
        rr = self.residuals_per_run(u)
        return np.concatenate([rr[i] for i in use])


@dataclass
class FitResult:
    """A calibrated model: the least-squares optimum and fit statistics.

    values: the optimum's parameter values; ``values``, ``intervals`` and
    ``identifiable`` are replaced by cosim.diagnose.uncertainty.analyse's (bias-corrected
    values, 95 % intervals) when the engine attaches them; ``fitted`` keeps the optimum.
    """

    extension: str | None
    names: tuple
    u: np.ndarray
    params: RigParameters
    cost: float
    n_sims: int
    values: dict = field(default_factory=dict)
    fitted: dict = field(default_factory=dict)
    intervals: dict = field(default_factory=dict)
    identifiable: dict = field(default_factory=dict)
    parts: dict = field(default_factory=dict)
    n_eff: float = 0.0
    n: int = 0
    jac: np.ndarray | None = None
    use: tuple = ()


def fit(problem: CalibrationProblem, *, starts, use, max_nfev=60, explore_nfev=None) -> FitResult:
    """Least-squares calibration from several starting points; the best one is kept.

    starts: list of RigParameters or u vectors; use: indices of the runs fitted;
    explore_nfev: if given and there are several starts, each start runs this many
    evaluations and only the best continues to max_nfev.
    """
    lo, hi = bounds_u(problem.names)
    best = None
    sims0 = problem.n_sims
    if explore_nfev and len(starts) > 1:
        first = None
        for st in starts:
            u0 = problem.u_of(st) if isinstance(st, RigParameters) else np.asarray(st, dtype=float)
            u0 = np.clip(u0, lo + 1e-9, hi - 1e-9)
            res = least_squares(problem.residuals, u0, args=(use,), bounds=(lo, hi), method="trf",
                                x_scale=1.0, diff_step=1e-4, max_nfev=explore_nfev, xtol=1e-6, ftol=1e-6)
            if first is None or res.cost < first.cost:
                first = res
        starts = [first.x]
    for st in starts:
        u0 = problem.u_of(st) if isinstance(st, RigParameters) else np.asarray(st, dtype=float)
        u0 = np.clip(u0, lo + 1e-9, hi - 1e-9)
        res = least_squares(problem.residuals, u0, args=(use,), bounds=(lo, hi), method="trf",
                            x_scale=1.0, diff_step=1e-4, max_nfev=max_nfev, xtol=1e-6, ftol=1e-6,
)
        if best is None or res.cost < best.cost:
            best = res
    rr = problem.residuals_per_run(best.x)
    r = np.concatenate([rr[i] for i in use])  # block means: the Jacobian's rows
    segs, pos = [], 0
    for i in use:
        n = len(rr[i]) // 3
        for c in range(3):
            segs.append((pos + c * n, pos + (c + 1) * n))
        pos += 3 * n
    values = {n: from_u(n, x) for n, x in zip(problem.names, best.x)}
    return FitResult(extension=problem.extension, names=problem.names, u=best.x, params=problem.params(best.x),
                     cost=float(best.cost), n_sims=problem.n_sims - sims0, values=values, fitted=dict(values),
                     n_eff=effective_sample_size(r, segs), n=len(r), jac=best.jac, use=tuple(use))


def refit_without(problem: CalibrationProblem, full: FitResult, held: int, *, iterations=2, damping=1e-2):
    """Refit without run ``held`` by chord Gauss-Newton steps reusing the full fit's Jacobian.

    Each step solves (J_Sᵀ J_S + damping diag) du = -J_Sᵀ r_S(u), J_S the training rows of
    the full Jacobian, and is halved (up to 3 times) until the training cost falls: one
    model run per trial. Returns (u, per-run residuals at u).
    """
    lo, hi = bounds_u(problem.names)
    pos = 0
    lens = {}
    rr = problem.residuals_per_run(full.u)
    for i in full.use:
        lens[i] = (pos, pos + len(rr[i]))
        pos += len(rr[i])
    train = [i for i in full.use if i != held]
    js = np.concatenate([full.jac[lens[i][0]:lens[i][1]] for i in train])
    a = js.T @ js
    a = a + damping * np.diag(np.diag(a)) + 1e-12 * np.eye(len(a)) * max(np.trace(a), 1.0)
    u = full.u.copy()
    cost = sum(float(np.dot(rr[i], rr[i])) for i in train)
    for _ in range(iterations):
        g = js.T @ np.concatenate([rr[i] for i in train])
        step = -np.linalg.solve(a, g)
        for _ in range(4):
            un = np.clip(u + step, lo, hi)
            rn = problem.residuals_per_run(un)
            cn = sum(float(np.dot(rn[i], rn[i])) for i in train)
            if cn < cost:
                u, rr, cost = un, rn, cn
                break
            step *= 0.5
        else:
            break
    return u, rr
