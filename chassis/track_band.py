"""Band track: the fast track fidelity, a tensioned band around the wheels, no shoes.

What it keeps (and how):
- The band's outline: each load wheel, the idler and the sprocket as a circle (wheel
  radius + band thickness), joined by straight spans tangent to consecutive circles
  (front run idler -> wheel 1, spans wheel i -> wheel i+1, rear run wheel 6 -> sprocket).
- Contact with the road as a penalty force normal to the road (stiffness and damping in
  ChassisParameters): circles against road faces and convex road corners.
- Bridging: a convex road corner between two circles pushes the span; the span is a
  string under the band tension T, so it carries F = T (sin a1 + sin a2) (a1, a2 the
  deflection angles of the two halves) plus a damping term, shared by the two ends as
  the string geometry dictates. This is what carries the vehicle up a 200 mm step (the
  front run acts as a ramp) where bare wheels stall.
- Track tension as a force: T = band_tension_per_tension_force x tension.force (input);
  the idler stays fixed in the hull, its displacement output is the one that keeps the
  band length constant (half the change of the centre-polygon length), kinematic only.
- Tension on the wheels: a wheel the band wraps from below is pulled along both spans
  leaving it with T (the end wheels up towards idler and sprocket), if it reaches past the
  line its neighbours' band would take; the hull takes the
  reaction at idler and sprocket. This loads the suspension by ~2 T sin(run angle), as
  the chain does; and the weight of the top run, idler and sprocket hangs on the hull there.
Not kept: the rest of the band's mass, shoe chatter, slack-track dynamics (the tension is set, not solved). Contacts are frictionless: traction is what the speed control
supplies, applied on a horizontal line at the band's ground side (see TrackedChassis).

Frames and signs: world x forward, z up; hull pitch th nose-up positive; a hull-frame point
(hx, hz) is at world (X + hx cos th - hz sin th, Z + hx sin th + hz cos th). Suspension
joint coordinate q is compression positive (wheel up along hull z). Generalized forces
are returned for the joints (x, z, pitch, wheel 1..6): Q_x (N), Q_z (N), Q_pitch (N m,
nose-up positive), Q_i (N, positive pushes the wheel up). Units SI.
"""
from __future__ import annotations

import math

import numba
import numpy as np

from chassis.params import ChassisParameters

__all__ = ["BandGeometry", "band_forces", "convex_vertices"]

# circle indices: 0..5 wheels, 6 idler, 7 sprocket; the lower run, rear to front
_LOWER_RUN = np.array([7, 5, 4, 3, 2, 1, 0, 6], dtype=np.int64)


class BandGeometry:
    """Hull-frame circles of the band outline (m); body index per circle (-1 = hull)."""

    __slots__ = ("hx", "hz0", "radius", "body", "lower_run", "ground_lever_z", "top_weight")

    def __init__(self, params: ChassisParameters) -> None:
        p = params
        t = p.shoe_thickness_m
        self.hx = np.array(list(p.wheel_x_m) + [p.idler_x_m, p.sprocket_x_m], dtype=float)
        self.hz0 = np.array([p.wheel_centre_z_m] * 6 + [p.idler_z_m, p.sprocket_z_m], dtype=float)
        self.radius = np.array([p.wheel_radius_m + t] * 6
                               + [p.idler_radius_m + t, p.sprocket_pitch_radius_m + 0.5 * t], dtype=float)
        self.body = np.array([0, 1, 2, 3, 4, 5, -1, -1], dtype=np.int64)
        self.lower_run = _LOWER_RUN.copy()
        #: hull-frame z of the band's ground side (where traction acts), m
        self.ground_lever_z = p.wheel_centre_z_m + p.static_compression_m - (p.wheel_radius_m + t)
        #: weight hung on idler and sprocket besides the hull, N: the top run (idler to
        #: sprocket, shoe_mass per pitch) and the idler and sprocket themselves, as in the chain
        self.top_weight = ((p.shoe_mass_kg / p.sprocket_pitch_m * abs(p.idler_x_m - p.sprocket_x_m)
                            + p.idler_mass_kg + p.sprocket_mass_kg) * p.gravity_m_per_s2)


