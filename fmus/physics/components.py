"""Component laws of one hydropneumatic cylinder and its circuit (numba, scalar).

Frames, signs, units (SI throughout, pressures absolute):
- ``x`` cylinder relative displacement, compression positive (piston moves into the
  cylinder, gas volume falls), ``x = 0`` at the gas pre-charge volume; ``v = dx/dt``.
- Gas acts on the full bore ``A1``; oil fills the annulus ``A2`` under the piston head,
  so compression draws oil *into* the chamber through the damping pipe.
- Flows are signed from the branch's first node to its second; a pressure drop
  ``dp = p_from - p_to`` drives a positive flow.
- Forces are compression positive: positive resists compression.

Every function is a pure scalar law so the circuit kernel, the bench-rig model and the
tests use the same code. Each returns derivatives where a Newton solver needs them.
"""
from __future__ import annotations

import math

from numba import njit

__all__ = [
    "gas_pressure",
    "pipe_friction_factor",
    "pipe_pressure_drop",
    "pipe_flow",
    "orifice_flow",
    "relief_flow",
    "lugre_g",
    "lugre_z_update",
    "lugre_force",
    "end_stop_force",
    "liquid_pressure",
    "accumulator_pressure",
    "gas_theta_update",
    "gas_pressure_thermal",
]

_LAMINAR_COEFF = 80.0  # the paper's laminar law lambda = 80/Re (Hagen-Poiseuille would be 64)
_BLASIUS_COEFF = 0.3164


@njit(cache=True)
def gas_pressure(x, p0, v0, a1, n, v_min):
    """Polytropic gas pressure and its derivative in x.

    x: displacement (m, compression positive); p0: pre-charge pressure (Pa abs);
    v0: pre-charge volume (m3); a1: gas area (m2); n: polytropic index (-);
    v_min: smallest gas volume the law is evaluated at (m3), keeps it finite.
    Returns (p1 in Pa abs, dp1/dx in Pa/m).
    """
    vol = v0 - a1 * x
    if vol < v_min:
        vol = v_min
        p = p0 * (v0 / vol) ** n
        return p, 0.0
    p = p0 * (v0 / vol) ** n
    return p, n * p * a1 / vol


@njit(cache=True)
def _smoothstep(u):
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u)


@njit(cache=True)
def pipe_friction_factor(re, re_crit, blend):
    """Darcy friction factor of the paper, blended across the laminar/turbulent switch.

    re: Reynolds number (>= 0); re_crit: switch (paper: 2000); blend: half-width of the
    blend as a fraction of re_crit (0 gives the paper's jump). Returns (lambda, dlambda/dRe).
    The paper's lambda jumps by ~18 % at Re = 2000; a C1 blend keeps the force continuous.
    """
    if re < 1e-12:
        re = 1e-12
    lam_l = _LAMINAR_COEFF / re
    dlam_l = -_LAMINAR_COEFF / (re * re)
    lam_t = _BLASIUS_COEFF * re ** -0.25
    dlam_t = -0.25 * lam_t / re
    lo = re_crit * (1.0 - blend)
    hi = re_crit * (1.0 + blend)
    if re <= lo:
        return lam_l, dlam_l
    if re >= hi:
        return lam_t, dlam_t
    w, dw = _smoothstep((re - lo) / (hi - lo))
    lam = (1.0 - w) * lam_l + w * lam_t
    dlam = (1.0 - w) * dlam_l + w * dlam_t + dw / (hi - lo) * (lam_t - lam_l)
    return lam, dlam


@njit(cache=True)
def pipe_pressure_drop(q, rho, mu, d, length, xi_pos, xi_neg, re_crit, blend):
    """Pressure drop of the damping pipe for a signed flow q (paper 3.2.3, notes 2).

    dp = sign(q) [xi + lambda(Re) l/d] rho Vc^2 / 2, Vc = q / Ac, Re = rho |Vc| d / mu.
    q: flow from the pipe's first node to its second (m3/s); rho (kg/m3); mu dynamic
    viscosity (Pa s); d, length (m); xi_pos / xi_neg: local loss coefficient for q > 0 /
    q < 0 (-); re_crit, blend: see pipe_friction_factor.
    Returns (dp in Pa, d(dp)/dq in Pa s/m3), dp has the sign of q.
    """
    ac = 0.25 * math.pi * d * d
    vc = abs(q) / ac
    xi = xi_pos if q >= 0.0 else xi_neg
    re = rho * vc * d / mu
    lam, dlam = pipe_friction_factor(re, re_crit, blend)
    k = xi + lam * length / d
    dyn = 0.5 * rho * vc * vc
    dp = k * dyn
    # d(dp)/dVc = k rho Vc + dlam/dRe * dRe/dVc * l/d * dyn ; laminar part keeps it > 0 at 0
    ddp_dvc = k * rho * vc + dlam * (rho * d / mu) * (length / d) * dyn
    if vc < 1e-12:
        # limit q -> 0: only the laminar term survives (40 mu l / d^2 per unit Vc)
        ddp_dvc = 0.5 * _LAMINAR_COEFF * mu * length / (d * d)
    sgn = 1.0 if q >= 0.0 else -1.0
    return sgn * dp, ddp_dvc / ac


