"""The paper configuration: unstated parameters, inside their ranges, that meet a fit set.

Runs are costly (a design point is one co-simulation per run its fit statements read),
so the search is surrogate-assisted: a space-filling Latin hypercube first
(scipy.stats.qmc), then rounds in which a radial-basis-function model
(scipy.interpolate.RBFInterpolator, thin-plate spline) of each fit statement's number is
fitted to every point run so far, scipy.optimize.differential_evolution (bounded, global)
minimises the objective the models predict, and the ``batch`` best proposals (kept apart
from each other and from the points already run) are run for real. The answer is the
best point actually run, never a prediction.

Objective: the sum over the fit set of (relative error to the paper's number)^2 where the
paper gives a number (cosim.paper_statements.Verdict.error), else
max(0, margin_target - margin)^2 (its signed margin to the criterion, aiming
margin_target inside it). Coordinates are the unit cube of the parameters' ranges.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from cosim.sensitivity.study import NUMERIC_STATEMENTS

__all__ = ["fit_targets", "objective", "latin_hypercube", "propose"]


def fit_targets(statements: Sequence[str]) -> list[str]:
    """The output each fit statement contributes: <key>.error (paper numbers) or <key>.margin."""
    return [f"{k}.error" if k in NUMERIC_STATEMENTS else f"{k}.margin" for k in statements]


def _loss(target: str, z: np.ndarray, margin_target: float) -> np.ndarray:
    if target.endswith(".error"):
        return z * z
    return np.maximum(0.0, margin_target - z) ** 2


def objective(outputs: Mapping[str, float], statements: Sequence[str], margin_target: float) -> float:
    """The fit objective of one point's outputs (NaN if a fit statement has no value)."""
    total = 0.0
    for t in fit_targets(statements):
        z = outputs.get(t, math.nan)
        if not math.isfinite(z):
            return math.nan
        total += float(_loss(t, np.array(z), margin_target))
    return total


def latin_hypercube(n: int, k: int, seed: int) -> np.ndarray:
    """n points in the unit cube [0, 1]^k, one per row (scipy's Latin hypercube)."""
    from scipy.stats import qmc

    return qmc.LatinHypercube(d=k, seed=seed).random(n)


def _models(U: np.ndarray, Z: np.ndarray) -> list[Any]:
    from scipy.interpolate import RBFInterpolator

    k = U.shape[1]
    # thin-plate splines need k + 1 points for their linear part; fewer: linear kernel
    kernel, degree = ("thin_plate_spline", 1) if len(U) > k + 1 else ("linear", 0)
    return [RBFInterpolator(U, Z[:, j], kernel=kernel, degree=degree, smoothing=1e-10) for j in range(Z.shape[1])]


def _min_dist(u: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Smallest distance of each row of u (m, k) to the rows of pts (n, k)."""
    if len(pts) == 0:
        return np.full(len(u), np.inf)
    return np.sqrt(((u[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)).min(axis=1)


def propose(U: np.ndarray, Z: np.ndarray, targets: Sequence[str], *, batch: int, seed: int,
            margin_target: float) -> tuple[np.ndarray, np.ndarray]:
    """The next ``batch`` points to run and the objective the surrogate predicts there.

    U: (n, k) points run so far (unit cube) with finite outputs Z: (n, len(targets)).
    Each proposal minimises the predicted objective plus a penalty within a distance of
    the points run and those already proposed (0.02 sqrt(k) for the first, 0.1 sqrt(k)
    after), so a batch spreads out and a round never repeats a point.
    """
    from scipy.optimize import differential_evolution

    U = np.asarray(U, dtype=float)
    Z = np.asarray(Z, dtype=float)
    k = U.shape[1]
    # duplicate points would make the interpolation singular: keep the first of each
    _, first = np.unique(np.round(U, 12), axis=0, return_index=True)
    first = np.sort(first)
    models = _models(U[first], Z[first])

    def predicted(u: np.ndarray) -> np.ndarray:
        u = np.atleast_2d(u)
        return sum(_loss(t, m(u), margin_target) for t, m in zip(targets, models))

    observed = predicted(U[first])
    scale = float(np.ptp(observed)) + float(np.abs(observed).mean()) + 1e-12
    chosen: list[np.ndarray] = []
    preds = []
    for b in range(batch):
        near = (0.02 if b == 0 else 0.1) * math.sqrt(k)
        avoid = np.vstack([U, *chosen]) if chosen else U

        def penalised(u: np.ndarray, avoid=avoid, near=near) -> np.ndarray:
            u2 = np.atleast_2d(u.T) if u.ndim == 2 else np.atleast_2d(u)
            pen = scale * np.maximum(0.0, 1.0 - _min_dist(u2, avoid) / near) ** 2
            return predicted(u2) + pen

        res = differential_evolution(lambda u: penalised(u), bounds=[(0.0, 1.0)] * k, seed=seed + 7919 * b,
                                     maxiter=300, popsize=20, tol=1e-10, polish=False, vectorized=True,
                                     updating="deferred")
        x = np.clip(np.asarray(res.x, dtype=float), 0.0, 1.0)
        chosen.append(x[None, :])
        preds.append(float(predicted(x)[0]))
    return np.vstack(chosen), np.array(preds)
