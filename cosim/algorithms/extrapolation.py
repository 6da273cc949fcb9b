"""Input extrapolation from past exchanged values.

A unit that takes one value per input per (sub)step holds it over the step, so what
matters is the input's mean over the step. Each input is therefore set to the mean,
over the coming (sub)step, of the polynomial through the last ``order + 1`` exchanged
samples of its source output. Times are in macro steps relative to the step's start
(tau = 0 at t_n, 1 at t_n+1); samples sit at tau = 0, -1, -2 (the source has not yet
stepped: jacobi) or at tau = 1, 0, -1 (it has: gauss-seidel's later units, iterative).

For a full macro step the weights are the Adams-Bashforth ones (constant: 1; linear:
3/2, -1/2; quadratic: 23/12, -16/12, 5/12) or, with a fresh sample, the Adams-Moulton
ones (1; 1/2, 1/2; 5/12, 8/12, -1/12). With fewer samples than ``order + 1`` (the first
steps) the order drops to what the samples allow.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Literal

from cosim.errors import BadInput

__all__ = ["EXTRAPOLATIONS", "Extrapolation", "extrapolation_order", "mean_weights"]

Extrapolation = Literal["constant", "linear", "quadratic"]
EXTRAPOLATIONS: dict[str, int] = {"constant": 0, "linear": 1, "quadratic": 2}


def extrapolation_order(name: str) -> int:
    """Polynomial order of an extrapolation name; BadInput naming the valid ones."""
    try:
        return EXTRAPOLATIONS[name]
    except KeyError:
        raise BadInput(
            f"extrapolation {name!r} is not one of {', '.join(EXTRAPOLATIONS)}", field="extrapolation"
        ) from None


@lru_cache(maxsize=None)
def mean_weights(n_samples: int, fresh: bool, a: float = 0.0, b: float = 1.0) -> tuple[float, ...]:
    """Weights w_j (newest sample first) so that sum w_j y_j = mean over [a, b] of the
    interpolating polynomial through the samples at tau = s, s-1, ..., s = 1 if fresh else 0.
    """
    s0 = 1.0 if fresh else 0.0
    nodes = [s0 - j for j in range(n_samples)]
    weights = []
    for j, xj in enumerate(nodes):
        # Lagrange basis l_j as coefficients in tau, lowest power first
        coeffs = [1.0]
        for k, xk in enumerate(nodes):
            if k == j:
                continue
            denom = xj - xk
            new = [0.0] * (len(coeffs) + 1)
            for p, c in enumerate(coeffs):
                new[p] += -xk * c / denom
                new[p + 1] += c / denom
            coeffs = new
        integral = sum(c * (b ** (p + 1) - a ** (p + 1)) / (p + 1) for p, c in enumerate(coeffs))
        weights.append(integral / (b - a))
    return tuple(weights)
