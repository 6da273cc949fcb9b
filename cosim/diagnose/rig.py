"""Single-cylinder bench-rig model: the paper's cylinder plus switchable extensions.

Topology (paper section 4): the cylinder top is fixed to a beam through a load cell; the
shaker drives the rod with the measured displacement/velocity. Chamber 1 (gas, full bore
A1) above the piston; chamber 2 (oil, annulus A2) below the piston head, connected by the
damping pipe to a tank at ``tank_pressure_pa``.

Frames, signs, units: SI, pressures absolute. ``x`` rod displacement, compression
positive (gas volume V1 = V0 - A1 x falls), x = 0 at the pre-charge volume, v = dx/dt.
Compression enlarges the annulus, so it draws oil *into* chamber 2 (inflow A2 v): the
pipe flow from chamber to tank is q = -A2 v and p2 = p_tank + dp_pipe(q) < p_tank.
Load-cell force, compression positive:
    F = (p1 - p_atm) A1 - (p2 - p_atm) A2 + Ff + F_stop.

Baseline = the paper's model, built from ``fmus.physics.components`` (the same laws the
FMU uses): polytropic gas, the paper's pipe loss law, LuGre friction (exact exponential
bristle update), stiff damped end stops. Oil: the *incompressible limit* of the FMU's
compressible chamber node. With K = 1.5e9 Pa, the chamber's capacitance V2/K ~ 6e-14 m3/Pa
against the pipe's resistance ~1e8 Pa s/m3 gives a time constant of microseconds, three
orders below the 1 ms sample step, so p2 = p_tank + dp_pipe(-A2 v) is what the implicit
compressible node converges to within each sample. Cavitation: p2 is clamped at
``cavitation_pressure_pa``.

Extensions (each relaxes one assumption of the paper's model; flag + own parameters):
- gas_heat_transfer: gas energy balance with wall exchange instead of the fixed index:
  dT/dt = -(gamma - 1) T dV1/dt / V1 + (T_w - T)/tau_th, p1 = p0 (m/m0) (V0/V1) T/T_w.
  Parameters gas_heat_capacity_ratio (gamma), gas_thermal_time_constant_s (tau_th).
  Replaces polytropic_index.
- oil_compressibility: chamber 2 holds oil with entrained gas (volume fraction alpha at
  tank pressure, isothermal bubbles): mixture volume of an oil amount s at pressure p is
  s [1 - (p - p_t)/K + alpha p_t / p]; ds/dt = pipe flow in; implicit Euler per step.
  Parameter oil_gas_fraction (alpha, -); uses oil_bulk_modulus_pa, oil_chamber_volume_m3.
- seal_leakage: gas leaks past the piston seal: d(m/m0)/dt = -lambda (p1 - p2)/(p0 - p_t);
  the gas mass is carried from run to run in recorded order. Parameter seal_leak_rate_per_s.
- mount_compliance: the beam/load cell yields: the cylinder body (mass m) moves by y on a
  spring k = 1/c with damping 2 zeta sqrt(k m): m y'' = F - F_ref - k y - c_d y', the
  cylinder sees x_rel = x - y, v_rel = v - y', the load cell reads F_ref + k y + c_d y'
  (F_ref = (p0 - p_atm) A1: the rig is zeroed at rest). A massless compliance with
  Stribeck friction is ill-posed (negative damping, several roots), hence the mass; a
  mount damping below the Stribeck drop's slope makes the body chatter (stick-slip),
  hence c_d = 1.5e4 N s/m (assumed). Implicit Euler. Parameters mount_compliance_m_n (c),
  mount_mass_kg, mount_damping_n_s_m.
- fluid_inertia: oil mass in the pipe: p2 -= rho l_I / Ac * d(A2 v)/dt. Parameter
  fluid_inertia_length_m (l_I; the pipe's own length is the physical estimate).
- pressure_dependent_friction: seal normal force grows with gas pressure: Fc and Fs are
  scaled by max(0.05, 1 + beta (p1 - p0)/p0). Parameter friction_pressure_gain (beta, -).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

from fmus.physics.components import (
    end_stop_force,
    gas_pressure,
    lugre_force,
    lugre_z_update,
    pipe_pressure_drop,
)

__all__ = [
    "EXTENSIONS",
    "EXTENSION_PARAMETERS",
    "PARAM_NAMES",
    "RigParameters",
    "rig_parameters_from_experiment",
    "simulate_run",
    "simulate_runs",
]

EXTENSIONS = (
    "gas_heat_transfer",
    "oil_compressibility",
    "seal_leakage",
    "mount_compliance",
    "fluid_inertia",
    "pressure_dependent_friction",
)

# parameters each extension adds (fitted together with the baseline's)
EXTENSION_PARAMETERS = {
    "gas_heat_transfer": ("gas_thermal_time_constant_s",),
    "oil_compressibility": ("oil_gas_fraction",),
    "seal_leakage": ("seal_leak_rate_per_s",),
    "mount_compliance": ("mount_compliance_m_n",),
    "fluid_inertia": ("fluid_inertia_length_m",),
    "pressure_dependent_friction": ("friction_pressure_gain",),
}


class RigParameters(BaseModel):
    """Every parameter of the rig model (SI); defaults are the bench's nominal values."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    bore_area_m2: float = Field(default=math.pi / 4 * 0.060**2, gt=0, description="A1, gas side (full bore)")
    annulus_area_m2: float = Field(default=math.pi / 4 * (0.060**2 - 0.050**2), gt=0, description="A2, oil side")
    ambient_pressure_pa: float = 101325.0
    tank_pressure_pa: float = 101325.0
    gas_precharge_pressure_pa: float = Field(default=801325.0, gt=0, description="p0 at x = 0, absolute")
    gas_precharge_volume_m3: float = Field(default=2.64e-4, gt=0)
    polytropic_index: float = Field(default=1.3, gt=0)
    oil_density_kg_m3: float = 870.0
    oil_viscosity_pa_s: float = Field(default=0.0087, description="dynamic viscosity")
    pipe_diameter_m: float = 0.0075
    pipe_length_m: float = 0.5
    pipe_xi_outflow: float = Field(default=1.0, description="local loss, flow out of the chamber")
    pipe_xi_inflow: float = Field(default=0.5, description="local loss, flow into the chamber")
    pipe_re_crit: float = 2000.0
    pipe_re_blend: float = Field(default=0.05, description="blend half-width, fraction of re_crit")
    lugre_sigma0: float = Field(default=5.0e6, gt=0, description="N/m")
    lugre_sigma1: float = Field(default=30.0, ge=0, description="N s/m")
    lugre_sigma2: float = Field(default=0.8, ge=0, description="N s/m")
    lugre_fs: float = Field(default=400.0, ge=0, description="static force, N")
    lugre_fc: float = Field(default=100.0, ge=0, description="Coulomb force, N")
    lugre_vs: float = Field(default=0.02, gt=0, description="Stribeck velocity, m/s")
    stop_top_m: float = Field(default=2.64e-4 / (math.pi / 4 * 0.060**2), description="compression room L = V0/A1")
    stop_bottom_m: float = Field(default=-(0.155 - 2.64e-4 / (math.pi / 4 * 0.060**2)), description="-(stroke - L)")
    stop_stiffness_n_m: float = 1.0e8
    stop_damping_n_s_m: float = 1.0e4
    oil_chamber_volume_m3: float = Field(default=(math.pi / 4 * (0.060**2 - 0.050**2)) * (0.155 - 0.0934), description="annulus volume at x = 0")
    oil_bulk_modulus_pa: float = 1.5e9
    cavitation_pressure_pa: float = 3000.0
    gas_heat_capacity_ratio: float = 1.4
    gas_thermal_time_constant_s: float = Field(default=1.0, gt=0)
    oil_gas_fraction: float = Field(default=0.0, ge=0)
    seal_leak_rate_per_s: float = Field(default=0.0, ge=0)
    mount_compliance_m_n: float = Field(default=0.0, ge=0)
    fluid_inertia_length_m: float = Field(default=0.0, ge=0)
    friction_pressure_gain: float = Field(default=0.0)
    mount_mass_kg: float = Field(default=10.0, gt=0, description="cylinder body mass moving on the mount")
    mount_damping_n_s_m: float = Field(default=1.5e4, ge=0, description=(
        "mount damping (assumed, not measured): it must exceed the steepest Stribeck drop "
        "(Fs - Fc) sqrt(2/e) / vs ~ 1.3e4 N s/m, else the body chatters in stick-slip"))

    def vector(self) -> np.ndarray:
        """The parameters as the kernel's float64 vector, in PARAM_NAMES order."""
        return np.array([getattr(self, n) for n in PARAM_NAMES], dtype=np.float64)