def convex_vertices(px: np.ndarray, pz: np.ndarray) -> np.ndarray:
    """Flags (1/0) of the road polyline's convex (upward-pointing) corners."""
    flags = np.zeros(len(px), dtype=np.int64)
    for k in range(1, len(px) - 1):
        d1x, d1z = px[k] - px[k - 1], pz[k] - pz[k - 1]
        d2x, d2z = px[k + 1] - px[k], pz[k + 1] - pz[k]
        cross = d1x * d2z - d1z * d2x
        n1 = math.hypot(d1x, d1z) * math.hypot(d2x, d2z)
        if cross < -1e-9 * n1:
            flags[k] = 1
    return flags


@numba.njit(cache=True, fastmath=False)
def band_forces(state, f_cyl, tension, top_weight, hx, hz0, rad, body, lower_run, ground_lever_z,
                px, pz, convex, k_c, c_c, c_span, out_q, out_wheel_force, out_idler):
    """Generalized forces of band contacts, suspension forces and traction lever (in place).

    state: X, Z, th, vx, vz, w, q1..q6, qd1..qd6 (m, rad, m/s, rad/s); f_cyl: cylinder forces
    (N, compression positive); tension: band tension T (N); top_weight: weight of the top
    run (N), hung half on the idler, half on the sprocket; hx, hz0, rad, body: circles;
    lower_run: circle order rear -> front; ground_lever_z: hull-frame z of traction (m);
    px, pz: road polyline (m); convex: corner flags; k_c (N/m), c_c (N s/m): penalty contact;
    c_span (N s/m): span damping. Writes out_q[9] (x, z, pitch, wheels), out_wheel_force[6]
    (N, magnitude of road force reaching each wheel), out_idler[2] (band-length idler
    displacement m and velocity m/s, compression positive).
    """
    X = state[0]
    Z = state[1]
    th = state[2]
    vx = state[3]
    vz = state[4]
    w = state[5]
    c = math.cos(th)
    s = math.sin(th)
    ezx = -s
    ezz = c
    nc = hx.shape[0]
    cx = np.empty(nc)
    cz = np.empty(nc)
    cvx = np.empty(nc)
    cvz = np.empty(nc)
    for j in range(nc):
        hz = hz0[j]
        b = body[j]
        if b >= 0:
            hz += state[6 + b]
        rx = hx[j] * c - hz * s
        rz = hx[j] * s + hz * c
        cx[j] = X + rx
        cz[j] = Z + rz
        cvx[j] = vx - w * rz
        cvz[j] = vz + w * rx
        if b >= 0:
            cvx[j] += state[12 + b] * ezx
            cvz[j] += state[12 + b] * ezz
    for i in range(9):
        out_q[i] = 0.0
    for i in range(6):
        out_wheel_force[i] = 0.0
        out_q[3 + i] = -f_cyl[i]
    npts = px.shape[0]

    # circles against road faces (segment interiors; the start vertex too unless convex)
    for j in range(nc):
        r = rad[j]
        for k in range(npts - 1):
            if px[k + 1] < cx[j] - r or px[k] > cx[j] + r:
                continue
            dx = px[k + 1] - px[k]
            dz = pz[k + 1] - pz[k]
            ll = dx * dx + dz * dz
            t = ((cx[j] - px[k]) * dx + (cz[j] - pz[k]) * dz) / ll
            if t >= 1.0 or t < 0.0 or (t == 0.0 and convex[k] == 1):
                continue
            inv = 1.0 / math.sqrt(ll)
            nx = -dz * inv
            nz = dx * inv
            sd = (cx[j] - px[k]) * nx + (cz[j] - pz[k]) * nz
            pen = r - sd
            if pen <= 0.0:
                continue
            pen_rate = -(cvx[j] * nx + cvz[j] * nz)
            f = k_c * pen + c_c * pen_rate
            if f <= 0.0:
                continue
            _apply(f * nx, f * nz, cx[j] - r * nx, cz[j] - r * nz, body[j], X, Z, ezx, ezz, out_q, out_wheel_force, True)

    # convex road corners: against the circles (stiff penalty, a corner never passes a wheel),
    # and against the deepest span (the band string, tension-limited); when a corner pinches
    # the band against a wheel both act, so the force stays continuous as it reaches the wheel
    nl = lower_run.shape[0]
    for k in range(1, npts - 1):
        if convex[k] == 0:
            continue
        vxk = px[k]
        vzk = pz[k]
        for j in range(nc):
            r = rad[j]
            ddx = cx[j] - vxk
            ddz = cz[j] - vzk
            if abs(ddx) > r or abs(ddz) > r:
                continue
            dist = math.sqrt(ddx * ddx + ddz * ddz)
            pen = r - dist
            if pen <= 0.0 or dist == 0.0:
                continue
            nx = ddx / dist
            nz = ddz / dist
            # inside the corner's normal cone, else a face contact handles it
            if nx * (px[k] - px[k - 1]) + nz * (pz[k] - pz[k - 1]) < 0.0:
                continue
            if nx * (px[k + 1] - px[k]) + nz * (pz[k + 1] - pz[k]) > 0.0:
                continue
            pen_rate = -(cvx[j] * nx + cvz[j] * nz)
            f = k_c * pen + c_c * pen_rate
            if f > 0.0:
                _apply(f * nx, f * nz, vxk, vzk, body[j], X, Z, ezx, ezz, out_q, out_wheel_force, True)
        best = 0.0
        kind = -1
        idx = -1
        bnx = 0.0
        bnz = 0.0
        bs = 0.0
        for m in range(nl - 1):
            a = lower_run[m]
            bb = lower_run[m + 1]
            ux = cx[bb] - cx[a]
            uz = cz[bb] - cz[a]
            ln = math.sqrt(ux * ux + uz * uz)
            ux /= ln
            uz /= ln
            rhx = uz
            rhz = -ux
            sphi = (rad[a] - rad[bb]) / ln
            cphi = math.sqrt(max(0.0, 1.0 - sphi * sphi))
            nx = sphi * ux + cphi * rhx
            nz = sphi * uz + cphi * rhz
            tax = cx[a] + rad[a] * nx
            taz = cz[a] + rad[a] * nz
            tbx = cx[bb] + rad[bb] * nx
            tbz = cz[bb] + rad[bb] * nz
            sx = tbx - tax
            sz = tbz - taz
            sl2 = sx * sx + sz * sz
            sp = ((vxk - tax) * sx + (vzk - taz) * sz) / sl2
            if sp <= 0.0 or sp >= 1.0:
                continue
            d = -((vxk - tax) * nx + (vzk - taz) * nz)
            if d <= best:
                continue
            best = d
            kind = 1
            idx = m
            bnx = nx
            bnz = nz
            bs = sp
        if kind == 1 and tension > 0.0:
            a = lower_run[idx]
            bb = lower_run[idx + 1]
            ux = cx[bb] - cx[a]
            uz = cz[bb] - cz[a]
            span = math.sqrt(ux * ux + uz * uz)
            la = bs * span
            lb = (1.0 - bs) * span
            sa = best / math.sqrt(best * best + la * la)
            sb = best / math.sqrt(best * best + lb * lb)
            vnx = (1.0 - bs) * cvx[a] + bs * cvx[bb]
            vnz = (1.0 - bs) * cvz[a] + bs * cvz[bb]
            d_rate = vnx * bnx + vnz * bnz
            fd = c_span * d_rate
            fa = tension * sa + (1.0 - bs) * fd
            fb = tension * sb + bs * fd
            # the road pushes the band inward (-n); each end takes its share at its tangent point
            if fa > 0.0:
                _apply(-fa * bnx, -fa * bnz, cx[a] + rad[a] * bnx, cz[a] + rad[a] * bnz, body[a], X, Z,
                       ezx, ezz, out_q, out_wheel_force, True)
            if fb > 0.0:
                _apply(-fb * bnx, -fb * bnz, cx[bb] + rad[bb] * bnx, cz[bb] + rad[bb] * bnz, body[bb], X, Z,
                       ezx, ezz, out_q, out_wheel_force, True)

    # tension: the band wrapped under a wheel pulls it along both spans leaving it (tangent
    # directions; up into the hull at the end wheels); the hull takes the reaction where the
    # front and rear runs leave the idler and the sprocket. A wheel the band would leave (inside
    # the line from its neighbours) gets nothing.
    if tension > 0.0:
        for m in range(1, nl - 1):
            j = lower_run[m]
            a = lower_run[m - 1]
            bb = lower_run[m + 1]
            # span a -> j: tangent points on a (p) and on j (q)
            pax, paz, qax, qaz = _tangent(cx[a], cz[a], rad[a], cx[j], cz[j], rad[j])
            # span j -> bb
            qbx, qbz, pbx, pbz = _tangent(cx[j], cz[j], rad[j], cx[bb], cz[bb], rad[bb])
            dax = pax - qax
            daz = paz - qaz
            dbx = pbx - qbx
            dbz = pbz - qbz
            la = math.sqrt(dax * dax + daz * daz)
            lb = math.sqrt(dbx * dbx + dbz * dbz)
            fax = tension * dax / la
            faz = tension * daz / la
            fbx = tension * dbx / lb
            fbz = tension * dbz / lb
            # wrapped only if the circle reaches past the band's line from a to bb; at that
            # limit both spans line up and the pull is zero, so the force stays continuous
            t1x, t1z, t2x, t2z = _tangent(cx[a], cz[a], rad[a], cx[bb], cz[bb], rad[bb])
            ux = t2x - t1x
            uz = t2z - t1z
            lu = math.sqrt(ux * ux + uz * uz)
            if (cx[j] - t1x) * (uz / lu) + (cz[j] - t1z) * (-ux / lu) + rad[j] <= 0.0:
                continue
            _apply(fax, faz, qax, qaz, body[j], X, Z, ezx, ezz, out_q, out_wheel_force, False)
            _apply(fbx, fbz, qbx, qbz, body[j], X, Z, ezx, ezz, out_q, out_wheel_force, False)
            if body[a] < 0:
                _apply(-fax, -faz, pax, paz, -1, X, Z, ezx, ezz, out_q, out_wheel_force, False)
            if body[bb] < 0:
                _apply(-fbx, -fbz, pbx, pbz, -1, X, Z, ezx, ezz, out_q, out_wheel_force, False)
    # the weight of the top run hangs on idler and sprocket
    ji = lower_run[nl - 1]
    js_ = lower_run[0]
    _apply(0.0, -0.5 * top_weight, cx[ji], cz[ji], -1, X, Z, ezx, ezz, out_q, out_wheel_force, False)
    _apply(0.0, -0.5 * top_weight, cx[js_], cz[js_], -1, X, Z, ezx, ezz, out_q, out_wheel_force, False)

    # traction: the speed control holds x; move its line of action from the centre of mass
    # to the band's ground side (traction = -Q_x, at hull-frame z = ground_lever_z)
    lever_z = ground_lever_z * c
    out_q[2] += -lever_z * (-out_q[0])

    # idler displacement that keeps the band length (centre polygon) constant
    length = 0.0
    rate = 0.0
    loop_n = nl
    for m in range(loop_n):
        a = lower_run[m]
        bb = lower_run[(m + 1) % loop_n]
        ux = cx[bb] - cx[a]
        uz = cz[bb] - cz[a]
        ln = math.sqrt(ux * ux + uz * uz)
        length += ln
        rate += (ux * (cvx[bb] - cvx[a]) + uz * (cvz[bb] - cvz[a])) / ln
    out_idler[0] = length
    out_idler[1] = rate


@numba.njit(cache=True)
def _tangent(ax, az, ra, bx, bz, rb):
    """Tangent points (on a, on b) of the band running from circle a to circle b, outside on the right."""
    ux = bx - ax
    uz = bz - az
    ln = math.sqrt(ux * ux + uz * uz)
    ux /= ln
    uz /= ln
    sphi = (ra - rb) / ln
    cphi = math.sqrt(max(0.0, 1.0 - sphi * sphi))
    nx = sphi * ux + cphi * uz
    nz = sphi * uz - cphi * ux
    return ax + ra * nx, az + ra * nz, bx + rb * nx, bz + rb * nz


@numba.njit(cache=True)
def _apply(fx, fz, pxw, pzw, b, X, Z, ezx, ezz, out_q, out_wheel_force, road):
    """Add force (fx, fz) at world point (pxw, pzw) on body b (-1 hull) to the generalized
    forces; road=True also counts it in the wheel's road contact force."""
    out_q[0] += fx
    out_q[1] += fz
    out_q[2] += (pxw - X) * fz - (pzw - Z) * fx
    if b >= 0:
        out_q[3 + b] += fx * ezx + fz * ezz
        if road:
            out_wheel_force[b] += math.sqrt(fx * fx + fz * fz)