@njit(cache=True)
def pipe_flow(dp, rho, mu, d, length, xi_pos, xi_neg, re_crit, blend):
    """Flow through the damping pipe for a pressure drop dp: the inverse of pipe_pressure_drop.

    dp = p_first - p_second (Pa); other arguments as pipe_pressure_drop.
    Returns (q in m3/s, dq/d(dp) in m3/(s Pa)). Solved by safeguarded Newton on |Vc|
    starting from the exact laminar-law root (no closed form exists once Blasius applies).
    """
    ac = 0.25 * math.pi * d * d
    adp = abs(dp)
    xi = xi_pos if dp >= 0.0 else xi_neg
    b = 0.5 * _LAMINAR_COEFF * mu * length / (d * d)  # laminar: dp = a Vc^2 + b Vc
    a = 0.5 * rho * xi
    if a > 0.0:
        vc = 2.0 * adp / (b + math.sqrt(b * b + 4.0 * a * adp))
    else:
        vc = adp / b
    sgn = 1.0 if dp >= 0.0 else -1.0
    lo = 0.0
    hi = math.inf
    for _ in range(60):
        f, dfdq = pipe_pressure_drop(vc * ac, rho, mu, d, length, xi, xi, re_crit, blend)
        r = f - adp
        if r > 0.0:
            hi = vc
        else:
            lo = vc
        dfdv = dfdq * ac
        step = r / dfdv
        new = vc - step
        if new <= lo or new >= hi:
            new = 0.5 * (lo + hi) if hi < math.inf else 2.0 * vc + 1e-9
        if abs(new - vc) <= 1e-13 * (1.0 + vc):
            vc = new
            break
        vc = new
    f, dfdq = pipe_pressure_drop(vc * ac, rho, mu, d, length, xi, xi, re_crit, blend)
    return sgn * vc * ac, 1.0 / dfdq


@njit(cache=True)
def orifice_flow(dp, area, cd, rho, dp_transition):
    """Turbulent orifice flow q = cd A sqrt(2|dp|/rho) sign(dp), made laminar near dp = 0.

    area: open area (m2, 0 = closed); cd: discharge coefficient (-); rho (kg/m3);
    dp_transition: pressure drop below which flow turns linear (Pa) so dq/ddp stays finite.
    Returns (q in m3/s, dq/ddp).
    """
    if area <= 0.0:
        return 0.0, 0.0
    g = cd * area * math.sqrt(2.0 / rho)
    den = (dp * dp + dp_transition * dp_transition) ** 0.25
    q = g * dp / den
    dq = g * (1.0 / den - 0.5 * dp * dp / (den * den * den * den * den))
    return q, dq


@njit(cache=True)
def relief_flow(dp, p_crack, gain, smooth):
    """Relief valve flow: q = gain * (dp - p_crack) above cracking, smoothly zero below.

    dp: pressure over the valve (Pa); p_crack: cracking pressure difference (Pa); gain
    (m3/(s Pa)); smooth: width of the smooth corner (Pa). Returns (q, dq/ddp).
    """
    y = dp - p_crack
    s = math.sqrt(y * y + smooth * smooth)
    return gain * 0.5 * (y + s), gain * 0.5 * (1.0 + y / s)


@njit(cache=True)
def lugre_g(v, fc, fs, vs):
    """Stribeck curve g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2) (N)."""
    r = v / vs
    return fc + (fs - fc) * math.exp(-r * r)


@njit(cache=True)
def lugre_z_update(z, v, h, sigma0, fc, fs, vs):
    """Exact LuGre bristle update over h for constant v: stable at any h.

    dz/dt = v - sigma0 |v| z / g(v) is linear in z for fixed v, so
    z(h) = z_ss + (z - z_ss) exp(-sigma0 |v| h / g), z_ss = g sign(v) / sigma0.
    z (m), v (m/s), h (s), sigma0 (N/m), fc, fs (N), vs (m/s). Returns z (m).
    """
    av = abs(v)
    if av == 0.0:
        return z
    g = lugre_g(v, fc, fs, vs)
    z_ss = g / sigma0 if v > 0.0 else -g / sigma0
    rate = sigma0 * av / g
    return z_ss + (z - z_ss) * math.exp(-rate * h)