PARAM_NAMES = tuple(RigParameters.model_fields)
_I = {n: i for i, n in enumerate(PARAM_NAMES)}
(P_A1, P_A2, P_ATM, P_TANK, P_P0, P_V0, P_N, P_RHO, P_MU, P_D, P_L, P_XIO, P_XII, P_REC, P_REB,
 P_S0, P_S1, P_S2, P_FS, P_FC, P_VS, P_XTOP, P_XBOT, P_KST, P_CST, P_V2, P_K, P_PCAV, P_GAM,
 P_TAU, P_ALPHA, P_LEAK, P_CM, P_LI, P_BETA, P_MM, P_CMD) = range(len(PARAM_NAMES))
assert PARAM_NAMES[P_BETA] == "friction_pressure_gain" and PARAM_NAMES[P_LI] == "fluid_inertia_length_m"


def rig_parameters_from_experiment(exp) -> RigParameters:
    """Nominal rig parameters from a parsed experiment.yaml (cosim.diagnose.dataset.Experiment)."""
    a1 = math.pi / 4 * exp.cylinder.bore_m**2
    a2 = math.pi / 4 * (exp.cylinder.bore_m**2 - exp.cylinder.rod_m**2)
    room = exp.gas.precharge_volume_m3 / a1
    return RigParameters(
        bore_area_m2=a1, annulus_area_m2=a2,
        ambient_pressure_pa=exp.ambient_pressure_pa, tank_pressure_pa=exp.oil.tank_pressure_pa,
        gas_precharge_pressure_pa=exp.gas.precharge_pressure_pa,
        gas_precharge_volume_m3=exp.gas.precharge_volume_m3,
        polytropic_index=exp.gas.polytropic_index,
        oil_density_kg_m3=exp.oil.density_kg_m3, oil_viscosity_pa_s=exp.oil.dynamic_viscosity_pa_s,
        pipe_diameter_m=exp.pipe.diameter_m, pipe_length_m=exp.pipe.length_m,
        pipe_xi_outflow=exp.pipe.loss_coefficient_outflow, pipe_xi_inflow=exp.pipe.loss_coefficient_inflow,
        lugre_sigma0=exp.friction.sigma0_n_m, lugre_sigma1=exp.friction.sigma1_n_s_m,
        lugre_sigma2=exp.friction.sigma2_n_s_m, lugre_fs=exp.friction.static_force_n,
        lugre_fc=exp.friction.coulomb_force_n, lugre_vs=exp.friction.stribeck_velocity_m_s,
        stop_top_m=room, stop_bottom_m=-(exp.cylinder.stroke_m - room),
        oil_chamber_volume_m3=a2 * max(exp.cylinder.stroke_m - room, 0.01),
    )


