"""Synthetic bench data sets with one hidden effect, made with the diagnosis' own rig model.

For quick tests of the data format and the fitting machinery. Data made with the model
the diagnosis fits cannot test the model's form: the hidden-effect tests, the coverage
study and the benchmark use the independent rig model (tests/cosim/diagnose/independent_rig.py).

The generator runs the rig model with one extension switched on (random parameters in a
plausible range) or none, with off-nominal friction and pre-charge, at ``substeps`` times
the sample rate (a finer step than the diagnosis uses), driven by the analytic shaker
command x = A r(t) sin(2 pi f t), then adds Gaussian sensor noise and writes the data set
in the bench format (experiment.yaml with the *nominal* values + one CSV per run).
Units SI, signs as in cosim.diagnose.rig.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from cosim.diagnose.rig import EXTENSIONS, RigParameters, simulate_run

__all__ = ["HIDDEN_CHOICES", "DEFAULT_RUNS", "hidden_effect_for_seed", "true_parameters", "write_dataset", "excitation"]

HIDDEN_CHOICES = EXTENSIONS + ("none",)

# (frequency Hz, amplitude m) of the bench's runs
DEFAULT_RUNS = ((0.5, 0.015), (0.5, 0.030), (0.5, 0.045), (2.0, 0.015), (4.0, 0.006))

NOMINAL_EXPERIMENT = {
    "rig": "synthetic single-cylinder hydropneumatic bench",
    "cylinder": {"bore_m": 0.060, "rod_m": 0.050, "stroke_m": 0.155},
    "gas": {"precharge_pressure_pa": 801325.0, "precharge_volume_m3": 2.64e-4, "polytropic_index": 1.3},
    "oil": {"density_kg_m3": 870.0, "dynamic_viscosity_pa_s": 0.0087, "tank_pressure_pa": 101325.0},
    "pipe": {"length_m": 0.5, "diameter_m": 0.0075, "loss_coefficient_inflow": 0.5, "loss_coefficient_outflow": 1.0},
    "friction": {"sigma0_n_m": 5.0e6, "sigma1_n_s_m": 30.0, "sigma2_n_s_m": 0.8, "static_force_n": 400.0,
                 "coulomb_force_n": 100.0, "stribeck_velocity_m_s": 0.02},
    "ambient_pressure_pa": 101325.0,
    "sample_rate_hz": 1000.0,
    "sensor_noise_std": {"force_n": 4.0, "pressure_pa": 1500.0, "displacement_m": 5.0e-6, "velocity_m_s": 2.0e-4},
}


def hidden_effect_for_seed(seed: int) -> str:
    """The effect a seed hides: seeds cycle through the six extensions and 'none'."""
    return HIDDEN_CHOICES[seed % len(HIDDEN_CHOICES)]


def true_parameters(seed: int, effect: str) -> RigParameters:
    """The rig's true parameters: off-nominal friction/pre-charge, the effect's own values."""
    rng = np.random.default_rng(seed)
    f = lambda lo, hi: float(math.exp(rng.uniform(math.log(lo), math.log(hi))))  # noqa: E731
    upd = {
        "gas_precharge_pressure_pa": 801325.0 * rng.uniform(0.97, 1.03),
        "polytropic_index": rng.uniform(1.25, 1.35),
        "lugre_sigma0": 5e6 * f(0.5, 2.0),
        "lugre_sigma1": 30.0 * f(0.5, 2.0),
        "lugre_sigma2": 0.8 * f(0.5, 2.0),
        "lugre_fs": 400.0 * f(0.7, 1.4),
        "lugre_fc": 100.0 * f(0.7, 1.4),
        "lugre_vs": 0.02 * f(0.6, 1.6),
    }
    ranges = {
        "gas_heat_transfer": {"gas_thermal_time_constant_s": f(0.2, 5.0)},
        "oil_compressibility": {"oil_gas_fraction": rng.uniform(0.03, 0.15)},
        "seal_leakage": {"seal_leak_rate_per_s": rng.uniform(3e-4, 2e-3)},
        "mount_compliance": {"mount_compliance_m_n": 1.0 / f(3e5, 3e6)},
        "fluid_inertia": {"fluid_inertia_length_m": rng.uniform(0.3, 1.0)},
        "pressure_dependent_friction": {"friction_pressure_gain": rng.uniform(0.4, 1.5)},
        "none": {},
    }
    upd.update(ranges[effect])
    return RigParameters(**upd)


def excitation(t, frequency_hz, amplitude_m, ramp_periods):
    """Shaker command and its derivatives: x = A r(t) sin(w t), r half-cosine ramp."""
    w = 2.0 * math.pi * frequency_hz
    tr = ramp_periods / frequency_hz
    s, c = np.sin(w * t), np.cos(w * t)
    if tr > 0:
        ramp = t < tr
        r = np.where(ramp, 0.5 * (1 - np.cos(math.pi * t / tr)), 1.0)
        dr = np.where(ramp, 0.5 * math.pi / tr * np.sin(math.pi * t / tr), 0.0)
        ddr = np.where(ramp, 0.5 * (math.pi / tr) ** 2 * np.cos(math.pi * t / tr), 0.0)
    else:
        r, dr, ddr = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    x = amplitude_m * r * s
    v = amplitude_m * (dr * s + r * w * c)
    a = amplitude_m * (ddr * s + 2 * dr * w * c - r * w * w * s)
    return x, v, a


def write_dataset(folder, *, seed: int, effect: str | None = None, runs=DEFAULT_RUNS, duration_s=12.0,
                  substeps=5, noise_scale=1.0):
    """Write a synthetic data set to folder; returns (effect, true RigParameters).

    seed picks the effect (unless given) and its parameters; runs: (f Hz, A m) pairs;
    duration_s per run; substeps: generator steps per sample; noise_scale multiplies the
    nominal sensor noise.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    effect = effect or hidden_effect_for_seed(seed)
    truth = true_parameters(seed, effect)
    ext = () if effect == "none" else (effect,)
    exp = dict(NOMINAL_EXPERIMENT)
    noise = {k: v * noise_scale for k, v in exp["sensor_noise_std"].items()}
    exp["sensor_noise_std"] = noise
    rate = exp["sample_rate_hz"]
    n = int(round(duration_s * rate)) + 1
    rng = np.random.default_rng(seed + 7919)
    mass = 1.0
    exp_runs = []
    for k, (fr, amp) in enumerate(runs):
        name = f"run{k + 1:02d}_{fr:g}Hz_{amp * 1000:g}mm.csv"
        tf = np.arange((n - 1) * substeps + 1) / (rate * substeps)
        x, v, a = excitation(tf, fr, amp, 1)
        f, p1, p2, mass = simulate_run(x, v, a, 1.0 / (rate * substeps), truth, ext, mass)
        sel = slice(None, None, substeps)
        t = np.arange(n) / rate
        cols = np.column_stack([
            t,
            x[sel] + rng.normal(0, noise["displacement_m"], n),
            v[sel] + rng.normal(0, noise["velocity_m_s"], n),
            f[sel] + rng.normal(0, noise["force_n"], n),
            p1[sel] + rng.normal(0, noise["pressure_pa"], n),
            p2[sel] + rng.normal(0, noise["pressure_pa"], n),
        ])
        np.savetxt(folder / name, cols, delimiter=",", fmt="%.9g",
                   header="time_s,displacement_m,velocity_m_s,force_n,p_gas_pa,p_oil_pa", comments="")
        exp_runs.append({"file": name, "recorded_order": k + 1,
                         "excitation": {"kind": "sine", "frequency_hz": fr, "amplitude_m": amp, "ramp_periods": 1}})
    exp["runs"] = exp_runs
    (folder / "experiment.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    return effect, truth
