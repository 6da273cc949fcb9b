"""An independent bench-rig model and data-set writer: the truth the diagnosis is tested on.

Written separately from the diagnosis' rig model (cosim/diagnose/rig.py) and from the
FMU's physics (fmus/physics): it imports neither, only numpy, scipy and yaml, and makes
its own choices where the diagnosis' model makes others:

- continuous time: scipy's LSODA (``scipy.integrate.odeint``, stiff/non-stiff switching,
  rtol 1e-8) instead of a fixed 1 kHz step with exact-exponential and split updates;
- driven by the exact shaker motion x(t) = A r(t) sin(2 pi f t) and its derivatives (the
  diagnosis sees only the noisy sensors and an acceleration estimated from them);
- other state variables: the gas *pressure* obeys its ODE
  dp1/dt = p1 mu'/mu - k p1 V1'/V1 + (p_iso - p1)/tau (k = n, no exchange, for the
  polytropic gas; k = gamma with wall exchange, p_iso = mu p0 V0/V1), where the diagnosis
  evaluates p0 (V0/V1)^n or carries a temperature ratio; the compressible oil chamber's
  state is its *pressure* p2 (the diagnosis carries the oil amount and solves implicitly):
  dp2/dt = (V2' - q_in phi) phi / (V2 dphi/dp), phi(p) = 1 - (p - pt)/K + alpha pt/p;
  the pipe flow into the chamber inverts the pipe law by its own safeguarded Newton;
  the compliant mount has body position and velocity (y, u) as states;
- the paper's laws coded again here: LuGre (dz/dt = v - sigma0 |v| z/g(v), Stribeck g),
  the pipe loss (xi + lambda(Re) l/d) rho Vc^2/2, lambda = 80/Re or Blasius, blended over
  Re = 2000 +- 5 %, the load-cell force F = (p1 - pa) A1 - (p2 - pa) A2 + Ff.

Signs and units as the bench data format (../shared/docs/bench-data.md): SI, pressures
absolute, displacement, velocity and force compression positive, x = 0 at the pre-charge
volume. ``write_dataset`` adds white Gaussian sensor noise of the stated standard
deviations and writes experiment.yaml (nominal values only) plus one CSV per run.

Effect sizes (``draw_truth``) are what a real rig of this size shows: wall heat exchange
tau 0.2-5 s; entrained air 1-6 % by volume at tank pressure; gas leaking past the piston
seal losing 1-6 % of its mass over the five runs; a beam and load cell of 0.7-7 MN/m; the
oil inertance of a 0.4-0.8 m line (the pipe itself is 0.5 m); seal friction growing by
30-100 % of its value per pre-charge of extra gas pressure.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from scipy.integrate import odeint

__all__ = ["EFFECTS", "NOMINAL", "BENCH_RUNS", "Truth", "draw_truth", "simulate", "write_dataset", "shaker"]

EFFECTS = ("none", "gas_heat_transfer", "oil_compressibility", "seal_leakage", "mount_compliance",
           "fluid_inertia", "pressure_dependent_friction")

# the bench's nominal description (../shared/docs/bench-data.md), written out here on
# purpose: this module shares no code with the diagnosis (cosim/diagnose/synthetic.py
# holds the same values for the diagnosis' own quick tests)
NOMINAL = {
    "rig": "independent single-cylinder bench model (tests)",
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

# the bench's runs: (frequency Hz, amplitude m), 0.5 Hz at the paper's three strokes
BENCH_RUNS = ((0.5, 0.015), (0.5, 0.030), (0.5, 0.045), (2.0, 0.015), (4.0, 0.006))

GAMMA = 1.4            # nitrogen
OIL_BULK_PA = 1.5e9
CAVITATION_PA = 3000.0
MOUNT_MASS_KG = 10.0   # cylinder body on the beam
MOUNT_DAMPING = 1.5e4  # N s/m


class Truth(dict):
    """The true parameter values of one generated rig (names as the diagnosis reports them)
    plus ``effect``: which one effect is switched on ('none' for the paper's model)."""

    @property
    def effect(self) -> str:
        return self["effect"]


def draw_truth(seed: int, effect: str) -> Truth:
    """Random off-nominal rig (friction, pre-charge, index) with one effect of real size."""
    if effect not in EFFECTS:
        raise ValueError(f"unknown effect {effect!r}; valid: {', '.join(EFFECTS)}")
    rng = np.random.default_rng([seed, 104729])

    def logu(lo, hi):
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))

    t = Truth(
        effect=effect,
        gas_precharge_pressure_pa=801325.0 * rng.uniform(0.97, 1.03),
        polytropic_index=rng.uniform(1.25, 1.35),
        lugre_sigma0=5e6 * logu(0.5, 2.0),
        lugre_sigma1=30.0 * logu(0.5, 2.0),
        lugre_sigma2=0.8 * logu(0.5, 2.0),
        lugre_fs=400.0 * logu(0.7, 1.4),
        lugre_fc=100.0 * logu(0.7, 1.4),
        lugre_vs=0.02 * logu(0.6, 1.6),
    )
    if effect == "gas_heat_transfer":
        t["gas_thermal_time_constant_s"] = logu(0.2, 5.0)
    elif effect == "oil_compressibility":
        t["oil_gas_fraction"] = rng.uniform(0.01, 0.06)
    elif effect == "seal_leakage":
        t["seal_leak_rate_per_s"] = rng.uniform(2e-4, 1e-3)
    elif effect == "mount_compliance":
        t["mount_compliance_m_n"] = 1.0 / logu(7e5, 7e6)
    elif effect == "fluid_inertia":
        t["fluid_inertia_length_m"] = rng.uniform(0.4, 0.8)
    elif effect == "pressure_dependent_friction":
        t["friction_pressure_gain"] = rng.uniform(0.3, 1.0)
    return t


