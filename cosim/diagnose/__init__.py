"""Measured-data diagnosis of the single-cylinder rig: load, simulate, calibrate, extend.

Modules: dataset (load/check a bench data set), rig (the paper's cylinder on the rig plus
switchable extensions, numba), calibrate (least squares, intervals, effective sample
size), engine (candidates, held-out choice), report (JSON, plots, markdown), synthetic
(data sets with a hidden effect, for tests and the benchmark). SI units throughout.
"""
from cosim.diagnose.dataset import Dataset, load_dataset
from cosim.diagnose.engine import diagnose
from cosim.diagnose.rig import EXTENSIONS, RigParameters, simulate_run, simulate_runs

__all__ = ["Dataset", "load_dataset", "diagnose", "EXTENSIONS", "RigParameters", "simulate_run", "simulate_runs"]
