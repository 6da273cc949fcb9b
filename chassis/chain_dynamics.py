"""The chain track in numba: shoes, hinges, contacts and the hull multibody, a do_step in one compiled call.

The same chain as chassis.track_chain builds in PyBullet (its reference), reduced to its
plane, where it lives: N rigid shoes (mass m_s, pitch inertia I_s as the URDF's plate),
each shoe's collision a disc of radius t/2 at its centre (the PyBullet capsule across the
track seen from the side), consecutive shoes joined by hinges at +-p/2 from their centres.
The hull multibody is the PyBullet one (chassis.urdf) in 11 coordinates
g = (X, Z, pitch, q1..q6, d, phi): hull, six wheel assemblies on prismatic joints, the idler
on its prismatic joint along hull -x (d compression positive), the sprocket on its revolute
joint (phi: PyBullet's joint angle, about +y, so the sprocket's own turn is pitch - phi
counter-clockwise), the two slider links of tiny mass. Its mass matrix and velocity terms
are assembled from the Lagrangian of those point masses and rotors (as band_dynamics).

Per physics sub-step h (s) of the semi-implicit Euler scheme PyBullet uses:
1. contact forces at (q_n, v_n), penalty spring-dampers: shoe disc against the road
   polyline (faces and convex corners, as the band's circles) with Coulomb friction
   (an elastic tangential displacement per contact, capped at mu N: sticks without creep);
   against the load wheels, the idler, the sprocket core and each tooth (discs of the
   hull-side radius + t/2), frictionless as in the PyBullet model;
2. shoes: v* = v_n + h (F / m_s + g), w* = w_n + h tau / I_s, then hinge impulses that make
   every hinge's relative velocity equal -erp C / h (C its gap): one exact solve of the
   cyclic block-tridiagonal system (2 x 2 blocks, O(N)), so the chain is inextensible
   (PyBullet's 10 Gauss-Seidel sweeps leave its hinges open by ~0.3 mm at 1 ms, ~0.02 mm
   at 0.25 ms);
3. hull: v* = v_n + h M^-1 (Q + G - C); the x speed motor (impulse bounded by
   drive_force_max_n h), the wheels' and idler's travel limits by projected Gauss-Seidel
   (solver_iterations sweeps, speculative limits, erp), as band_dynamics;
4. q_{n+1} = q_n + h v_{n+1} (shoe angles and the hull's alike).
Drive as the PyBullet chain: the x motor's force of the previous sub-step, moved to the
track's ground side by a pitch moment; the sprocket turns freely with the chain.
A physics step of the chassis is split into ceil(h / chain_substep_max_s) sub-steps
(the shoes' contacts: a 2 kg shoe between two 1e7 N/m contacts rings at ~500 Hz).

Frames and signs as chassis.model: world x forward, z up, angles counter-clockwise in the
(x, z) plane seen with x to the right (pitch nose-up positive, shoe angle the direction
from its rear hinge to its front one). Units SI. The work vector starts with the band's
layout (state, inputs, applied forces, outputs at band_dynamics.W_* offsets), so
chassis.model reads it as it reads the band's; the chain's own state follows.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from chassis.band_dynamics import N_OUT, W_APPLIED, W_OUT, W_ST, W_U, law_forces
from chassis.linalg import chol_solve, cholesky

__all__ = ["ChainDynamics", "chain_do_step", "fill_chain_outputs", "resultants"]

# extra hull coordinates and scratch after the band layout
W_G = W_OUT + N_OUT          # d, phi, d_dot, phi_dot
W_DRIVE = W_G + 4            # x motor force of the last sub-step (N)
W_WF = W_DRIVE + 1           # normal force sums on wheels 1..6 (N), last sub-step
W_IDF = W_WF + 6             # resultant (fx, fz) of the shoes' forces on the idler (N)
W_SPF = W_IDF + 2            # ... on the sprocket (core and teeth)
W_RDF = W_SPF + 2            # ... of the road's forces on the shoes
W_SHOES = W_RDF + 2          # then per shoe: 6 state (x, z, angle, vx, vz, w), 2 x 3 friction slots
_SHOE_W = 6                  # (feature id, xi_x, xi_z), 2 hinge force (the force on its front end, N)
_SLOT_W = 3
_SLOTS = 2
_PER_SHOE = _SHOE_W + _SLOTS * _SLOT_W + 2

# float parameters
(P_Z0, P_D0, P_M, P_I, P_MW, P_IW, P_MI, P_II, P_MS, P_IS, P_EPS, P_G, P_ZC, P_IX, P_IZ, P_SX, P_SZ,
 P_RW, P_RI, P_RCORE, P_RP, P_RTOOTH, P_NTEETH, P_MSH, P_ISH, P_HALF, P_RSH, P_KC, P_CC, P_KT, P_CT, P_MU,
 P_VX, P_FMAX, P_LEVER, P_QLO, P_QHI, P_DLO, P_DHI, P_ERP, P_ITER, P_HSUB) = range(42)
P_WX = 42                    # six wheel x positions
N_PAR = P_WX + 6
N_CIRCLES_FIXED = 8          # wheels 0..5, idler 6, sprocket core 7; teeth follow
_NG = 11                     # hull coordinates


@numba.njit(cache=True)
def _add_point(mass, bias, m, jx, jz, kx, kz, g):
    """Point mass m with velocity Jacobian rows jx, jz (11) and velocity-product acceleration
    (kx, kz): M += m J^T J, bias += m J^T ((0, -g) - kappa)."""
    for i in range(_NG):
        ai = jx[i]
        bi = jz[i]
        if ai == 0.0 and bi == 0.0:
            continue
        bias[i] += m * (ai * (-kx) + bi * (-g - kz))
        for j in range(_NG):
            mass[i, j] += m * (ai * jx[j] + bi * jz[j])


@numba.njit(cache=True)
def _mass_and_bias(st, gx, par, mass, bias, jx, jz):
    """Mass matrix (11 x 11) and G - C of the hull multibody at the state.

    A point of hull-frame position r (its world offset d = R r) moves with
    V + w perp(d) + R r_dot, perp(d) = (-d_z, d_x); its velocity-product acceleration is
    kappa = -w^2 d + 2 w perp(R r_dot). Wheel i: r = (a_i, z_c + q_i), R r_dot = q_i_dot e,
    e = (-s, c); idler: r = (x_I - d, z_I), R r_dot = d_dot (-c, -s); sprocket centre fixed.
    Rotors: hull I, wheels and idler turn with the hull (w), the sprocket with w - phi_dot.
    """
    th = st[2]
    w = st[5]
    c = math.cos(th)
    s = math.sin(th)
    g = par[P_G]
    for i in range(_NG):
        bias[i] = 0.0
        for j in range(_NG):
            mass[i, j] = 0.0
    # hull and sliders (slider_x moves with X, slider_z with X and Z)
    for i in range(_NG):
        jx[i] = 0.0
        jz[i] = 0.0
    jx[0] = 1.0
    _add_point(mass, bias, par[P_EPS], jx, jz, 0.0, 0.0, g)
    jz[1] = 1.0
    _add_point(mass, bias, par[P_M] + par[P_EPS], jx, jz, 0.0, 0.0, g)
    rot = par[P_I] + 6.0 * par[P_IW] + par[P_II]
    mass[2, 2] += rot + par[P_IS]
    mass[2, 10] -= par[P_IS]
    mass[10, 2] -= par[P_IS]
    mass[10, 10] += par[P_IS]
    for i in range(6):
        qd = st[12 + i]
        dx, dz = _point_jacobian(jx, jz, par[P_WX + i], par[P_ZC] + st[6 + i], c, s, 3 + i, -s, c)
        _add_point(mass, bias, par[P_MW], jx, jz, -w * w * dx - 2.0 * w * qd * c, -w * w * dz - 2.0 * w * qd * s, g)
    dd = gx[2]
    dx, dz = _point_jacobian(jx, jz, par[P_IX] - gx[0], par[P_IZ], c, s, 9, -c, -s)
    _add_point(mass, bias, par[P_MI], jx, jz, -w * w * dx + 2.0 * w * dd * s, -w * w * dz - 2.0 * w * dd * c, g)
    dx, dz = _point_jacobian(jx, jz, par[P_SX], par[P_SZ], c, s, -1, 0.0, 0.0)
    _add_point(mass, bias, par[P_MS], jx, jz, -w * w * dx, -w * w * dz, g)


@numba.njit(cache=True)
def _point_jacobian(jx, jz, a, b, c, s, j, ex, ez):
    """Velocity Jacobian rows (in jx, jz) of the point at hull-frame (a, b) of a body that moves
    with the hull and (j >= 0) slides along (ex, ez) with coordinate j; c, s: cos and sin of
    the pitch. Returns the point's world offset from the centre of mass (dx, dz)."""
    dx = a * c - b * s
    dz = a * s + b * c
    for k in range(_NG):
        jx[k] = 0.0
        jz[k] = 0.0
    jx[0] = 1.0
    jz[1] = 1.0
    jx[2] = -dz
    jz[2] = dx
    if j >= 0:
        jx[j] = ex
        jz[j] = ez
    return dx, dz


