"""Stepping algorithms (jacobi, gauss-seidel, iterative, linear-implicit), input extrapolation
and the energy correction."""
from cosim.algorithms.correction import EnergyCorrection, PowerPort, find_power_ports
from cosim.algorithms.extrapolation import EXTRAPOLATIONS, extrapolation_order, mean_weights
from cosim.algorithms.stepping import ALGORITHMS, Algorithm, GaussSeidel, Iterative, Jacobi, make_algorithm
from cosim.algorithms.linear_implicit import LinearImplicit

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "EXTRAPOLATIONS",
    "EnergyCorrection",
    "GaussSeidel",
    "Iterative",
    "Jacobi",
    "LinearImplicit",
    "PowerPort",
    "extrapolation_order",
    "find_power_ports",
    "make_algorithm",
    "mean_weights",
]
