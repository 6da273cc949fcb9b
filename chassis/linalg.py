"""Small dense linear algebra in numba for the chassis' multibody solvers (numba's own linalg needs scipy's LAPACK)."""
from __future__ import annotations

import math

import numba

__all__ = ["cholesky", "chol_solve"]


@numba.njit(cache=True)
def cholesky(a, n):
    """In-place lower Cholesky factor of the SPD matrix a[:n, :n] (numba's linalg needs scipy)."""
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= a[j, k] * a[j, k]
        d = math.sqrt(d)
        a[j, j] = d
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= a[i, k] * a[j, k]
            a[i, j] = v / d


@numba.njit(cache=True)
def chol_solve(l, b, n):
    """Solve L L^T x = b in place (b becomes x)."""
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= l[i, k] * b[k]
        b[i] = v / l[i, i]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for k in range(i + 1, n):
            v -= l[k, i] * b[k]
        b[i] = v / l[i, i]