@njit(cache=True)
def _mixture_phi(p, pt, bulk, alpha):
    """Mixture volume per unit oil amount at pressure p, and its derivative in p."""
    phi = 1.0 - (p - pt) / bulk + alpha * pt / p
    dphi = -1.0 / bulk - alpha * pt / (p * p)
    return phi, dphi


@njit(cache=True)
def _oil_pressure_compressible(s_old, vol, v_rel, h, th):
    """Implicit-Euler step of the compressible oil chamber; returns (p2, s_new).

    Unknown: the pipe inflow q (tank -> chamber) over the step; p2 = p_t - dp_pipe(q) and
    (s_old + h q) phi(p2) = vol, the chamber's geometric volume (m3). The residual grows
    monotonically with q.
    """
    pt = th[P_TANK]
    q = th[P_A2] * v_rel  # the incompressible flow: the root when the mixture is stiff
    lo = -math.inf
    hi = math.inf
    p = pt
    for _ in range(60):
        dp, ddp = pipe_pressure_drop(q, th[P_RHO], th[P_MU], th[P_D], th[P_L], th[P_XII], th[P_XIO],
                                     th[P_REC], th[P_REB])
        p = pt - dp
        dpdq = -ddp
        if p < th[P_PCAV]:
            p = th[P_PCAV]
            dpdq = 0.0
        phi, dphi = _mixture_phi(p, pt, th[P_K], th[P_ALPHA])
        s = s_old + h * q
        f = s * phi - vol
        if f > 0.0:
            hi = q
        else:
            lo = q
        df = h * phi + s * dphi * dpdq
        new = q - f / df if df > 0.0 else math.nan
        if not (lo < new < hi):
            if lo > -math.inf and hi < math.inf:
                new = 0.5 * (lo + hi)
            elif lo > -math.inf:
                new = lo + 2.0 * abs(lo) + 1e-9
            else:
                new = hi - 2.0 * abs(hi) - 1e-9
        if abs(new - q) < 1e-10 * (abs(q) + 1e-7):
            q = new
            break
        q = new
    dp, ddp = pipe_pressure_drop(q, th[P_RHO], th[P_MU], th[P_D], th[P_L], th[P_XII], th[P_XIO],
                                 th[P_REC], th[P_REB])
    p = pt - dp
    if p < th[P_PCAV]:
        p = th[P_PCAV]
    return p, s_old + h * q


