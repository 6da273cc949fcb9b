"""The paper's single-cylinder bench (section 4, Figs. 8-9) driven through the real FMU.

One cylinder of the hydropneumatic FMU (cylinder[1]; the other five held at rest, road
mode: valve B joins the common line to the tank, so cylinder 1's damping pipe ends at
tank pressure like the bench's) follows the shaker's motion
x = A r(t) sin(2 pi f t), r = (1 - cos(pi t / T))/2 over the first ramp period T, then 1,
v = dx/dt, set as the FMU's inputs at every sample; the outputs are read there, then the
step is taken with the secant slope (x_{i+1} - x_i)/h as the velocity, so the FMU's
first-order hold x_i + v (t - t_i) follows the prescribed motion to the next sample.
The FMU's force, gas and oil pressure and friction outputs are recorded at the sample
rate, optionally with the bench's sensor noise, and written in the bench data format
(../shared/docs/bench-data.md: experiment.yaml + one CSV per run) so `cosim diagnose`
reads it unchanged.

Signs and units: as the FMU and the bench format (SI, pressures absolute, displacement,
velocity and force compression positive, x = 0 at the gas pre-charge volume).

Stroke-end force jumps (paper Fig. 9b: "force discontinuity ... caused by friction force
direction changing"): at each reversal t_r of the motion, F(t_r - d) - F(t_r + d) for
d = ``JUMP_OFFSET_S``. The two samples are mirror images of the sine about its extreme
(same displacement, opposite velocity), so the gas spring cancels exactly and the jump
is the friction's reversal plus the pipe's (small) asymmetry: steady LuGre sliding
predicts 2 (g(v_d) + sigma2 v_d), g the Stribeck curve, v_d = |v(t_r - d)| (bench.json's
``steady_friction_reversal_n``, from the FMU's LuGre parameters).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from cosim.errors import BadInput

__all__ = [
    "BenchRun",
    "JUMP_OFFSET_S",
    "SENSOR_NOISE",
    "fmu_parameters",
    "run_bench",
    "stroke_end_jumps",
    "write_bench_dataset",
    "friction_from_signals",
    "bench_figures",
    "shaker_motion",
]

JUMP_OFFSET_S = 0.1
# the bench's sensors (../shared/docs/bench-data.md)
SENSOR_NOISE = {"force_n": 4.0, "pressure_pa": 1500.0, "displacement_m": 5.0e-6, "velocity_m_s": 2.0e-4}
_CYL = "cylinder[1]"
_OUTPUTS = (f"{_CYL}.force", f"{_CYL}.p_gas", f"{_CYL}.p_oil", f"{_CYL}.friction_force")


class BenchRun:
    """One bench run: the command, the FMU's clean outputs and the recorded (noisy) signals."""

    def __init__(self, frequency_hz, amplitude_m, t, x, v, force, p_gas, p_oil, friction):
        self.frequency_hz = frequency_hz
        self.amplitude_m = amplitude_m
        self.t, self.x, self.v = t, x, v
        self.force, self.p_gas, self.p_oil, self.friction = force, p_gas, p_oil, friction
        self.recorded = None  # (x, v, force, p_gas, p_oil) as written, noise included
        self.friction_from_signals = None  # the paper's reconstruction from the recorded signals

    @property
    def name(self) -> str:
        return f"{self.frequency_hz:g}Hz_{self.amplitude_m * 1000:g}mm"


def shaker_motion(t, frequency_hz, amplitude_m, ramp_periods=1.0):
    """The bench's command x = A r(t) sin(w t) and v = dx/dt (m, m/s) at times t (s)."""
    w = 2.0 * math.pi * frequency_hz
    tr = ramp_periods / frequency_hz
    t = np.asarray(t, dtype=float)
    if tr > 0:
        inside = t < tr
        r = np.where(inside, 0.5 * (1.0 - np.cos(math.pi * t / tr)), 1.0)
        dr = np.where(inside, 0.5 * math.pi / tr * np.sin(math.pi * t / tr), 0.0)
    else:
        r, dr = np.ones_like(t), np.zeros_like(t)
    return amplitude_m * r * np.sin(w * t), amplitude_m * (dr * np.sin(w * t) + r * w * np.cos(w * t))