def shaker(t, frequency_hz, amplitude_m, ramp_periods=1.0):
    """Exact shaker motion: x = A r(t) sin(w t), r = (1 - cos(pi t/T))/2 over T, then 1.

    Returns (x m, v m/s, a m/s2) for scalar or array t (s).
    """
    w = 2.0 * math.pi * frequency_hz
    tr = ramp_periods / frequency_hz
    t = np.asarray(t, dtype=float)
    inside = t < tr
    k = math.pi / tr if tr > 0 else 0.0
    r = np.where(inside, 0.5 - 0.5 * np.cos(k * t), 1.0)
    r1 = np.where(inside, 0.5 * k * np.sin(k * t), 0.0)
    r2 = np.where(inside, 0.5 * k * k * np.cos(k * t), 0.0)
    sn, cs = np.sin(w * t), np.cos(w * t)
    x = amplitude_m * r * sn
    v = amplitude_m * (r1 * sn + w * r * cs)
    a = amplitude_m * (r2 * sn + 2.0 * w * r1 * cs - w * w * r * sn)
    return x, v, a


class _Rig:
    """Geometry and laws of the rig for one truth; ``rhs`` is the ODE right-hand side."""

    def __init__(self, truth: Truth, exp: dict):
        self.t = truth
        cyl, gas, oil, pipe = exp["cylinder"], exp["gas"], exp["oil"], exp["pipe"]
        self.a1 = math.pi * cyl["bore_m"] ** 2 / 4.0
        self.a2 = math.pi * (cyl["bore_m"] ** 2 - cyl["rod_m"] ** 2) / 4.0
        self.v0 = gas["precharge_volume_m3"]
        self.room = self.v0 / self.a1
        self.v2_0 = self.a2 * (cyl["stroke_m"] - self.room)
        self.stroke = cyl["stroke_m"]
        self.p0 = truth["gas_precharge_pressure_pa"]
        self.pa = exp["ambient_pressure_pa"]
        self.pt = oil["tank_pressure_pa"]
        self.rho = oil["density_kg_m3"]
        self.mu_oil = oil["dynamic_viscosity_pa_s"]
        self.d = pipe["diameter_m"]
        self.length = pipe["length_m"]
        self.ac = math.pi * self.d ** 2 / 4.0
        self.xi_out = pipe["loss_coefficient_outflow"]
        self.xi_in = pipe["loss_coefficient_inflow"]
        e = truth.effect
        self.heat = e == "gas_heat_transfer"
        self.comp = e == "oil_compressibility"
        self.leak = e == "seal_leakage"
        self.mount = e == "mount_compliance"
        self.inert = e == "fluid_inertia"
        self.pfric = e == "pressure_dependent_friction"
        self.k_mount = 1.0 / truth["mount_compliance_m_n"] if self.mount else 0.0
        self.f_ref = (self.p0 - self.pa) * self.a1

    # -- laws -------------------------------------------------------------------------
    def _lam(self, re):
        """Darcy factor: 80/Re laminar, Blasius turbulent, smoothstep over 2000 +- 5 %."""
        re = max(re, 1e-12)
        lo, hi = 1900.0, 2100.0
        if re <= lo:
            return 80.0 / re
        if re >= hi:
            return 0.3164 / re ** 0.25
        s = (re - lo) / (hi - lo)
        w = s * s * (3.0 - 2.0 * s)
        return (1.0 - w) * 80.0 / re + w * 0.3164 / re ** 0.25

    def pipe_dp(self, q, xi):
        """Pressure lost by |q| (m3/s) through the pipe with local loss xi (Pa, >= 0)."""
        vc = abs(q) / self.ac
        re = self.rho * vc * self.d / self.mu_oil
        return (xi + self._lam(re) * self.length / self.d) * 0.5 * self.rho * vc * vc

    def pipe_q(self, dp, xi):
        """Flow (m3/s, >= 0) the pipe passes for a pressure drop dp >= 0: Newton on the
        mean velocity, bracketed, from the laminar root."""
        if dp <= 0.0:
            return 0.0
        b = 40.0 * self.mu_oil * self.length / self.d ** 2  # laminar: dp = (xi rho/2) V^2 + b V
        a = 0.5 * self.rho * xi
        vc = 2.0 * dp / (b + math.sqrt(b * b + 4.0 * a * dp))
        lo, hi = 0.0, math.inf
        for _ in range(100):
            f = self.pipe_dp(vc * self.ac, xi) - dp
            if abs(f) <= 1e-12 * dp:
                break
            if f > 0:
                hi = vc
            else:
                lo = vc
            h = 1e-7 * (vc + 1e-6)
            df = (self.pipe_dp((vc + h) * self.ac, xi) - f - dp) / h
            new = vc - f / df if df > 0 else math.nan
            if not (lo < new < hi):
                new = 0.5 * (lo + hi) if hi < math.inf else 2.0 * vc + 1e-9
            vc = new
        return vc * self.ac

    def stribeck(self, v, p1):
        t = self.t
        g = t["lugre_fc"] + (t["lugre_fs"] - t["lugre_fc"]) * math.exp(-(v / t["lugre_vs"]) ** 2)
        if self.pfric:
            g *= max(0.05, 1.0 + t["friction_pressure_gain"] * (p1 - self.p0) / self.p0)
        return g

    def phi(self, p):
        """Volume of the oil-air mixture per unit oil amount at pressure p, and d/dp."""
        al = self.t["oil_gas_fraction"]
        return 1.0 - (p - self.pt) / OIL_BULK_PA + al * self.pt / p, -1.0 / OIL_BULK_PA - al * self.pt / (p * p)

    # -- the model ----------------------------------------------------------------------
    def unpack(self, y):
        """State vector -> named values (z, p1, p2, ym, um, mu); absent states at rest."""
        i = 2
        p2 = um = ym = None
        mu = 1.0
        if self.comp:
            p2 = y[i]
            i += 1
        if self.mount:
            ym, um = y[i], y[i + 1]
            i += 2
        if self.leak:
            mu = y[i]
        return y[0], y[1], p2, ym, um, mu

    def evaluate(self, t, y, motion):
        """(derivatives, load-cell force, p1, p2) at time t for state y."""
        t_ = self.t
        x, v, a = motion(t)
        z, p1, p2s, ym, um, mu = self.unpack(y)
        xr, vr = x, v
        if self.mount:
            xr, vr = x - ym, v - um
        vol = self.v0 - self.a1 * xr
        dvol = -self.a1 * vr
        if not (0.02 * self.v0 < vol and -(self.stroke - self.room) < xr):
            raise RuntimeError(f"the piston left the free stroke at t = {t:.4g} s (x = {xr:.4g} m)")
        # oil chamber
        if self.comp:
            p2 = p2s
            phi, dphi = self.phi(p2)
            q_in = self.pipe_q(self.pt - p2, self.xi_in) if p2 < self.pt else -self.pipe_q(p2 - self.pt, self.xi_out)
            v2 = self.v2_0 + self.a2 * xr
            dp2 = (self.a2 * vr - q_in * phi) * phi / (v2 * dphi)
            if p2 <= CAVITATION_PA and dp2 < 0.0:
                dp2 = 0.0
        else:
            q_out = -self.a2 * vr  # the annulus grows on compression: oil flows in
            loss = self.pipe_dp(q_out, self.xi_out if q_out >= 0 else self.xi_in)
            p2 = self.pt + (loss if q_out >= 0 else -loss)
            if self.inert:
                p2 -= self.rho * t_["fluid_inertia_length_m"] / self.ac * self.a2 * a
            p2 = max(p2, CAVITATION_PA)
            dp2 = None
        # seal leak (gas mass ratio)
        dmu = -t_["seal_leak_rate_per_s"] * (p1 - p2) / (self.p0 - self.pt) if self.leak else 0.0
        # gas pressure ODE
        if self.heat:
            p_iso = mu * self.p0 * self.v0 / vol
            dp1 = p1 * dmu / mu - GAMMA * p1 * dvol / vol + (p_iso - p1) / t_["gas_thermal_time_constant_s"]
        else:
            dp1 = p1 * dmu / mu - t_["polytropic_index"] * p1 * dvol / vol
        # friction
        g = self.stribeck(vr, p1)
        dz = vr - t_["lugre_sigma0"] * abs(vr) * z / g
        ff = t_["lugre_sigma0"] * z + t_["lugre_sigma1"] * dz + t_["lugre_sigma2"] * vr
        f_cyl = (p1 - self.pa) * self.a1 - (p2 - self.pa) * self.a2 + ff
        der = [dz, dp1]
        if self.comp:
            der.append(dp2)
        if self.mount:
            du = (f_cyl - self.f_ref - self.k_mount * ym - MOUNT_DAMPING * um) / MOUNT_MASS_KG
            der += [um, du]
            force = self.f_ref + self.k_mount * ym + MOUNT_DAMPING * um
        else:
            force = f_cyl
        if self.leak:
            der.append(dmu)
        return der, force, p1, p2

    def initial(self, mu0):
        y = [0.0, mu0 * self.p0]
        if self.comp:
            y.append(self.pt)
        if self.mount:
            y += [0.0, 0.0]
        if self.leak:
            y.append(mu0)
        return np.array(y)

    def atol(self):
        a = [1e-11, 1e-3]
        if self.comp:
            a.append(1e-3)
        if self.mount:
            a += [1e-11, 1e-9]
        if self.leak:
            a.append(1e-11)
        return np.array(a)