@njit(cache=True)
def _point(x_rel, v_rel, v_prev, acc, h, z_old, temp_old, vg_old, mass, s_old, th, fl):
    """Evaluate the cylinder at one sample from the previous states (pure: no commit).

    v_prev: the relative velocity at the previous sample; the bristle update uses the
    step's mean velocity (second order: with the end velocity the stick-phase bristle
    lags half a step, sigma0 v h / 2, tens of newtons at 1 kHz).
    Returns (F, p1, p2, z_new, temp_new, vg_new, s_new).
    """
    a1 = th[P_A1]
    a2 = th[P_A2]
    p0 = th[P_P0]
    v0 = th[P_V0]
    # gas
    vg = v0 - a1 * x_rel
    vmin = 0.02 * v0
    if vg < vmin:
        vg = vmin
    if fl[0] != 0:
        temp = temp_old * (vg_old / vg) ** (th[P_GAM] - 1.0)
        temp = 1.0 + (temp - 1.0) * math.exp(-h / th[P_TAU])
        p1 = p0 * mass * (v0 / vg) * temp
    else:
        temp = 1.0
        p1, _ = gas_pressure(x_rel, p0 * mass, v0, a1, th[P_N], vmin)
    # oil: s_old = (oil amount m3 at tank pressure, chamber volume m3)
    s_new = s_old
    if fl[1] != 0:
        # the chamber volume follows the measured velocity, not the displacement: the
        # displacement sensor's noise, differenced per step, would be a flow noise 30x
        # larger than the velocity sensor's
        vol = s_old[1] + th[P_A2] * h * v_rel
        p2, s_oil = _oil_pressure_compressible(s_old[0], vol, v_rel, h, th)
        s_new = (s_oil, vol)
    else:
        dp, _ = pipe_pressure_drop(-a2 * v_rel, th[P_RHO], th[P_MU], th[P_D], th[P_L],
                                   th[P_XIO], th[P_XII], th[P_REC], th[P_REB])
        p2 = th[P_TANK] + dp
        if fl[4] != 0:
            ac = 0.25 * math.pi * th[P_D] * th[P_D]
            p2 -= th[P_RHO] * th[P_LI] / ac * a2 * acc
        if p2 < th[P_PCAV]:
            p2 = th[P_PCAV]
    # friction
    fc = th[P_FC]
    fs = th[P_FS]
    if fl[5] != 0:
        scale = 1.0 + th[P_BETA] * (p1 - p0) / p0
        if scale < 0.05:
            scale = 0.05
        fc *= scale
        fs *= scale
    nz = fl[LUGRE_SUBSTEPS_SLOT]
    if nz <= 1:
        z = lugre_z_update(z_old, 0.5 * (v_rel + v_prev), h, th[P_S0], fc, fs, th[P_VS])
    else:
        # the velocity varies linearly over the sample step: nz exact updates at the
        # sub-steps' mean velocities (the bristle state is the stiff, fast part)
        z = z_old
        for j in range(nz):
            z = lugre_z_update(z, v_prev + (v_rel - v_prev) * (j + 0.5) / nz, h / nz, th[P_S0], fc, fs, th[P_VS])
    ff = lugre_force(z, v_rel, th[P_S0], th[P_S1], th[P_S2], fc, fs, th[P_VS])
    fstop, _ = end_stop_force(x_rel, v_rel, th[P_XTOP], th[P_XBOT], th[P_KST], th[P_CST])
    patm = th[P_ATM]
    f = (p1 - patm) * a1 - (p2 - patm) * a2 + ff + fstop
    return f, p1, p2, z, temp, vg, s_new