@numba.njit(cache=True)
def _hull_force(q, fx, fz, px_, pz_, kind, st, c, s, sx, sz):
    """Add force (fx, fz) acting on hull-side body `kind` at world point (px_, pz_) to the
    generalized forces q (11): kind 0..5 wheel, 6 idler, 7 sprocket (core or tooth); c, s:
    cos and sin of the pitch; (sx, sz) the sprocket centre."""
    q[0] += fx
    q[1] += fz
    q[2] += (px_ - st[0]) * fz - (pz_ - st[1]) * fx
    if kind < 6:
        q[3 + kind] += -s * fx + c * fz
    elif kind == 6:
        q[9] += -c * fx - s * fz
    else:
        q[10] -= (px_ - sx) * fz - (pz_ - sz) * fx


@numba.njit(cache=True)
def _body_velocity(kind, px_, pz_, st, gx, c, s, sx, sz):
    """World velocity of the material point at (px_, pz_) of hull-side body `kind` (c, s,
    sx, sz as _hull_force)."""
    w = st[5]
    vx = st[3] - w * (pz_ - st[1])
    vz = st[4] + w * (px_ - st[0])
    if kind < 6:
        qd = st[12 + kind]
        vx += -s * qd
        vz += c * qd
    elif kind == 6:
        vx += -c * gx[2]
        vz += -s * gx[2]
    else:
        vx += gx[3] * (pz_ - sz)
        vz -= gx[3] * (px_ - sx)
    return vx, vz


@numba.njit(cache=True)
def _circles(st, gx, par, cx, cz, crad, ckind):
    """World centres, contact radii (body + shoe disc) and body kinds of the hull-side discs."""
    X = st[0]
    Z = st[1]
    th = st[2]
    c = math.cos(th)
    s = math.sin(th)
    rsh = par[P_RSH]
    for i in range(6):
        a = par[P_WX + i]
        b = par[P_ZC] + st[6 + i]
        cx[i] = X + a * c - b * s
        cz[i] = Z + a * s + b * c
        crad[i] = par[P_RW] + rsh
        ckind[i] = i
    a = par[P_IX] - gx[0]
    b = par[P_IZ]
    cx[6] = X + a * c - b * s
    cz[6] = Z + a * s + b * c
    crad[6] = par[P_RI] + rsh
    ckind[6] = 6
    sx = X + par[P_SX] * c - par[P_SZ] * s
    sz = Z + par[P_SX] * s + par[P_SZ] * c
    cx[7] = sx
    cz[7] = sz
    crad[7] = par[P_RCORE] + rsh
    ckind[7] = 7
    nt = int(par[P_NTEETH])
    rp = par[P_RP]
    for k in range(nt):
        ang = th + 2.0 * math.pi * k / nt - gx[1]
        cx[8 + k] = sx + rp * math.cos(ang)
        cz[8 + k] = sz + rp * math.sin(ang)
        crad[8 + k] = par[P_RTOOTH] + rsh
        ckind[8 + k] = 7