def _shaker_scalar(t, w, amp, tr):
    """shaker() for one time (math, not numpy: LSODA calls it ~20k times per run)."""
    sn, cs = math.sin(w * t), math.cos(w * t)
    if t < tr:
        k = math.pi / tr
        r, r1, r2 = 0.5 - 0.5 * math.cos(k * t), 0.5 * k * math.sin(k * t), 0.5 * k * k * math.cos(k * t)
    else:
        r, r1, r2 = 1.0, 0.0, 0.0
    return amp * r * sn, amp * (r1 * sn + w * r * cs), amp * (r2 * sn + 2.0 * w * r1 * cs - w * w * r * sn)


def simulate(truth: Truth, t, frequency_hz, amplitude_m, ramp_periods=1.0, exp=None, mu0=1.0):
    """Simulate one run at the sample times t (s) with LSODA.

    Returns (x, v, force N, p_gas Pa, p_oil Pa, gas mass ratio at the end); x, v the exact
    shaker motion at t (no noise).
    """
    rig = _Rig(truth, exp or NOMINAL)

    w, tr = 2.0 * math.pi * frequency_hz, ramp_periods / frequency_hz

    def motion(tt):
        return _shaker_scalar(tt, w, amplitude_m, tr)

    def rhs(tt, y):
        return rig.evaluate(tt, y, motion)[0]

    ys, info = odeint(rhs, rig.initial(mu0), t, tfirst=True, rtol=1e-8, atol=rig.atol(), hmax=1e-3,
                      mxstep=200000, full_output=True)
    if info["message"] != "Integration successful.":
        raise RuntimeError(f"LSODA: {info['message']}")
    out = np.array([rig.evaluate(tt, y, motion)[1:] for tt, y in zip(t, ys)])
    x, v, _ = shaker(t, frequency_hz, amplitude_m, ramp_periods)
    mu_end = rig.unpack(ys[-1])[5]
    return x, v, out[:, 0], out[:, 1], out[:, 2], mu_end