@njit(cache=True)
def _mount_residual(u, u_old, y_old, x, v, v_prev, acc, h, z, temp, vg, mass, s, th, fl, k_m, c_m, m_m, f_ref):
    y = y_old + h * u
    f = _point(x - y, v - u, v_prev, acc, h, z, temp, vg, mass, s, th, fl)[0]
    return m_m * (u - u_old) / h + k_m * y + c_m * u + f_ref - f


@njit(cache=True)
def _simulate(x, v, a, h, th, fl, mass0, out_f, out_p1, out_p2):
    """Run the model over one run's samples; returns the gas mass ratio at the end."""
    n = x.shape[0]
    z = 0.0
    temp = 1.0
    mass = mass0
    cm = th[P_CM] if fl[3] != 0 else 0.0
    f_ref = (th[P_P0] - th[P_ATM]) * th[P_A1]
    vg = max(th[P_V0] - th[P_A1] * x[0], 0.02 * th[P_V0])
    phi0, _ = _mixture_phi(th[P_TANK], th[P_TANK], th[P_K], th[P_ALPHA])
    s = (th[P_V2] / phi0, th[P_V2])
    y_m = 0.0
    u_m = 0.0
    vr_prev = v[0]
    k_m = 1.0 / cm if cm > 0.0 else 0.0
    m_m = th[P_MM]
    c_m = th[P_CMD]
    p0 = th[P_P0]
    denom = p0 - th[P_TANK]
    for k in range(n):
        if cm > 0.0:
            # cylinder body on the beam: m du/dt = F - F_ref - k y - c u, y' = u; implicit
            # Euler in u solved by a bracketed secant (Illinois); the load cell reads
            # F_ref + k y + c u.
            ua = u_m
            ga = _mount_residual(ua, u_m, y_m, x[k], v[k], vr_prev, a[k], h, z, temp, vg, mass, s, th, fl,
                                 k_m, c_m, m_m, f_ref)
            ub = ua - ga / (m_m / h + k_m * h + c_m)
            gb = _mount_residual(ub, u_m, y_m, x[k], v[k], vr_prev, a[k], h, z, temp, vg, mass, s, th, fl,
                                 k_m, c_m, m_m, f_ref)
            side = 0
            for _ in range(60):
                if gb == 0.0 or abs(ub - ua) < 1e-12:
                    break
                uc = ub - gb * (ub - ua) / (gb - ga)
                gc = _mount_residual(uc, u_m, y_m, x[k], v[k], vr_prev, a[k], h, z, temp, vg, mass, s, th, fl,
                                     k_m, c_m, m_m, f_ref)
                if gc * gb < 0.0:
                    ua, ga = ub, gb
                    side = 0
                else:
                    # Illinois: halve the retained end's residual to avoid stalling
                    ga *= 0.5 if side == 1 else 1.0
                    side = 1
                ub, gb = uc, gc
                if abs(gb) < 1e-7:
                    break
            u_m = ub
            y_m = y_m + h * u_m
            res = _point(x[k] - y_m, v[k] - u_m, vr_prev, a[k], h, z, temp, vg, mass, s, th, fl)
        else:
            res = _point(x[k], v[k], vr_prev, a[k], h, z, temp, vg, mass, s, th, fl)
        f, p1, p2, z, temp, vg, s = res
        vr_prev = v[k] - u_m
        if cm > 0.0:
            f = f_ref + k_m * y_m + c_m * u_m
        out_f[k] = f
        out_p1[k] = p1
        out_p2[k] = p2
        if fl[2] != 0:
            mass -= h * th[P_LEAK] * (p1 - p2) / denom
            if mass < 0.05:
                mass = 0.05
    return mass


