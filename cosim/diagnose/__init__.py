"""Measured-data diagnosis of the single-cylinder rig: load, simulate, calibrate, extend.

Modules: dataset (load/check a bench data set), rig (the paper's cylinder on the rig plus
switchable extensions, numba), calibrate (least squares, effective sample size),
uncertainty (95 % intervals: block sandwich, bootstrap bias), engine (candidates,
held-out choice), report (JSON, plots, markdown), outputs (output paths checked before
computing), fmu_bench (the paper's bench through the FMU: `cosim bench`), synthetic
(data sets from the diagnosis' own model, for quick tests). SI units throughout.
"""
from cosim.diagnose.dataset import Dataset, load_dataset
from cosim.diagnose.engine import diagnose
from cosim.diagnose.rig import EXTENSIONS, RigParameters, simulate_run, simulate_runs

__all__ = ["Dataset", "load_dataset", "diagnose", "EXTENSIONS", "RigParameters", "simulate_run", "simulate_runs"]