@numba.njit(cache=True)
def _road_contacts(x, z, r, px, pz, convex, zmax, feat, nrm, pen):
    """Contacts (at most 2, deepest first) of the disc (x, z, r) with the road polyline: faces
    (id 2k, segment k's interior and its start unless that corner is convex) and convex
    corners inside their normal cone (id 2k + 1). Returns their number."""
    if z - r > zmax:
        return 0
    npts = px.shape[0]
    # first segment whose end is right of x - r
    lo = 0
    hi = npts - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if px[mid + 1] < x - r:
            lo = mid + 1
        else:
            hi = mid
    n = 0
    for k in range(lo, npts - 1):
        if px[k] > x + r:
            break
        dx = px[k + 1] - px[k]
        dz = pz[k + 1] - pz[k]
        ll = dx * dx + dz * dz
        t = ((x - px[k]) * dx + (z - pz[k]) * dz) / ll
        if not (t >= 1.0 or t < 0.0 or (t == 0.0 and convex[k] == 1)):
            inv = 1.0 / math.sqrt(ll)
            nx = -dz * inv
            nz = dx * inv
            sd = (x - px[k]) * nx + (z - pz[k]) * nz
            if -r < sd < r:
                n = _keep(n, 2 * k, nx, nz, r - sd, feat, nrm, pen)
        if k > 0 and convex[k] == 1:
            ddx = x - px[k]
            ddz = z - pz[k]
            d2 = ddx * ddx + ddz * ddz
            if 0.0 < d2 < r * r:
                dist = math.sqrt(d2)
                nx = ddx / dist
                nz = ddz / dist
                if (nx * (px[k] - px[k - 1]) + nz * (pz[k] - pz[k - 1]) >= 0.0
                        and nx * (px[k + 1] - px[k]) + nz * (pz[k + 1] - pz[k]) <= 0.0):
                    n = _keep(n, 2 * k + 1, nx, nz, r - dist, feat, nrm, pen)
    return n


@numba.njit(cache=True)
def _keep(n, f, nx, nz, p, feat, nrm, pen):
    """Insert contact (feature f, normal, depth p) into the two deepest; returns the count."""
    if n == 2:
        if p <= pen[1]:
            return 2
        n = 1
    j = n
    if n == 1 and p > pen[0]:
        feat[1] = feat[0]
        nrm[1, 0] = nrm[0, 0]
        nrm[1, 1] = nrm[0, 1]
        pen[1] = pen[0]
        j = 0
    feat[j] = f
    nrm[j, 0] = nx
    nrm[j, 1] = nz
    pen[j] = p
    return n + 1


@numba.njit(cache=True)
def _match_slots(slots, k, nr, feat, fsh):
    """Rows of fsh (feature, xi_x, xi_z) for shoe k's nr (<= 2) new road contacts from its two
    old slots (same feature first, then the unused one, else zero); the slots are cleared."""
    f0 = slots[k, 0, 0]
    f1 = slots[k, 1, 0]
    src0 = -1
    src1 = -1
    if nr > 0:
        src0 = 0 if f0 == feat[0] else (1 if f1 == feat[0] else -1)
    if nr > 1:
        src1 = 0 if (f0 == feat[1] and src0 != 0) else (1 if (f1 == feat[1] and src0 != 1) else -1)
    # unmatched contacts take a left-over slot that held a contact
    if nr > 0 and src0 < 0:
        if f0 >= 0.0 and src1 != 0:
            src0 = 0
        elif f1 >= 0.0 and src1 != 1:
            src0 = 1
    if nr > 1 and src1 < 0:
        if f0 >= 0.0 and src0 != 0:
            src1 = 0
        elif f1 >= 0.0 and src0 != 1:
            src1 = 1
    for j in range(nr):
        src = src0 if j == 0 else src1
        fsh[j, 0] = feat[j]
        if src >= 0:
            fsh[j, 1] = slots[k, src, 1]
            fsh[j, 2] = slots[k, src, 2]
        else:
            fsh[j, 1] = 0.0
            fsh[j, 2] = 0.0
    for o in range(_SLOTS):
        slots[k, o, 0] = -1.0
        slots[k, o, 1] = 0.0
        slots[k, o, 2] = 0.0