LUGRE_SUBSTEPS_SLOT = len(EXTENSIONS)  # flags slot after the extensions' on/off flags
# two bristle updates per sample: at one, the 1 kHz step's error biased sigma1 three-fold
# against the LSODA reference (tests/cosim/diagnose/independent_rig.py); two remove it
# (four change nothing more) for ~1.3x the cost of a model run
LUGRE_SUBSTEPS = 2


def _flags(extensions, lugre_substeps=LUGRE_SUBSTEPS) -> np.ndarray:
    ext = tuple(extensions or ())
    for e in ext:
        if e not in EXTENSIONS:
            raise ValueError(f"unknown extension {e!r}; valid: {', '.join(EXTENSIONS)}")
    if "oil_compressibility" in ext and "fluid_inertia" in ext:
        raise ValueError("oil_compressibility and fluid_inertia cannot be combined in this rig model")
    return np.array([1 if e in ext else 0 for e in EXTENSIONS] + [int(lugre_substeps)], dtype=np.int64)


def simulate_run(x, v, a, h, params, extensions=(), mass0=1.0):
    """Simulate one run driven by the shaker's x (m), v (m/s), a (m/s2) at step h (s).

    params: RigParameters or its vector; extensions: names from EXTENSIONS switched on;
    mass0: gas mass at the start relative to the pre-charge mass (seal_leakage carries it).
    Returns (force N, p_gas Pa, p_oil Pa, gas mass ratio at the end).
    """
    th = params.vector() if isinstance(params, RigParameters) else np.asarray(params, dtype=np.float64)
    n = len(x)
    out = np.empty((3, n))
    m = _simulate(np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(v, dtype=np.float64),
                  np.ascontiguousarray(a, dtype=np.float64), float(h), th, _flags(extensions), float(mass0),
                  out[0], out[1], out[2])
    return out[0], out[1], out[2], m


def _upsample(y, k):
    """Linear interpolation of samples y onto k sub-intervals per sample interval."""
    n = len(y)
    fine = np.interp(np.arange((n - 1) * k + 1) / k, np.arange(n), y)
    return np.ascontiguousarray(fine)


def simulate_runs(runs, h, params, extensions=(), substeps=1):
    """Simulate runs (objects with x, v, a, in recorded order), carrying the gas mass.

    substeps: model steps per sample (> 1: the sampled inputs interpolated linearly, the
    outputs taken at the samples; the numerical error of the 1-sample step shrinks, for
    estimating it). Returns a list of (force, p_gas, p_oil) arrays, one per run.
    """
    th = params.vector() if isinstance(params, RigParameters) else np.asarray(params, dtype=np.float64)
    fl = _flags(extensions)
    mass = 1.0
    outs = []
    k = int(substeps)
    for r in runs:
        if k == 1:
            out = np.empty((3, len(r.x)))
            mass = _simulate(r.x, r.v, r.a, float(h), th, fl, mass, out[0], out[1], out[2])
        else:
            fine = np.empty((3, (len(r.x) - 1) * k + 1))
            mass = _simulate(_upsample(r.x, k), _upsample(r.v, k), _upsample(r.a, k), float(h) / k, th, fl, mass,
                             fine[0], fine[1], fine[2])
            out = np.ascontiguousarray(fine[:, ::k])
        outs.append(out)
    return outs
