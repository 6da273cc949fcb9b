"""The block-robust variance against the exact variance of least squares under AR(1) noise.

For a linear model y = X b + e with AR(1) errors (lag-1 correlation rho) the estimate's
covariance is (X'X)^-1 X' S X (X'X)^-1, S_ij = s^2 rho^|i-j| / (1 - rho^2), computed here
exactly (S X by two recursions); the naive s^2 (X'X)^-1 is (1 + rho)/(1 - rho) times too small. The sandwich over
blocks much longer than the correlation time must match the exact one on average (the
naive variance is 0.05 of it here).
"""
from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from cosim.diagnose.uncertainty import sandwich_variance


def _ar1_times(x, rho):
    """S x for S_ij = rho^|i-j| / (1 - rho^2), by a forward and a backward recursion."""
    f = lfilter([1.0], [1.0, -rho], x, axis=0)
    b = lfilter([1.0], [1.0, -rho], x[::-1], axis=0)[::-1]
    return (f + b - x) / (1 - rho**2)


def test_block_sandwich_matches_the_exact_ar1_variance():
    n, rho, block = 20000, 0.9, 250  # integrated correlation time 19 samples, 80 blocks of 250
    t = np.linspace(-1.0, 1.0, n)
    x = np.column_stack([np.ones(n), t, np.sin(3 * t)])
    inv = np.linalg.inv(x.T @ x)
    exact = np.diag(inv @ x.T @ _ar1_times(x, rho) @ inv)
    naive = np.diag(inv) / (1 - rho**2)
    assert np.all(exact > 10 * naive)  # the case where a naive interval is far too narrow
    rng = np.random.default_rng(1)
    groups = [np.arange(a, min(a + block, n)) for a in range(0, n, block)]
    est = []
    for _ in range(100):
        e = lfilter([1.0], [1.0, -rho], rng.normal(size=n + 200))[200:]  # stationary AR(1)
        b = inv @ x.T @ e  # least squares on y = e (true b = 0)
        est.append(sandwich_variance(x, e - x @ b, groups))
    ratio = np.mean(est, axis=0) / exact
    # a block sandwich runs a little low: the correlation across block edges (~19/250)
    # and the residuals' orthogonality to X with 80 blocks (measured over 300 sets: 0.90-0.94)
    assert np.all((ratio > 0.8) & (ratio < 1.1)), ratio


def test_a_direction_the_jacobian_does_not_see_is_unbounded():
    """Two identical columns: their difference is not identified, its variance unbounded."""
    rng = np.random.default_rng(2)
    col = rng.normal(size=300)
    j = np.column_stack([col, col, rng.normal(size=300)])
    v = sandwich_variance(j, rng.normal(size=300), [np.arange(a, a + 30) for a in range(0, 300, 30)])
    assert v[0] > 1e20 and v[1] > 1e20 and v[2] < 1.0
