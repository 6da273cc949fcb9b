"""Analytic case runners for the sensitivity tests (stand-ins for the co-simulation).

Each takes (case data, output folder) like cosim.sensitivity.runner.run_sensitivity_case
and returns a summary with the fields the study reads. The case data is a small
scenario-shaped mapping (see base_scenario) with the varied values under ``params``.
"""
from __future__ import annotations

import copy
import math
import os
import time
from pathlib import Path

__all__ = ["base_scenario", "ishigami", "linear_runner", "ishigami_runner", "paper_runner", "logging_runner",
           "PLANTED", "LINEAR"]

LINEAR = {"x1": 3.0, "x2": -2.0, "x3": 0.0, "x4": 0.5}
PLANTED = {"a": 0.3, "b": 0.7, "c": 0.45}

_BASE = {
    "barrier": "trapezoid",
    "units": {"hydraulics": {"parameters": {"pipe_diameter": 0.006, "pipe_length": 0.5, "gas_chamber_length": 0.085}},
              "chassis": {"track": "band"}},
    "params": {"x1": 0.0, "x2": 0.0, "x3": 0.0, "x4": 0.0, "a": 0.5, "b": 0.5, "c": 0.5},
    "log_dir": "",
}


def base_scenario(barrier: str = "trapezoid") -> dict:
    """A fresh copy of the small scenario-shaped mapping, for one barrier."""
    d = copy.deepcopy(_BASE)
    d["barrier"] = barrier
    return d


def _summary(ef: float, **extra) -> dict:
    return {"status": "ok", "EF": ef, "CF_BA": 1.0, "CF_BD": 1.0, "CF_AA": 1.0, "CF_PA": 1.0,
            "peak_bounce_acc": 1.0, "breakdown_episodes": [], "top_overlap_m": [-0.01] * 6,
            "bottom_overlap_m": [-0.01] * 6, "peak_oil_flow": 1e-4, "peak_bounce_acc_time_s": 5.0, **extra}


def linear_runner(data: dict, out_dir: Path) -> dict:
    """EF = sum c_i x_i (LINEAR) + 10."""
    p = data["params"]
    return _summary(10.0 + sum(c * p[k] for k, c in LINEAR.items()))


def ishigami(x1: float, x2: float, x3: float, a: float = 7.0, b: float = 0.1) -> float:
    """The Ishigami function (x in [-pi, pi]^3)."""
    return math.sin(x1) + a * math.sin(x2) ** 2 + b * x3**4 * math.sin(x1)


def ishigami_runner(data: dict, out_dir: Path) -> dict:
    """EF = Ishigami(x1, x2, x3)."""
    p = data["params"]
    return _summary(ishigami(p["x1"], p["x2"], p["x3"]))


def paper_runner(data: dict, out_dir: Path) -> dict:
    """A stand-in vehicle whose paper numbers are met exactly at PLANTED (a, b, c).

    EF at d = 1.5 mm: 21.25 (trapezoid) / 11.34 (step) times a smooth function of a and b
    that is 1 only at the plant; the peak bounce acceleration at L = 40 mm on the
    trapezoid 4 m/s2 times one of c; a top-stop breakdown of cylinder 4 there.
    """
    p = data["params"]
    hyd = data["units"]["hydraulics"]["parameters"]
    da, db, dc = p["a"] - PLANTED["a"], p["b"] - PLANTED["b"], p["c"] - PLANTED["c"]
    d, length = hyd["pipe_diameter"], hyd["gas_chamber_length"]
    trapezoid = data["barrier"] == "trapezoid"
    ef = 8.0 + 2.0 * (d - 0.006) ** 2 * 1e4 + 30.0 * (length - 0.08) ** 2 * 1e2
    if math.isclose(d, 0.0015):
        ef = (21.25 * math.exp(0.8 * da + 0.3 * db) if trapezoid else 11.34 * math.exp(0.2 * da - 0.9 * db + db * db))
    extra = {}
    if math.isclose(length, 0.04) and trapezoid:
        extra = {"peak_bounce_acc": 4.0 * math.exp(0.7 * dc),
                 "breakdown_episodes": [{"cylinder": 4, "stop": "top", "start_s": 12.2, "end_s": 12.3}],
                 "top_overlap_m": [-0.01, -0.01, -0.01, 0.002, -0.01, -0.01]}
    return _summary(ef, **extra)


def logging_runner(data: dict, out_dir: Path) -> dict:
    """linear_runner, appending one line per call to calls.log in the folder data['log_dir']
    names (and sleeping data['sleep_s'] first, so a test can kill a study mid-way). A folder,
    not the file: --resume hashes every file a case names as one of its inputs."""
    time.sleep(float(data.get("sleep_s", 0.0)))
    with open(Path(data["log_dir"]) / "calls.log", "a") as fh:
        fh.write(f"{os.getpid()} {data['params']}\n")
    return linear_runner(data, out_dir)