@njit(cache=True)
def lugre_force(z, v, sigma0, sigma1, sigma2, fc, fs, vs):
    """LuGre friction force Ff = sigma0 z + sigma1 dz/dt + sigma2 v (N, opposes motion).

    Positive for compression (v > 0): friction adds to the force resisting compression.
    """
    g = lugre_g(v, fc, fs, vs)
    zdot = v - sigma0 * abs(v) * z / g
    return sigma0 * z + sigma1 * zdot + sigma2 * v


@njit(cache=True)
def end_stop_force(x, v, x_top, x_bot, stiffness, damping):
    """Stiff, damped end stops at the top (x_top) and bottom (x_bot) of the travel.

    Penalty contact F = k delta + c d(delta)/dt while in contact, clamped so a stop only
    pushes (never pulls). x, x_top, x_bot (m); v (m/s); stiffness (N/m); damping (N s/m).
    Returns (F in N, compression positive; flag +1 top, -1 bottom, 0 free).
    """
    if x > x_top:
        f = stiffness * (x - x_top) + damping * v
        return (f if f > 0.0 else 0.0), 1
    if x < x_bot:
        f = stiffness * (x - x_bot) + damping * v
        return (f if f < 0.0 else 0.0), -1
    return 0.0, 0


@njit(cache=True)
def liquid_pressure(s, vol, bulk, p_ref, p_cav):
    """Pressure of a liquid-filled volume holding the oil amount s (cavitation clamp).

    s: oil amount as volume at p_ref (m3, i.e. mass / rho_ref); vol: geometric volume (m3);
    bulk: bulk modulus (Pa); p_ref: pressure at which s = vol (Pa abs); p_cav: cavitation
    (vapour/gas release) pressure (Pa abs): when s is too small to fill vol at p_cav, a
    cavity forms and the pressure stays at p_cav. Returns (p, dp/ds).
    """
    p = p_ref + bulk * (s / vol - 1.0)
    if p < p_cav:
        return p_cav, 0.0
    return p, bulk / vol


@njit(cache=True)
def accumulator_pressure(s, dead_vol, gas_vol, p_pre, n, bulk, p_ref, p_cav):
    """Pressure of a gas-charged accumulator holding the oil amount s.

    Below the pre-charge the accumulator is empty and only its dead oil volume dead_vol
    (m3, compressible with bulk) holds oil; above it oil enters the gas side, whose
    volume gas_vol (m3) at p_pre (Pa abs) is compressed polytropically with index n.
    s (m3 at p_ref). Returns (p, dp/ds).
    """
    s_full = dead_vol * (1.0 + (p_pre - p_ref) / bulk)
    if s <= s_full:
        return liquid_pressure(s, dead_vol, bulk, p_ref, p_cav)
    oil_in = s - s_full
    vg = gas_vol - oil_in
    vmin = 1e-3 * gas_vol
    if vg < vmin:
        # gas side nearly full: continue with the oil's stiffness so the law stays monotone
        p_lim = p_pre * (gas_vol / vmin) ** n
        return p_lim + bulk / dead_vol * (vmin - vg), bulk / dead_vol
    p = p_pre * (gas_vol / vg) ** n
    return p, n * p / vg


@njit(cache=True)
def gas_theta_update(theta, vol_old, vol_new, h, gamma, tau):
    """Gas temperature ratio theta = T/T_wall over a step (extension gas_heat_transfer).

    Energy balance of the gas with heat exchange to the wall (time constant tau, s):
    d theta/dt = -(gamma - 1) theta (dV/dt) / V + (1 - theta) / tau. Split exactly: the
    adiabatic change theta (V_old/V_new)^(gamma-1) for the volume change, then the
    exponential relaxation to the wall over h, so any h is stable. Volumes in m3.
    """
    th = theta * (vol_old / vol_new) ** (gamma - 1.0)
    return 1.0 + (th - 1.0) * math.exp(-h / tau)


@njit(cache=True)
def gas_pressure_thermal(x, x_ref, theta, p0, v0, a1, gamma, v_min):
    """Gas pressure with heat transfer for displacement x, theta known at x_ref.

    The step from x_ref to x is adiabatic (instantaneous); the gas mass is the pre-charge's,
    so p1 = p0 (V0/V1) theta_x with theta_x = theta (V(x_ref)/V(x))^(gamma-1).
    Returns p1 in Pa abs. Arguments as gas_pressure; gamma: heat capacity ratio (-).
    """
    vol = v0 - a1 * x
    vref = v0 - a1 * x_ref
    if vol < v_min:
        vol = v_min
    if vref < v_min:
        vref = v_min
    th = theta * (vref / vol) ** (gamma - 1.0)
    return p0 * (v0 / vol) * th
