"""Stepping algorithms, input extrapolation and the energy correction."""
from cosim.algorithms.correction import EnergyCorrection, PowerPort, find_power_ports
from cosim.algorithms.extrapolation import EXTRAPOLATIONS, extrapolation_order, mean_weights
from cosim.algorithms.stepping import ALGORITHMS, Algorithm, GaussSeidel, Iterative, Jacobi, make_algorithm

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "EXTRAPOLATIONS",
    "EnergyCorrection",
    "GaussSeidel",
    "Iterative",
    "Jacobi",
    "PowerPort",
    "extrapolation_order",
    "find_power_ports",
    "make_algorithm",
    "mean_weights",
]
