"""Designs and indices of the study's stages, through SALib.

Morris (SALib.sample.morris / SALib.analyze.morris): r trajectories of k + 1 points on a
p-level grid; per output mu* (mean |elementary effect|), mu, sigma and mu*'s bootstrap
confidence. SALib computes an elementary effect per unit of the parameter's *normalised*
range, so mu* is in the output's units per full range: for y = c x over [a, b], mu* =
|c| (b - a). A trajectory in which some run failed (NaN output) is dropped for that output
(and counted). Sobol' (SALib.sample.sobol, SALib.analyze.sobol, no second order): N (k + 2)
points; first-order S1 and total ST with their confidence; an output with a failed run
gets no indices (they need the full design).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["problem", "morris_design", "morris_indices", "sobol_design", "sobol_indices", "rank_parameters"]


def problem(names: Sequence[str], bounds: Sequence[tuple[float, float]]) -> dict[str, Any]:
    """SALib's problem dict."""
    return {"num_vars": len(names), "names": list(names), "bounds": [list(map(float, b)) for b in bounds]}


def morris_design(prob: Mapping[str, Any], *, trajectories: int, levels: int, seed: int) -> np.ndarray:
    """The Morris design: (trajectories (k + 1), k) values inside the bounds."""
    from SALib.sample import morris

    return morris.sample(dict(prob), N=trajectories, num_levels=levels, seed=seed)


def morris_indices(prob: Mapping[str, Any], X: np.ndarray, Y: np.ndarray, *, levels: int, seed: int
                   ) -> dict[str, Any]:
    """Morris indices of one output: name -> {mu_star, mu_star_conf, mu, sigma} plus
    'trajectories_used' / 'trajectories_dropped'; NaN indices with fewer than 2 usable."""
    from SALib.analyze import morris

    k = prob["num_vars"]
    r = len(Y) // (k + 1)
    Yt = np.asarray(Y, dtype=float).reshape(r, k + 1)
    keep = np.all(np.isfinite(Yt), axis=1)
    out: dict[str, Any] = {"trajectories_used": int(keep.sum()), "trajectories_dropped": int((~keep).sum())}
    nan = {"mu_star": math.nan, "mu_star_conf": math.nan, "mu": math.nan, "sigma": math.nan}
    if keep.sum() < 2:
        out.update({n: dict(nan) for n in prob["names"]})
        return out
    Xk = np.asarray(X, dtype=float).reshape(r, k + 1, k)[keep].reshape(-1, k)
    res = morris.analyze(dict(prob), Xk, Yt[keep].reshape(-1), num_levels=levels, num_resamples=200,
                         conf_level=0.95, print_to_console=False, seed=seed)
    for i, n in enumerate(prob["names"]):
        out[n] = {"mu_star": float(res["mu_star"][i]), "mu_star_conf": float(res["mu_star_conf"][i]),
                  "mu": float(res["mu"][i]), "sigma": float(res["sigma"][i])}
    return out


def sobol_design(prob: Mapping[str, Any], *, samples: int, seed: int) -> np.ndarray:
    """The Saltelli/Sobol' design without second order: (samples (k + 2), k)."""
    from SALib.sample import sobol

    return sobol.sample(dict(prob), samples, calc_second_order=False, scramble=True, seed=seed)


def sobol_indices(prob: Mapping[str, Any], Y: np.ndarray, *, seed: int) -> dict[str, Any]:
    """Sobol' indices of one output: name -> {S1, S1_conf, ST, ST_conf}; NaN with a failed
    run ('failed_runs' counts them) or a constant output."""
    from SALib.analyze import sobol

    Y = np.asarray(Y, dtype=float)
    bad = int((~np.isfinite(Y)).sum())
    out: dict[str, Any] = {"failed_runs": bad}
    nan = {"S1": math.nan, "S1_conf": math.nan, "ST": math.nan, "ST_conf": math.nan}
    if bad or float(np.var(Y)) == 0.0:
        out.update({n: dict(nan) for n in prob["names"]})
        return out
    res = sobol.analyze(dict(prob), Y, calc_second_order=False, num_resamples=200, conf_level=0.95,
                        print_to_console=False, seed=seed)
    for i, n in enumerate(prob["names"]):
        out[n] = {"S1": float(res["S1"][i]), "S1_conf": float(res["S1_conf"][i]),
                  "ST": float(res["ST"][i]), "ST_conf": float(res["ST_conf"][i])}
    return out


def rank_parameters(indices: Mapping[str, Mapping[str, Any]], names: Sequence[str], outputs: Sequence[str],
                    key: str = "mu_star") -> list[tuple[str, float]]:
    """Parameters by importance over ``outputs``: per output each parameter's index
    divided by the output's largest (so outputs of any unit weigh alike), then the
    largest of those over the outputs; best first. indices: output -> per-parameter dicts."""
    score = {n: 0.0 for n in names}
    for o in outputs:
        per = indices.get(o) or {}
        vals = {n: per.get(n, {}).get(key, math.nan) for n in names}
        top = max((v for v in vals.values() if math.isfinite(v)), default=0.0)
        if top <= 0:
            continue
        for n, v in vals.items():
            if math.isfinite(v):
                score[n] = max(score[n], v / top)
    return sorted(score.items(), key=lambda kv: (-kv[1], list(names).index(kv[0])))