def fmu_parameters(fmu_path, overrides=None) -> dict:
    """The FMU's parameter start values (name -> float/bool), with overrides applied.

    overrides: name -> value; an unknown name or a non-parameter raises BadInput with the
    closest names (through FMUUnit's own checks).
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    vals = {}
    for v in md.modelVariables:
        if v.causality in ("parameter", "calculatedParameter") and v.start is not None:
            vals[v.name] = (str(v.start).lower() == "true") if v.type == "Boolean" else float(v.start)
    for k, val in (overrides or {}).items():
        if k not in vals or k == "gas_precharge_volume":
            from cosim.connections import closest

            raise BadInput(f"--set {k}: the FMU has no settable parameter {k!r}; closest: {', '.join(closest(k, vals))}",
                           field=k)
        vals[k] = val
    return vals


def run_bench(fmu_path, runs, *, duration_s=None, sample_rate_hz=1000.0, parameters=None, ramp_periods=1.0):
    """Drive cylinder[1] of the FMU through each run (f Hz, A m); a fresh instance per run.

    duration_s: per run (default: the ramp plus three periods); parameters: FMU
    parameter overrides (name -> value). Returns a list of BenchRun (clean outputs).
    """
    from cosim.units.fmu import FMUUnit

    h = 1.0 / sample_rate_hz
    names_in = [f"{_CYL}.displacement", f"{_CYL}.velocity"]
    out = []
    for k, (f, a) in enumerate(runs):
        dur = duration_s if duration_s is not None else (ramp_periods + 3.0) / f
        n = int(round(dur * sample_rate_hz)) + 1
        t = np.arange(n) * h  # t = n h from the counter, never accumulated
        x, v = shaker_motion(t, f, a, ramp_periods)
        unit = FMUUnit(fmu_path, name=f"bench{k + 1}", parameters=dict(parameters or {}))
        rec = np.empty((n, len(_OUTPUTS)))
        try:
            unit.setup(0.0)
            unit.set({names_in[0]: float(x[0]), names_in[1]: float(v[0])})
            unit.initialize()
            setter = unit.make_setter(names_in)
            getter = unit.make_getter(list(_OUTPUTS))
            step = unit.make_stepper()
            for i in range(n):
                setter((float(x[i]), float(v[i])))
                rec[i] = getter()  # the outputs at t_i: the motion's own x and v
                if i + 1 < n:
                    # the step holds x_i + v (t - t_i): give it the secant slope so the
                    # hold ends at x_{i+1} (with v(t_i) held, the bristle state lags half a
                    # step: sigma0 v h / 2, ~25 N at 1 cm/s and 1 kHz)
                    setter((float(x[i]), float((x[i + 1] - x[i]) / h)))
                    step(t[i], h)
        finally:
            unit.terminate()
        out.append(BenchRun(f, a, t, x, v, *rec.T))
    return out


def stroke_end_jumps(t, x, v, force, frequency_hz, *, skip_s=0.0, offset_s=JUMP_OFFSET_S):
    """Force jumps at the stroke ends: F(t_r - d) - F(t_r + d) at each velocity reversal.

    Returns a list of dicts {time_s, end ('top' = compression end, 'bottom'), jump_n,
    speed_m_s (|v| at t_r - d)}; reversals within skip_s of the start or d of either end
    are left out. Positive jumps at the top: friction resisted compression, then extension.
    """
    h = t[1] - t[0]
    m = int(round(offset_s / h))
    sgn = np.sign(v)
    idx = np.nonzero((sgn[1:] != sgn[:-1]) & (sgn[1:] != 0))[0]
    res = []
    for i in idx:
        # the reversal between samples i and i+1: centre on the extreme of x
        c = i if abs(v[i]) < abs(v[i + 1]) else i + 1
        if t[c] < skip_s or c - m < 0 or c + m >= len(t):
            continue
        res.append({"time_s": float(t[c]), "end": "top" if x[c] > 0 else "bottom",
                    "jump_n": float(force[c - m] - force[c + m]), "speed_m_s": float(abs(v[c - m]))})
    return res


def friction_from_signals(force, p_gas, p_oil, a1, a2, p_atm):
    """Friction as the paper computes it from the bench's sensors (it cannot be measured):
    Ff = F - (p_gas - p_atm) A1 + (p_oil - p_atm) A2 (N; areas m2, pressures Pa abs)."""
    return force - (p_gas - p_atm) * a1 + (p_oil - p_atm) * a2


def write_bench_dataset(folder, runs, *, parameters, noise_scale=0.0, seed=0, sample_rate_hz=1000.0, ramp_periods=1.0):
    """Write runs in the bench data format; returns the experiment dict written.

    parameters: the FMU's parameter values (fmu_parameters); noise_scale: multiple of the
    bench's sensor noise added to the recorded signals (0: the FMU's clean outputs);
    seed: the noise's seed. experiment.yaml states the bench's sensor noise either way
    (what `cosim diagnose` assumes); its ``rig`` line says whether noise was added.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    p = parameters
    bore, rod, length = p["bore_diameter"], p["rod_diameter"], p["gas_chamber_length"]
    a1 = math.pi / 4 * bore**2
    noise = {k: v * noise_scale for k, v in SENSOR_NOISE.items()}
    rng = np.random.default_rng(seed)
    listed = []
    for k, r in enumerate(runs):
        name = f"run{k + 1:02d}_{r.name}.csv"
        n = len(r.t)
        rec = (r.x + rng.normal(0, noise["displacement_m"], n) if noise_scale else r.x,
               r.v + rng.normal(0, noise["velocity_m_s"], n) if noise_scale else r.v,
               r.force + rng.normal(0, noise["force_n"], n) if noise_scale else r.force,
               r.p_gas + rng.normal(0, noise["pressure_pa"], n) if noise_scale else r.p_gas,
               r.p_oil + rng.normal(0, noise["pressure_pa"], n) if noise_scale else r.p_oil)
        r.recorded = rec
        r.friction_from_signals = friction_from_signals(rec[2], rec[3], rec[4], a1, math.pi / 4 * (bore**2 - rod**2),
                                                        p["ambient_pressure"])
        np.savetxt(folder / name, np.column_stack([r.t, *rec]), delimiter=",", fmt="%.10g",
                   header="time_s,displacement_m,velocity_m_s,force_n,p_gas_pa,p_oil_pa", comments="")
        listed.append({"file": name, "recorded_order": k + 1,
                       "excitation": {"kind": "sine", "frequency_hz": r.frequency_hz, "amplitude_m": r.amplitude_m,
                                      "ramp_periods": ramp_periods}})
    heat = bool(p.get("gas_heat_transfer", False))
    exp = {
        "rig": (f"hydropneumatic FMU, {_CYL} on the bench kinematics (cosim bench); "
                + (f"sensor noise added: {noise_scale:g} x sensor_noise_std" if noise_scale else "no sensor noise added")
                + ("; gas_heat_transfer on, tau = %g s" % p["gas_thermal_time_constant"] if heat else "")),
        "cylinder": {"bore_m": bore, "rod_m": rod, "stroke_m": p["stroke"]},
        "gas": {"precharge_pressure_pa": p["gas_precharge_pressure"], "precharge_volume_m3": a1 * length,
                "polytropic_index": p["gas_polytropic_index"]},
        "oil": {"density_kg_m3": p["oil_density"], "dynamic_viscosity_pa_s": p["oil_viscosity"],
                "tank_pressure_pa": p["tank_pressure"]},
        "pipe": {"length_m": p["pipe_length"], "diameter_m": p["pipe_diameter"],
                 "loss_coefficient_inflow": p["pipe_loss_inflow"], "loss_coefficient_outflow": p["pipe_loss_outflow"]},
        "friction": {"sigma0_n_m": p["lugre_sigma0"], "sigma1_n_s_m": p["lugre_sigma1"], "sigma2_n_s_m": p["lugre_sigma2"],
                     "static_force_n": p["lugre_static_force"], "coulomb_force_n": p["lugre_coulomb_force"],
                     "stribeck_velocity_m_s": p["lugre_stribeck_velocity"]},
        "ambient_pressure_pa": p["ambient_pressure"],
        "sample_rate_hz": float(sample_rate_hz),
        "sensor_noise_std": dict(SENSOR_NOISE),
        "runs": listed,
    }
    (folder / "experiment.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    return exp


def bench_figures(folder, runs, *, skip_s=0.0) -> list[Path]:
    """The paper's Figs. 8 and 9 for the runs (PNG, matplotlib Agg); returns the paths.

    fig8_friction.png: friction force against velocity and against displacement, one
    column per run, both as the FMU reports it and as the paper computes it from the
    bench's signals, F - (p_gas - p_atm) A1 + (p_oil - p_atm) A2 (the rig cannot measure
    friction). fig9_force.png: (a) force-displacement and (b) force-velocity loops of
    all runs. skip_s: the ramp, left out of the loops.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    paths = []
    nr = len(runs)
    fig, axs = plt.subplots(2, nr, figsize=(3.6 * nr, 6.0), dpi=90, squeeze=False)
    for j, r in enumerate(runs):
        sel = r.t >= skip_s
        rec = r.recorded or (r.x, r.v, r.force, r.p_gas, r.p_oil)
        ff_signals = r.friction_from_signals
        for row, (xx, lab, scale) in enumerate(((r.v, "velocity (m/s)", 1.0), (r.x, "displacement (mm)", 1e3))):
            ax = axs[row, j]
            if ff_signals is not None:
                ax.plot(rec[1 - row][sel] * scale, ff_signals[sel], ".", ms=1, color="0.6", label="from the signals")
            ax.plot(xx[sel] * scale, r.friction[sel], "-", lw=1, color="C0", label="FMU friction_force")
            ax.set_xlabel(lab, fontsize=8)
            ax.set_ylabel("friction force (N)", fontsize=8)
            ax.set_title(f"({'abc'[j] if j < 3 else j}) {r.frequency_hz:g} Hz {r.amplitude_m * 1000:g} mm", fontsize=9)
            ax.grid(alpha=0.3)
            if j == 0 and row == 0:
                ax.legend(fontsize=7)
    paths.append(_save(plt, fig, "Fig. 8: friction force against velocity and displacement", folder / "fig8_friction.png"))

    fig, axs = plt.subplots(1, 2, figsize=(10, 4.2), dpi=90)
    for j, r in enumerate(runs):
        sel = r.t >= skip_s
        lab = f"{r.frequency_hz:g} Hz {r.amplitude_m * 1000:g} mm"
        axs[0].plot(r.x[sel] * 1e3, r.force[sel], lw=1, color=f"C{j}", label=lab)
        axs[1].plot(r.v[sel], r.force[sel], lw=1, color=f"C{j}", label=lab)
    axs[0].set_xlabel("displacement (mm)")
    axs[1].set_xlabel("velocity (m/s)")
    for ax, title in zip(axs, ("(a) force-displacement loop", "(b) force-velocity loop")):
        ax.set_ylabel("exerted force (N)")
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    paths.append(_save(plt, fig, "Fig. 9: exerted force of the cylinder (FMU)", folder / "fig9_force.png"))
    return paths


def _save(plt, fig, title, path):
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