@numba.njit(cache=True)
def _hinge_solve(sh, n, par, h, erp, dmat, umat, rhs, lam, arm):
    """Hinge impulses making every hinge's relative velocity -erp C / h; applied to sh's velocities.

    Hinge k joins shoe k's front end (arm a_k = R_k (p/2, 0)) to shoe k+1's rear end
    (-a_{k+1}); its rows have Jacobian [I, perp(a_k)] on shoe k and [-I, perp(a_{k+1})] on
    shoe k+1, so A = J M^-1 J^T is cyclic block tridiagonal: D_k = 2/m I + (P_k P_k^T +
    P_{k+1} P_{k+1}^T) / I_s, A_{k,k+1} = -1/m I + P_{k+1} P_{k+1}^T / I_s (P_k = perp(a_k)).
    Solved by block elimination of hinges 0..n-2 with hinge n-1 as the border.
    """
    im = 1.0 / par[P_MSH]
    ii = 1.0 / par[P_ISH]
    half = par[P_HALF]
    for k in range(n):
        a = sh[k, 2]
        arm[k, 0] = -half * math.sin(a)  # perp(a_k) = (-a_z, a_x)
        arm[k, 1] = half * math.cos(a)
    for k in range(n):
        k1 = (k + 1) % n
        ax = arm[k, 1]
        az = -arm[k, 0]
        bx = arm[k1, 1]
        bz = -arm[k1, 0]
        # gap C and its rate J v
        cgx = sh[k, 0] + ax - (sh[k1, 0] - bx)
        cgz = sh[k, 1] + az - (sh[k1, 1] - bz)
        vx = sh[k, 3] + sh[k, 5] * arm[k, 0] - sh[k1, 3] + sh[k1, 5] * arm[k1, 0]
        vz = sh[k, 4] + sh[k, 5] * arm[k, 1] - sh[k1, 4] + sh[k1, 5] * arm[k1, 1]
        rhs[k, 0] = -(vx + erp * cgx / h)
        rhs[k, 1] = -(vz + erp * cgz / h)
        p0x = arm[k, 0]
        p0z = arm[k, 1]
        p1x = arm[k1, 0]
        p1z = arm[k1, 1]
        dmat[k, 0] = 2.0 * im + ii * (p0x * p0x + p1x * p1x)
        dmat[k, 1] = ii * (p0x * p0z + p1x * p1z)
        dmat[k, 2] = dmat[k, 1]
        dmat[k, 3] = 2.0 * im + ii * (p0z * p0z + p1z * p1z)
        umat[k, 0] = -im + ii * p1x * p1x
        umat[k, 1] = ii * p1x * p1z
        umat[k, 2] = ii * p1z * p1x
        umat[k, 3] = -im + ii * p1z * p1z
    # unknowns 0..n-2 with three right-hand sides: r, and the border columns B (B_0 = A_{0,n-1}
    # = U_{n-1}^T, B_{n-2} = U_{n-2}); lam[:, 0:2] <- T^-1 r, lam[:, 2:6] <- T^-1 B (2 x 2 per row)
    m = n - 1
    # forward elimination: D'_k = D_k - U_{k-1}^T D'_{k-1}^-1 U_{k-1}
    # store D'_k^-1 in dmat, and the eliminated right-hand sides in lam
    for k in range(m):
        d0 = dmat[k, 0]
        d1 = dmat[k, 1]
        d2 = dmat[k, 2]
        d3 = dmat[k, 3]
        r0 = rhs[k, 0]
        r1 = rhs[k, 1]
        # border column block of row k: B_k (2 x 2, row-major)
        if k == 0:
            b0 = umat[m, 0]
            b1 = umat[m, 2]
            b2 = umat[m, 1]
            b3 = umat[m, 3]
        else:
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            b3 = 0.0
        if k == m - 1:
            b0 += umat[k, 0]
            b1 += umat[k, 1]
            b2 += umat[k, 2]
            b3 += umat[k, 3]
        if k > 0:
            # L = U_{k-1}^T, with E = D'_{k-1}^-1 U_{k-1} kept in umat-style scratch (arm2 below)
            u0 = umat[k - 1, 0]
            u1 = umat[k - 1, 1]
            u2 = umat[k - 1, 2]
            u3 = umat[k - 1, 3]
            e0 = dmat[k - 1, 0] * u0 + dmat[k - 1, 1] * u2
            e1 = dmat[k - 1, 0] * u1 + dmat[k - 1, 1] * u3
            e2 = dmat[k - 1, 2] * u0 + dmat[k - 1, 3] * u2
            e3 = dmat[k - 1, 2] * u1 + dmat[k - 1, 3] * u3
            # D'_k = D_k - U^T E
            d0 -= u0 * e0 + u2 * e2
            d1 -= u0 * e1 + u2 * e3
            d2 -= u1 * e0 + u3 * e2
            d3 -= u1 * e1 + u3 * e3
            # rhs'_k = rhs_k - U^T D'^-1 rhs'_{k-1}: with y = D'^-1 rhs'_{k-1}
            y0 = lam[k - 1, 0]
            y1 = lam[k - 1, 1]
            r0 -= u0 * y0 + u2 * y1
            r1 -= u1 * y0 + u3 * y1
            y0 = lam[k - 1, 2]
            y1 = lam[k - 1, 3]
            y2 = lam[k - 1, 4]
            y3 = lam[k - 1, 5]
            b0 -= u0 * y0 + u2 * y2
            b1 -= u0 * y1 + u2 * y3
            b2 -= u1 * y0 + u3 * y2
            b3 -= u1 * y1 + u3 * y3
        det = d0 * d3 - d1 * d2
        i0 = d3 / det
        i1 = -d1 / det
        i2 = -d2 / det
        i3 = d0 / det
        dmat[k, 0] = i0
        dmat[k, 1] = i1
        dmat[k, 2] = i2
        dmat[k, 3] = i3
        # keep D'^-1 rhs' and D'^-1 B' (for the next row and the back substitution)
        lam[k, 0] = i0 * r0 + i1 * r1
        lam[k, 1] = i2 * r0 + i3 * r1
        lam[k, 2] = i0 * b0 + i1 * b2
        lam[k, 3] = i0 * b1 + i1 * b3
        lam[k, 4] = i2 * b0 + i3 * b2
        lam[k, 5] = i2 * b1 + i3 * b3
    # back substitution: x_k = D'^-1 rhs'_k - D'^-1 U_k x_{k+1}, for both r and B columns
    for k in range(m - 2, -1, -1):
        u0 = umat[k, 0]
        u1 = umat[k, 1]
        u2 = umat[k, 2]
        u3 = umat[k, 3]
        i0 = dmat[k, 0]
        i1 = dmat[k, 1]
        i2 = dmat[k, 2]
        i3 = dmat[k, 3]
        # w = U_k x_{k+1}
        w0 = u0 * lam[k + 1, 0] + u1 * lam[k + 1, 1]
        w1 = u2 * lam[k + 1, 0] + u3 * lam[k + 1, 1]
        lam[k, 0] -= i0 * w0 + i1 * w1
        lam[k, 1] -= i2 * w0 + i3 * w1
        w0 = u0 * lam[k + 1, 2] + u1 * lam[k + 1, 4]
        w1 = u2 * lam[k + 1, 2] + u3 * lam[k + 1, 4]
        lam[k, 2] -= i0 * w0 + i1 * w1
        lam[k, 4] -= i2 * w0 + i3 * w1
        w0 = u0 * lam[k + 1, 3] + u1 * lam[k + 1, 5]
        w1 = u2 * lam[k + 1, 3] + u3 * lam[k + 1, 5]
        lam[k, 3] -= i0 * w0 + i1 * w1
        lam[k, 5] -= i2 * w0 + i3 * w1
    # the border hinge n-1: (D_{n-1} - B^T T^-1 B) y = r_{n-1} - B^T T^-1 r, B^T rows from
    # A_{n-1,0} = U_{n-1} and A_{n-1,n-2} = U_{n-2}^T
    s0 = rhs[m, 0]
    s1 = rhs[m, 1]
    # D_{n-1} (not overwritten: the loop above ran to m-1)
    g0 = dmat[m, 0]
    g1 = dmat[m, 1]
    g2 = dmat[m, 2]
    g3 = dmat[m, 3]
    # contributions of row 0 (U_{n-1}) and row n-2 (U_{n-2}^T)
    for side in range(2):
        if side == 0:
            kk = 0
            c0 = umat[m, 0]
            c1 = umat[m, 1]
            c2 = umat[m, 2]
            c3 = umat[m, 3]
        else:
            kk = m - 1
            c0 = umat[m - 1, 0]
            c1 = umat[m - 1, 2]
            c2 = umat[m - 1, 1]
            c3 = umat[m - 1, 3]
        s0 -= c0 * lam[kk, 0] + c1 * lam[kk, 1]
        s1 -= c2 * lam[kk, 0] + c3 * lam[kk, 1]
        g0 -= c0 * lam[kk, 2] + c1 * lam[kk, 4]
        g1 -= c0 * lam[kk, 3] + c1 * lam[kk, 5]
        g2 -= c2 * lam[kk, 2] + c3 * lam[kk, 4]
        g3 -= c2 * lam[kk, 3] + c3 * lam[kk, 5]
    det = g0 * g3 - g1 * g2
    y0 = (g3 * s0 - g1 * s1) / det
    y1 = (-g2 * s0 + g0 * s1) / det
    lam[m, 0] = y0
    lam[m, 1] = y1
    for k in range(m):
        lam[k, 0] -= lam[k, 2] * y0 + lam[k, 3] * y1
        lam[k, 1] -= lam[k, 4] * y0 + lam[k, 5] * y1
    # apply: shoe k gets +lam_k (hinge k, its front) and -lam_{k-1} (hinge k-1, its rear)
    for k in range(n):
        kp = (k - 1) % n
        lx = lam[k, 0] - lam[kp, 0]
        lz = lam[k, 1] - lam[kp, 1]
        sh[k, 3] += im * lx
        sh[k, 4] += im * lz
        sh[k, 5] += ii * (arm[k, 0] * (lam[k, 0] + lam[kp, 0]) + arm[k, 1] * (lam[k, 1] + lam[kp, 1]))