def write_dataset(folder, truth: Truth, *, seed: int, runs=BENCH_RUNS, duration_s=12.0, noise_scale=1.0):
    """Write a bench data set (experiment.yaml with nominal values + one CSV per run).

    truth: from draw_truth; seed: the sensor noise's seed; runs: (f Hz, A m) pairs in
    recorded order (the gas mass carries from run to run); duration_s per run.
    Returns the folder's Path.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    exp = {k: (dict(v) if isinstance(v, dict) else v) for k, v in NOMINAL.items()}
    noise = {k: v * noise_scale for k, v in exp["sensor_noise_std"].items()}
    exp["sensor_noise_std"] = noise
    rate = exp["sample_rate_hz"]
    n = int(round(duration_s * rate)) + 1
    t = np.arange(n) / rate
    rng = np.random.default_rng([seed, 7])
    mu = 1.0
    listed = []
    for k, (fr, amp) in enumerate(runs):
        name = f"run{k + 1:02d}_{fr:g}Hz_{amp * 1000:g}mm.csv"
        x, v, f, p1, p2, mu = simulate(truth, t, fr, amp, 1.0, exp, mu)
        cols = np.column_stack([
            t,
            x + rng.normal(0, noise["displacement_m"], n),
            v + rng.normal(0, noise["velocity_m_s"], n),
            f + rng.normal(0, noise["force_n"], n),
            p1 + rng.normal(0, noise["pressure_pa"], n),
            p2 + rng.normal(0, noise["pressure_pa"], n),
        ])
        np.savetxt(folder / name, cols, delimiter=",", fmt="%.10g",
                   header="time_s,displacement_m,velocity_m_s,force_n,p_gas_pa,p_oil_pa", comments="")
        listed.append({"file": name, "recorded_order": k + 1,
                       "excitation": {"kind": "sine", "frequency_hz": fr, "amplitude_m": amp, "ramp_periods": 1}})
    exp["runs"] = listed
    (folder / "experiment.yaml").write_text(yaml.safe_dump(exp, sort_keys=False))
    return folder
