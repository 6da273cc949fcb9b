"""Stepping algorithms (jacobi, gauss-seidel, iterative, linear-implicit, adaptive:
cosim.algorithms.registry), input extrapolation and the energy correction."""
from cosim.algorithms.adaptive import Adaptive, AdaptiveSpec
from cosim.algorithms.correction import EnergyCorrection, PowerPort, find_power_ports
from cosim.algorithms.extrapolation import EXTRAPOLATIONS, extrapolation_order, mean_weights
from cosim.algorithms.linear_implicit import LinearImplicit, LinearImplicitSpec
from cosim.algorithms.registry import ALGORITHM_NAMES, ALGORITHMS, make_algorithm
from cosim.algorithms.stepping import (
    Algorithm,
    AlgorithmSpec,
    GaussSeidel,
    GaussSeidelSpec,
    Iterative,
    IterativeSpec,
    Jacobi,
    JacobiSpec,
)

__all__ = [
    "ALGORITHMS",
    "Adaptive",
    "AdaptiveSpec",
    "ALGORITHM_NAMES",
    "Algorithm",
    "AlgorithmSpec",
    "EXTRAPOLATIONS",
    "EnergyCorrection",
    "GaussSeidel",
    "GaussSeidelSpec",
    "Iterative",
    "IterativeSpec",
    "Jacobi",
    "JacobiSpec",
    "LinearImplicit",
    "LinearImplicitSpec",
    "PowerPort",
    "extrapolation_order",
    "find_power_ports",
    "make_algorithm",
    "mean_weights",
]
