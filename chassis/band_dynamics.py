"""The band chassis' multibody dynamics in numba: a whole do_step in one compiled call.

The system is the one PyBullet builds from chassis.urdf for the band track: a world-fixed
base, prismatic x -> prismatic z -> revolute pitch (two slider links of tiny mass), the hull
(mass M, pitch inertia I at its centre of mass) and six wheel assemblies (mass m, inertia
i_w about y) on prismatic joints along the hull's z axis at hull-frame (x_i, z_c). It is
integrated as PyBullet's Featherstone solver does (tests/chassis/test_band_dynamics.py
holds the two against each other): per physics step h,

1. generalized forces Q from chassis.track_band.band_forces (road contacts, band tension,
   cylinder forces, the traction lever) at the state (q_n, v_n), the x component left to
   the speed control as in the PyBullet model;
2. v* = v_n + h M(q_n)^-1 (Q + G(q_n) - C(q_n, v_n)), M the 9 x 9 mass matrix, G gravity,
   C the velocity-product (centrifugal and Coriolis) terms, all from the Lagrangian of the
   bodies above (derivation in the comments of _mass_and_bias);
3. impulses on v*: the x velocity motor (target speed, impulse bounded by
   drive_force_max_n h) and the wheels' hard travel limits (unilateral, speculative:
   q_{n+1} stays inside the limit; a wheel already outside is pushed back by erp), by
   projected Gauss-Seidel over those rows for solver_iterations sweeps, as PyBullet;
4. q_{n+1} = q_n + h v_{n+1} (semi-implicit Euler).

State vector (as chassis.model): X, Z, pitch, vx, vz, w, q1..q6, qd1..qd6 (m, rad, m/s,
rad/s; q compression positive, pitch nose-up positive). Frames and signs: chassis.model.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from chassis.linalg import chol_solve as _chol_solve
from chassis.linalg import cholesky as _cholesky
from chassis.track_band import band_forces

__all__ = ["BandDynamics", "band_do_step", "fill_outputs", "N_OUT", "OUT"]

# mass parameters (array `mp`)
_MP_M, _MP_I, _MP_MW, _MP_IW, _MP_EPS, _MP_G, _MP_VX, _MP_FMAX, _MP_QLO, _MP_QHI, _MP_ERP, _MP_ITER, _MP_ZC = range(13)
_N_MP = 13 + 6  # + wheel x positions

# the output vector, in chassis.model's output order (names in OUT)
OUT = ([n for i in range(1, 7) for n in (f"cylinder[{i}].displacement", f"cylinder[{i}].velocity")]
       + ["tension.displacement", "tension.velocity", "hull.x", "hull.vx", "hull.z", "hull.vz", "hull.az",
          "hull.pitch", "hull.pitch_rate", "hull.pitch_acc"]
       + [f"wheel[{i}].contact_force" for i in range(1, 7)] + ["track.tension"])
N_OUT = len(OUT)


@numba.njit(cache=True)
def _mass_and_bias(st, mp, mass, bias):
    """Mass matrix (9 x 9, coordinates x, z, pitch, q1..q6) and G - C (9) at state st.

    Wheel i at hull-frame r = (a, b) = (x_i, z_c + q_i); world offset d = R r with
    d = (a c - b s, a s + b c), c = cos(pitch), s = sin(pitch); e = R e_z = (-s, c) the
    joint axis; d_perp = (-d_z, d_x) = d(d)/d(pitch). Wheel velocity
    V + w d_perp + qd e, so its Jacobian columns are e_x, e_z, d_perp, e. Acceleration
    terms in the velocities: kappa = -w^2 d + 2 w qd perp(e), perp(e) = (-c, -s); C_j =
    m kappa . J_j: C_x, C_z = sum m kappa; C_pitch = sum 2 m w qd b (perp(e) . d_perp = b);
    C_qi = -m w^2 b. Mass matrix entries: M_x,pitch = -sum m d_z, M_z,pitch = sum m d_x,
    M_pitch,pitch = I + 6 i_w + sum m |d|^2, M_x,qi = -m s, M_z,qi = m c, M_pitch,qi = m a
    (d_perp . e = a), M_qi,qi = m; the sliders add eps to x (both) and z (one).
    """
    M = mp[_MP_M]
    m = mp[_MP_MW]
    eps = mp[_MP_EPS]
    g = mp[_MP_G]
    zc = mp[_MP_ZC]
    th = st[2]
    w = st[5]
    c = math.cos(th)
    s = math.sin(th)
    for i in range(9):
        bias[i] = 0.0
        for j in range(9):
            mass[i, j] = 0.0
    mt = M + 6.0 * m
    mass[0, 0] = mt + 2.0 * eps
    mass[1, 1] = mt + eps
    mpp = mp[_MP_I] + 6.0 * mp[_MP_IW]
    mxp = 0.0
    mzp = 0.0
    cx = 0.0
    cz = 0.0
    cp = 0.0
    gp = 0.0
    for i in range(6):
        a = mp[13 + i]
        b = zc + st[6 + i]
        qd = st[12 + i]
        dx = a * c - b * s
        dz = a * s + b * c
        mxp += -m * dz
        mzp += m * dx
        mpp += m * (dx * dx + dz * dz)
        k = 3 + i
        mass[0, k] = -m * s
        mass[k, 0] = -m * s
        mass[1, k] = m * c
        mass[k, 1] = m * c
        mass[2, k] = m * a
        mass[k, 2] = m * a
        mass[k, k] = m
        # kappa = -w^2 d + 2 w qd (-c, -s)
        kx = -w * w * dx - 2.0 * w * qd * c
        kz = -w * w * dz - 2.0 * w * qd * s
        cx += m * kx
        cz += m * kz
        cp += 2.0 * m * w * qd * b
        gp += -m * g * dx
        bias[k] = m * w * w * b - m * g * c
    mass[0, 2] = mxp
    mass[2, 0] = mxp
    mass[1, 2] = mzp
    mass[2, 1] = mzp
    mass[2, 2] = mpp
    bias[0] = -cx
    bias[1] = -cz - (mt + eps) * g
    bias[2] = -cp + gp


@numba.njit(cache=True)
def _physics_step(st, h, f_cyl, tension, mp, geo_f, geo_i, px, pz, convex, kc, out_q, out_wf, out_idl,
                  mass, rhs, minv_cols, lam, active):
    """One physics step of h (s) with cylinder forces f_cyl (N) and band tension (N)."""
    band_forces(st, f_cyl, tension, geo_f[0, 0], geo_f[1], geo_f[2], geo_f[3], geo_i[0], geo_i[1], geo_f[0, 1],
                px, pz, convex, kc[0], kc[1], kc[2], out_q, out_wf, out_idl)
    _mass_and_bias(st, mp, mass, rhs)
    # the x force is the speed control's (as in the PyBullet model: only z, pitch and the
    # wheels take the computed generalized forces)
    for i in range(1, 9):
        rhs[i] += out_q[i]
    _cholesky(mass, 9)
    _chol_solve(mass, rhs, 9)
    v = np.empty(9)
    v[0] = st[3]
    v[1] = st[4]
    v[2] = st[5]
    for i in range(6):
        v[3 + i] = st[12 + i]
    for i in range(9):
        v[i] += h * rhs[i]
    # constraint rows: 0 the x motor, 1 + 2i / 2 + 2i wheel i's lower / upper limit
    q_lo = mp[_MP_QLO]
    q_hi = mp[_MP_QHI]
    erp = mp[_MP_ERP]
    n_rows = 1
    active[0] = 0
    for i in range(6):
        q = st[6 + i]
        if q + h * v[3 + i] < q_lo:
            active[n_rows] = 1 + 2 * i
            n_rows += 1
        if q + h * v[3 + i] > q_hi:
            active[n_rows] = 2 + 2 * i
            n_rows += 1
    for r in range(n_rows):
        row = active[r]
        j = 0 if row == 0 else 3 + (row - 1) // 2
        col = minv_cols[r]
        for i in range(9):
            col[i] = 0.0
        col[j] = 1.0
        _chol_solve(mass, col, 9)
        lam[r] = 0.0
    imp_max = mp[_MP_FMAX] * h
    for _ in range(int(mp[_MP_ITER])):
        for r in range(n_rows):
            row = active[r]
            col = minv_cols[r]
            if row == 0:
                dl = (mp[_MP_VX] - v[0]) / col[0]
                new = min(max(lam[r] + dl, -imp_max), imp_max)
            else:
                i = (row - 1) // 2
                j = 3 + i
                q = st[6 + i]
                if row % 2 == 1:  # lower: v_j >= target, impulse >= 0
                    tgt = (q_lo - q) / h * (erp if q < q_lo else 1.0)
                    dl = (tgt - v[j]) / col[j]
                    new = max(lam[r] + dl, 0.0)
                else:  # upper: v_j <= target, impulse <= 0
                    tgt = (q_hi - q) / h * (erp if q > q_hi else 1.0)
                    dl = (tgt - v[j]) / col[j]
                    new = min(lam[r] + dl, 0.0)
            dl = new - lam[r]
            lam[r] = new
            if dl != 0.0:
                for i in range(9):
                    v[i] += col[i] * dl
    st[3] = v[0]
    st[4] = v[1]
    st[5] = v[2]
    for i in range(6):
        st[12 + i] = v[3 + i]
    st[0] += h * v[0]
    st[1] += h * v[1]
    st[2] += h * v[2]
    for i in range(6):
        st[6 + i] += h * v[3 + i]


# the work vector (one array, so one numba argument): state, held inputs, mean applied
# forces, outputs, and band_forces' results (generalized forces, wheel road forces, idler)
W_ST, W_U, W_APPLIED, W_OUT = 0, 18, 25, 32
W_Q = W_OUT + N_OUT
W_WF = W_Q + 9
W_IDL = W_WF + 6
N_WORK = W_IDL + 2
# scalars at the head of the float parameter vector, then mp, then the circles (4 rows)
P_Z0, P_LENGTH0, P_TPF, P_KC = 0, 1, 2, 3
P_MP = 6
P_GEO = P_MP + _N_MP


@numba.njit(cache=True)
def law_forces(u, law, tau, half, st, xt, vt, f):
    """The force inputs under the input law at one physics step (both tracks' kernels):
    u: the held forces (6 cylinders, then the tension), law: rows (rate N/s, stiffness N/m,
    damping N s/m, x reference m, v reference m/s; TrackedChassis.set_force_law), tau: the step's middle
    since the law's start (s), half: half the physics step (s; x is taken at the step's
    middle, x + v h/2), st: the state (cylinder i's x at 6 + i, v at 12 + i), xt, vt: the
    tension cylinder's displacement and velocity. Writes the cylinders' forces into f
    (N) and returns the tension force (N)."""
    for i in range(6):
        vi = st[12 + i]
        f[i] = (u[i] + law[0, i] * tau + law[1, i] * (st[6 + i] + half * vi - law[3, i])
                + law[2, i] * (vi - law[4, i]))
    return u[6] + law[0, 6] * tau + law[1, 6] * (xt + half * vt - law[3, 6]) + law[2, 6] * (vt - law[4, 6])


@numba.njit(cache=True)
def band_do_step(work, par, ipar, road, law, n, h, t, law_on, t_law):
    """n physics steps of h (s) from time t (s) on the packed arrays of BandDynamics.

    work: state, the 7 held force inputs u (cylinders 1..6, tension; N), the mean forces
    applied over the call (N), the output vector (OUT order) and band_forces' results
    (W_* offsets); par / ipar: parameters and circles (P_* offsets), the road's convex
    flags after the circles' body and lower-run indices; road: 2 x n polyline (m); law
    (5 x 7: rate, stiffness, damping, x_ref, v_ref) applies when law_on, rate counted
    from t_law (s), evaluated at each physics step's middle (see chassis.model).
    """
    st = work[W_ST:W_ST + 18]
    u = work[W_U:W_U + 7]
    applied = work[W_APPLIED:W_APPLIED + 7]
    out_q = work[W_Q:W_Q + 9]
    out_wf = work[W_WF:W_WF + 6]
    out_idl = work[W_IDL:W_IDL + 2]
    nc = (par.shape[0] - P_GEO) // 4
    geo_f = par[P_GEO:].reshape(4, nc)
    geo_i = ipar[:2 * nc].reshape(2, nc)
    convex = ipar[2 * nc:]
    mp = par[P_MP:P_GEO]
    kc = par[P_KC:P_KC + 3]
    length0 = par[P_LENGTH0]
    t_per_f = par[P_TPF]
    px = road[0]
    pz = road[1]
    mass = np.empty((9, 9))
    rhs = np.empty(9)
    cols = np.empty((13, 9))
    lam = np.empty(13)
    active = np.empty(13, dtype=np.int64)
    f = np.empty(6)
    for i in range(7):
        applied[i] = 0.0
    vz0 = st[4]
    w0 = st[5]
    half = 0.5 * h
    for k in range(n):
        if law_on:
            tau = t + (k + 0.5) * h - t_law
            # the idler's displacement and velocity from the last band_forces evaluation
            ft = law_forces(u, law, tau, half, st, 0.5 * (out_idl[0] - length0), 0.5 * out_idl[1], f)
        else:
            for i in range(6):
                f[i] = u[i]
            ft = u[6]
        for i in range(6):
            applied[i] += f[i]
        applied[6] += ft
        _physics_step(st, h, f, t_per_f * max(ft, 0.0), mp, geo_f, geo_i, px, pz, convex, kc, out_q, out_wf,
                      out_idl, mass, rhs, cols, lam, active)
    for i in range(7):
        applied[i] /= n
    hn = n * h
    fill_outputs(st, par[P_Z0], length0, (st[4] - vz0) / hn, (st[5] - w0) / hn, out_wf, out_idl,
                 work[W_OUT:W_OUT + N_OUT])


@numba.njit(cache=True)
def fill_outputs(st, z0, length0, az, pitch_acc, wf, idl, out):
    """The output vector (OUT order) from the state and the last contact evaluation."""
    for i in range(6):
        out[2 * i] = st[6 + i]
        out[2 * i + 1] = st[12 + i]
    out[12] = 0.5 * (idl[0] - length0)
    out[13] = 0.5 * idl[1]
    out[14] = st[0]
    out[15] = st[3]
    out[16] = st[1] - z0
    out[17] = st[4]
    out[18] = az
    out[19] = st[2]
    out[20] = st[5]
    out[21] = pitch_acc
    for i in range(6):
        out[22 + i] = wf[i]
    out[28] = math.nan


class BandDynamics:
    """Packed arrays of one band chassis for band_do_step (built once per chassis).

    params: ChassisParameters; geo: chassis.track_band.BandGeometry; px, pz, convex: the
    road polyline (m) and its convex-corner flags. ``work`` holds the state and the I/O
    (W_* offsets; ``st``, ``u``, ``applied``, ``out``, ``q``, ``wf``, ``idl`` are views).
    """

    def __init__(self, params, geo, px: np.ndarray, pz: np.ndarray, convex: np.ndarray) -> None:
        p = params
        mp = np.zeros(_N_MP)
        mp[_MP_M] = p.hull_mass_kg
        mp[_MP_I] = p.pitch_inertia_kgm2
        mp[_MP_MW] = p.wheel_assembly_mass_kg
        mp[_MP_IW] = 0.5 * p.wheel_assembly_mass_kg * p.wheel_radius_m ** 2  # as chassis.urdf
        mp[_MP_EPS] = 1e-3  # the two slider links of chassis.urdf
        mp[_MP_G] = p.gravity_m_per_s2
        mp[_MP_VX] = p.speed_m_per_s
        mp[_MP_FMAX] = p.drive_force_max_n
        mp[_MP_QLO] = p.wheel_travel_min_m
        mp[_MP_QHI] = p.wheel_travel_max_m
        mp[_MP_ERP] = p.constraint_erp
        mp[_MP_ITER] = p.solver_iterations
        mp[_MP_ZC] = p.wheel_centre_z_m
        mp[13:19] = p.wheel_x_m
        nc = geo.hx.shape[0]
        if geo.lower_run.shape[0] != nc:
            raise ValueError("band geometry: the lower run must list every circle once")
        par = np.zeros(P_GEO + 4 * nc)
        par[P_TPF] = p.band_tension_per_tension_force
        par[P_KC:P_KC + 3] = (p.band_contact_stiffness_n_per_m, p.band_contact_damping_ns_per_m,
                              p.band_span_damping_ns_per_m)
        par[P_MP:P_GEO] = mp
        geo_f = par[P_GEO:].reshape(4, nc)
        geo_f[0, 0] = geo.top_weight
        geo_f[0, 1] = geo.ground_lever_z
        geo_f[1] = geo.hx
        geo_f[2] = geo.hz0
        geo_f[3] = geo.radius
        self.par = par
        self.ipar = np.concatenate([geo.body, geo.lower_run, convex]).astype(np.int64)
        self.road = np.ascontiguousarray(np.stack([px, pz]), dtype=np.float64)
        self.law = np.zeros((5, 7))
        self.work = np.zeros(N_WORK)
        w = self.work
        self.st, self.u, self.applied = w[W_ST:W_ST + 18], w[W_U:W_U + 7], w[W_APPLIED:W_APPLIED + 7]
        self.out, self.q = w[W_OUT:W_OUT + N_OUT], w[W_Q:W_Q + 9]
        self.wf, self.idl = w[W_WF:W_WF + 6], w[W_IDL:W_IDL + 2]

    def set_references(self, z0: float, length0: float) -> None:
        """Initial hull z (m) and band centre-polygon length (m): hull.z and tension.displacement count from them."""
        self.par[P_Z0] = z0
        self.par[P_LENGTH0] = length0

    def step(self, n: int, h: float, t: float, law_on: bool, t_law: float) -> None:
        """n physics steps of h (s) from t (s) (see band_do_step)."""
        band_do_step(self.work, self.par, self.ipar, self.road, self.law, n, h, t, law_on, t_law)