@numba.njit(cache=True)
def _substep(work, sh, slots, hf, par, road, convex, zmax, h, f_cyl, f_t, scr_mass, scr_bias, jx, jz, qv, cx, cz,
             crad, ckind, fsh, feat, nrm, pen, dmat, umat, rhs, lam, arm, cols, lamh, active):
    """One sub-step of h (s) with cylinder forces f_cyl (N) and tension cylinder force f_t (N)."""
    st = work[W_ST:W_ST + 18]
    gx = work[W_G:W_G + 4]
    n = sh.shape[0]
    px = road[0]
    pz = road[1]
    r = par[P_RSH]
    kc = par[P_KC]
    cc = par[P_CC]
    kt = par[P_KT]
    ct = par[P_CT]
    mu = par[P_MU]
    g = par[P_G]
    for i in range(_NG):
        qv[i] = 0.0
    for i in range(6):
        work[W_WF + i] = 0.0
        qv[3 + i] = -f_cyl[i]
    qv[9] = -f_t
    for i in range(6):
        work[W_IDF + i] = 0.0
    # traction moved to the track's ground side (the motor force of the last sub-step)
    qv[2] += -par[P_LEVER] * math.cos(st[2]) * work[W_DRIVE]
    _circles(st, gx, par, cx, cz, crad, ckind)
    nc = cx.shape[0]
    sprx = cx[7]
    sprz = cz[7]
    cth = math.cos(st[2])
    sth = math.sin(st[2])
    reach_teeth = par[P_RP] + par[P_RTOOTH] + r
    for k in range(n):
        x = sh[k, 0]
        z = sh[k, 1]
        vx = sh[k, 3]
        vz = sh[k, 4]
        om = sh[k, 5]
        fx = 0.0
        fz = -par[P_MSH] * g
        tq = 0.0
        # road; each contact's tangential displacement comes from the slot of the same road
        # feature, else from a slot left over (a shoe sliding from a face onto a corner)
        nr = _road_contacts(x, z, r, px, pz, convex, zmax, feat, nrm, pen)
        _match_slots(slots, k, nr, feat, fsh)
        for j in range(nr):
            nx = nrm[j, 0]
            nz = nrm[j, 1]
            # velocity of the shoe's material point at the contact (c - r n)
            pvx = vx + om * r * nz
            pvz = vz - om * r * nx
            vn = pvx * nx + pvz * nz
            fn = kc * pen[j] - cc * vn
            if fn <= 0.0:
                continue
            tvx = pvx - vn * nx
            tvz = pvz - vn * nz
            xi_x = fsh[j, 1]
            xi_z = fsh[j, 2]
            xin = xi_x * nx + xi_z * nz
            xi_x += h * tvx - xin * nx
            xi_z += h * tvz - xin * nz
            ftx = -kt * xi_x - ct * tvx
            ftz = -kt * xi_z - ct * tvz
            ft = math.sqrt(ftx * ftx + ftz * ftz)
            cap = mu * fn
            if ft > cap:
                ftx *= cap / ft
                ftz *= cap / ft
                xi_x = -ftx / kt
                xi_z = -ftz / kt
            slots[k, j, 0] = fsh[j, 0]
            slots[k, j, 1] = xi_x
            slots[k, j, 2] = xi_z
            fx += fn * nx + ftx
            fz += fn * nz + ftz
            work[W_RDF] += fn * nx + ftx
            work[W_RDF + 1] += fn * nz + ftz
            tq += -r * (nx * ftz - nz * ftx)
        # hull-side discs (frictionless); teeth only near the sprocket
        near_spr = (x - sprx) ** 2 + (z - sprz) ** 2 < reach_teeth * reach_teeth
        for j in range(nc):
            if j >= N_CIRCLES_FIXED and not near_spr:
                break
            rr = crad[j]
            dx = x - cx[j]
            if dx > rr or dx < -rr:
                continue
            dz = z - cz[j]
            if dz > rr or dz < -rr:
                continue
            d2 = dx * dx + dz * dz
            if d2 >= rr * rr or d2 == 0.0:
                continue
            dist = math.sqrt(d2)
            nx = dx / dist
            nz = dz / dist
            kind = ckind[j]
            # contact point on the hull-side body's surface
            ppx = x - r * nx
            ppz = z - r * nz
            bvx, bvz = _body_velocity(kind, ppx, ppz, st, gx, cth, sth, sprx, sprz)
            vn = (vx - bvx) * nx + (vz - bvz) * nz
            fn = kc * (rr - dist) - cc * vn
            if fn <= 0.0:
                continue
            fx += fn * nx
            fz += fn * nz
            _hull_force(qv, -fn * nx, -fn * nz, ppx, ppz, kind, st, cth, sth, sprx, sprz)
            if kind < 6:
                work[W_WF + kind] += fn
            elif kind == 6:
                work[W_IDF] -= fn * nx
                work[W_IDF + 1] -= fn * nz
            else:
                work[W_SPF] -= fn * nx
                work[W_SPF + 1] -= fn * nz
        sh[k, 3] = vx + h * fx / par[P_MSH]
        sh[k, 4] = vz + h * fz / par[P_MSH]
        sh[k, 5] = om + h * tq / par[P_ISH]
    _hinge_solve(sh, n, par, h, par[P_ERP], dmat, umat, rhs, lam, arm)
    for k in range(n):
        hf[k, 0] = lam[k, 0] / h
        hf[k, 1] = lam[k, 1] / h
    _hull_step(work, st, gx, par, h, qv, scr_mass, scr_bias, jx, jz, cols, lamh, active)
    for k in range(n):
        sh[k, 0] += h * sh[k, 3]
        sh[k, 1] += h * sh[k, 4]
        sh[k, 2] += h * sh[k, 5]


@numba.njit(cache=True)
def _hull_step(work, st, gx, par, h, qv, mass, acc, jx, jz, cols, lam, active):
    """The hull multibody's sub-step under generalized forces qv (11): semi-implicit Euler, the
    x speed motor and the travel limits of wheels and idler by projected Gauss-Seidel."""
    _mass_and_bias(st, gx, par, mass, acc, jx, jz)
    # every coordinate takes the shoes' forces (the x motor then supplies the traction)
    for i in range(_NG):
        acc[i] += qv[i]
    cholesky(mass, _NG)
    chol_solve(mass, acc, _NG)
    # coordinates and velocities in the mass matrix's order (X, Z, pitch, q1..q6, d, phi)
    q = np.empty(_NG)
    v = np.empty(_NG)
    for i in range(3):
        q[i] = st[i]
        v[i] = st[3 + i]
    for i in range(6):
        q[3 + i] = st[6 + i]
        v[3 + i] = st[12 + i]
    q[9] = gx[0]
    q[10] = gx[1]
    v[9] = gx[2]
    v[10] = gx[3]
    for i in range(_NG):
        v[i] += h * acc[i]
    # rows: 0 the x motor; 2 j / 2 j + 1 the lower / upper travel limit of coordinate j (3..9)
    erp = par[P_ERP]
    nrow = 1
    active[0] = 0
    for j in range(3, 10):
        if q[j] + h * v[j] < (par[P_QLO] if j < 9 else par[P_DLO]):
            active[nrow] = 2 * j
            nrow += 1
        if q[j] + h * v[j] > (par[P_QHI] if j < 9 else par[P_DHI]):
            active[nrow] = 2 * j + 1
            nrow += 1
    for r in range(nrow):
        col = cols[r]
        for i in range(_NG):
            col[i] = 0.0
        col[active[r] // 2] = 1.0
        chol_solve(mass, col, _NG)
        lam[r] = 0.0
    imp_max = par[P_FMAX] * h
    for _ in range(int(par[P_ITER])):
        for r in range(nrow):
            code = active[r]
            col = cols[r]
            j = code // 2
            if code == 0:
                new = min(max(lam[r] + (par[P_VX] - v[0]) / col[0], -imp_max), imp_max)
            elif code % 2 == 0:
                lo = par[P_QLO] if j < 9 else par[P_DLO]
                tgt = (lo - q[j]) / h * (erp if q[j] < lo else 1.0)
                new = max(lam[r] + (tgt - v[j]) / col[j], 0.0)
            else:
                hi = par[P_QHI] if j < 9 else par[P_DHI]
                tgt = (hi - q[j]) / h * (erp if q[j] > hi else 1.0)
                new = min(lam[r] + (tgt - v[j]) / col[j], 0.0)
            dl = new - lam[r]
            lam[r] = new
            if dl != 0.0:
                for i in range(_NG):
                    v[i] += col[i] * dl
    work[W_DRIVE] = lam[0] / h
    for i in range(_NG):
        q[i] += h * v[i]
    for i in range(3):
        st[i] = q[i]
        st[3 + i] = v[i]
    for i in range(6):
        st[6 + i] = q[3 + i]
        st[12 + i] = v[3 + i]
    gx[0] = q[9]
    gx[1] = q[10]
    gx[2] = v[9]
    gx[3] = v[10]


@numba.njit(cache=True)
def chain_do_step(work, par, road, convex, law, n, h, t, law_on, t_law):
    """n physics steps of h (s) from time t (s) on the packed arrays of ChainDynamics.

    work: the band layout (state, inputs u, mean applied forces, outputs) then the chain's
    own state (W_* offsets above); par: parameters (P_*); road: 2 x m polyline (m) with its
    convex-corner flags; law (5 x 7: rate, stiffness, damping, x_ref, v_ref) applies when
    law_on, rate counted from t_law (s), evaluated at each sub-step's middle.
    """
    st = work[W_ST:W_ST + 18]
    u = work[W_U:W_U + 7]
    applied = work[W_APPLIED:W_APPLIED + 7]
    gx = work[W_G:W_G + 4]
    ns = (work.shape[0] - W_SHOES) // _PER_SHOE
    sh, slots, hf = _shoe_views(work, ns)
    nsub = max(1, int(math.ceil(h / par[P_HSUB] - 1e-9)))
    hs = h / nsub
    nt = int(par[P_NTEETH])
    nc = N_CIRCLES_FIXED + nt
    mass = np.empty((_NG, _NG))
    bias = np.empty(_NG)
    jx = np.empty(_NG)
    jz = np.empty(_NG)
    qv = np.empty(_NG)
    cx = np.empty(nc)
    cz = np.empty(nc)
    crad = np.empty(nc)
    ckind = np.empty(nc, dtype=np.int64)
    fsh = np.empty((2, 3))
    feat = np.empty(2)
    nrm = np.empty((2, 2))
    pen = np.empty(2)
    dmat = np.empty((ns, 4))
    umat = np.empty((ns, 4))
    rhs = np.empty((ns, 2))
    lam = np.empty((ns, 6))
    arm = np.empty((ns, 2))
    cols = np.empty((15, _NG))
    lamh = np.empty(15)
    active = np.empty(15, dtype=np.int64)
    f = np.empty(6)
    zmax = road[1].max()
    for i in range(7):
        applied[i] = 0.0
    vz0 = st[4]
    w0 = st[5]
    half = 0.5 * hs
    for k in range(n):
        for j in range(nsub):
            if law_on:
                tau = t + k * h + (j + 0.5) * hs - t_law
                ft = law_forces(u, law, tau, half, st, gx[0] - par[P_D0], gx[2], f)
            else:
                for i in range(6):
                    f[i] = u[i]
                ft = u[6]
            for i in range(6):
                applied[i] += f[i]
            applied[6] += ft
            _substep(work, sh, slots, hf, par, road, convex, zmax, hs, f, ft, mass, bias, jx, jz, qv, cx, cz, crad,
                     ckind, fsh, feat, nrm, pen, dmat, umat, rhs, lam, arm, cols, lamh, active)
    for i in range(7):
        applied[i] /= n * nsub
    hn = n * h
    fill_chain_outputs(work, par, (st[4] - vz0) / hn, (st[5] - w0) / hn)


@numba.njit(cache=True)
def _shoe_views(work, ns):
    """Views of the work vector: shoe states (ns x 6), friction slots (ns x 2 x 3), hinge forces (ns x 2)."""
    a = W_SHOES + ns * _SHOE_W
    b = a + ns * _SLOTS * _SLOT_W
    return (work[W_SHOES:a].reshape(ns, _SHOE_W), work[a:b].reshape(ns, _SLOTS, _SLOT_W),
            work[b:b + 2 * ns].reshape(ns, 2))


@numba.njit(cache=True)
def fill_chain_outputs(work, par, az, pitch_acc):
    """The output vector (band_dynamics.OUT order) from the state and the last contact forces."""
    st = work[W_ST:W_ST + 18]
    out = work[W_OUT:W_OUT + N_OUT]
    for i in range(6):
        out[2 * i] = st[6 + i]
        out[2 * i + 1] = st[12 + i]
    out[12] = work[W_G] - par[P_D0]
    out[13] = work[W_G + 2]
    out[14] = st[0]
    out[15] = st[3]
    out[16] = st[1] - par[P_Z0]
    out[17] = st[4]
    out[18] = az
    out[19] = st[2]
    out[20] = st[5]
    out[21] = pitch_acc
    for i in range(6):
        out[22 + i] = work[W_WF + i]
    # both runs leave the idler (wrapped by ~180 deg): the shoes' resultant on it is 2 T
    out[28] = 0.5 * math.sqrt(work[W_IDF] ** 2 + work[W_IDF + 1] ** 2)


def resultants(work: np.ndarray) -> dict[str, tuple[float, float]]:
    """Resultant forces (fx, fz; N) of the last sub-step: the shoes' on the idler and on the
    sprocket, the road's on the shoes."""
    return {"idler": (float(work[W_IDF]), float(work[W_IDF + 1])),
            "sprocket": (float(work[W_SPF]), float(work[W_SPF + 1])),
            "road": (float(work[W_RDF]), float(work[W_RDF + 1]))}


class ChainDynamics:
    """Packed arrays of one numba chain (built once per chassis): ``work`` (W_* offsets; ``st``,
    ``u``, ``applied``, ``out``, ``g``, ``shoes`` views), ``par``, the road and the force law.

    params: ChassisParameters; px, pz, convex: the road polyline (m) and its convex flags;
    n_shoes: number of shoes.
    """

    def __init__(self, params, px: np.ndarray, pz: np.ndarray, convex: np.ndarray, n_shoes: int) -> None:
        from chassis.urdf import IDLER_TRAVEL_M, sprocket_tooth_radius

        p = params
        par = np.zeros(N_PAR)
        par[P_M] = p.hull_mass_kg
        par[P_I] = p.pitch_inertia_kgm2
        mw = p.wheel_assembly_mass_kg
        par[P_MW] = mw
        par[P_IW] = 0.5 * mw * p.wheel_radius_m ** 2  # as chassis.urdf
        par[P_MI] = p.idler_mass_kg
        par[P_II] = 0.5 * p.idler_mass_kg * p.idler_radius_m ** 2
        par[P_MS] = p.sprocket_mass_kg
        rp = p.sprocket_pitch_radius_m
        par[P_IS] = 0.5 * p.sprocket_mass_kg * rp ** 2
        par[P_EPS] = 1e-3
        par[P_G] = p.gravity_m_per_s2
        par[P_ZC] = p.wheel_centre_z_m
        par[P_IX], par[P_IZ] = p.idler_x_m, p.idler_z_m
        par[P_SX], par[P_SZ] = p.sprocket_x_m, p.sprocket_z_m
        par[P_RW] = p.wheel_radius_m
        par[P_RI] = p.idler_radius_m
        t = p.shoe_thickness_m
        par[P_RCORE] = rp * math.cos(math.pi / p.sprocket_teeth) - 0.5 * t  # as chassis.urdf
        par[P_RP] = rp
        par[P_RTOOTH] = sprocket_tooth_radius(p)
        par[P_NTEETH] = p.sprocket_teeth
        ms = p.shoe_mass_kg
        lx = p.sprocket_pitch_m - 0.03  # the URDF plate's length (a 30 mm gap at each hinge)
        par[P_MSH] = ms
        par[P_ISH] = ms * (lx * lx + t * t) / 12.0
        par[P_HALF] = 0.5 * p.sprocket_pitch_m
        par[P_RSH] = 0.5 * t
        par[P_KC] = p.chain_contact_stiffness_n_per_m
        par[P_CC] = p.chain_contact_damping_ns_per_m
        par[P_KT] = p.chain_contact_stiffness_n_per_m
        par[P_CT] = p.chain_contact_damping_ns_per_m
        par[P_MU] = p.track_friction
        par[P_VX] = p.speed_m_per_s
        par[P_FMAX] = p.drive_force_max_n
        par[P_LEVER] = p.wheel_centre_z_m + p.static_compression_m - (p.wheel_radius_m + t)
        par[P_QLO], par[P_QHI] = p.wheel_travel_min_m, p.wheel_travel_max_m
        par[P_DLO], par[P_DHI] = -IDLER_TRAVEL_M, IDLER_TRAVEL_M
        par[P_ERP] = p.constraint_erp
        par[P_ITER] = p.solver_iterations
        par[P_HSUB] = p.chain_substep_max_s
        par[P_WX:P_WX + 6] = p.wheel_x_m
        self.par = par
        self.road = np.ascontiguousarray(np.stack([px, pz]), dtype=np.float64)
        self.convex = np.ascontiguousarray(convex, dtype=np.int64)
        self.law = np.zeros((5, 7))
        self.n_shoes = n_shoes
        self.work = np.zeros(W_SHOES + n_shoes * _PER_SHOE)
        w = self.work
        self.st, self.u, self.applied = w[W_ST:W_ST + 18], w[W_U:W_U + 7], w[W_APPLIED:W_APPLIED + 7]
        self.out = w[W_OUT:W_OUT + N_OUT]
        self.g = w[W_G:W_G + 4]
        self.shoes, slots, self.hinge_forces = _shoe_views(w, n_shoes)
        slots[:, :, 0] = -1.0

    def set_references(self, z0: float, d0: float) -> None:
        """Initial hull z (m) and idler position (m): hull.z and tension.displacement count from them."""
        self.par[P_Z0] = z0
        self.par[P_D0] = d0

    def step(self, n: int, h: float, t: float, law_on: bool, t_law: float) -> None:
        """n physics steps of h (s) from t (s) (see chain_do_step)."""
        chain_do_step(self.work, self.par, self.road, self.convex, self.law, n, h, t, law_on, t_law)

    def fill_outputs(self) -> None:
        """Outputs of the current state before any step (accelerations zero)."""
        fill_chain_outputs(self.work, self.par, 0.0, 0.0)

    def mass_and_bias(self) -> tuple[np.ndarray, np.ndarray]:
        """The hull multibody's mass matrix (11 x 11) and G - C (11) at the current state, in the
        coordinates (X, Z, pitch, q1..q6, d, phi) (for tests against PyBullet's)."""
        mass, bias = np.empty((_NG, _NG)), np.empty(_NG)
        _mass_and_bias(self.st, self.g, self.par, mass, bias, np.empty(_NG), np.empty(_NG))
        return mass, bias

    def hinge_gaps(self) -> np.ndarray:
        """Distance (m) between the two ends meeting at each hinge."""
        sh = self.shoes
        half = self.par[P_HALF]
        front = sh[:, :2] + half * np.stack([np.cos(sh[:, 2]), np.sin(sh[:, 2])], axis=1)
        rear = sh[:, :2] - half * np.stack([np.cos(sh[:, 2]), np.sin(sh[:, 2])], axis=1)
        return np.linalg.norm(front - np.roll(rear, -1, axis=0), axis=1)
