"""Chain track: a closed chain of rigid shoes on revolute hinges around sprocket, idler and load wheels.

Two integrators share the start geometry below (chain_start): ChainNumba runs the chain in
numba (chassis.chain_dynamics, the default), ChainImpl builds it in PyBullet (the reference,
chain_integrator="pybullet"); the rest of this header describes the PyBullet build.
Layout: the hinge line runs around the circles sprocket -> wheel 6 .. wheel 1 -> idler
(counter-clockwise seen with x forward to the right, z up): R + t/2 from the load wheels
(the straight lower run), sqrt((R + t/2)^2 + (p/2)^2) around the idler (a wrapped shoe is
a chord whose middle rests on it) and on the pitch circle around the sprocket. Hinges are placed with
exact chords of `sprocket_pitch_m` and the idler is moved along its cylinder until the
chain closes; that idler position is tension.displacement = 0.
Shoes (default): one rigid body each (maximal coordinates), a capsule across the track
(radius t/2, the track width long: 2 road contact points, not a box's 4), consecutive shoes
joined by two point-to-point constraints at y = +-0.1 m (a hinge about y) with
`chain_link_max_force_n`; joint error reduction `constraint_erp`. Options: box plates
(`chain_shoe_shape`), multibody segments of `chain_segments` (`chain_maximal_coordinates`
False; revolute joints, axis -y: positive bends counter-clockwise). Measured on this
machine (CPU time per 1 ms step, flat, 90 shoes): capsule + rigid bodies ~0.5 ms, box +
rigid bodies ~0.65 ms, capsule + 12 multibody segments ~0.9 ms, box + segments ~1.3 ms.
Everything that turns with the track is spheres (notes: implicit
cylinders and mesh teeth let contact normals run away): load wheels and idler as twin
spheres at +-0.14 m across the track, sprocket core twin spheres under the shoes, each
tooth a sphere of radius 11 mm on the track centre line that sits between shoes at a hinge.
Wheels and idler do not turn (frictionless against the shoes, wheel spin inertia
neglected). Drive: as for the band, the hull's x joint holds the speed (velocity motor) and
the traction it supplies is moved to the track's ground side by a pitch moment (the motor
force of the previous step x the lever); the sprocket turns freely with the chain (a
sprocket speed motor as well would over-constrain the drive: when the chain stretches the
two fight and teeth skip).
Contact groups: the road touches shoes only, shoes touch road and wheels, never each other.
Save/restore (PyBullet): restoreState keeps no contact caches, so before each save and after each
restore every collider is re-registered (caches dropped on both branches); the replay
then differs by ~1e-8 m after a step instead of ~1e-7 (see tests/chassis/test_replay.py).
Road: a plane at z = 0 plus convex prisms for the profile parts above it.
Units SI; frames as in chassis.model.
"""
from __future__ import annotations

import math
import os
import tempfile
from typing import NamedTuple

import numpy as np
import pybullet as pb

from chassis.chain_dynamics import ChainDynamics, resultants
from chassis.params import ChassisParameters
from chassis.track_band import convex_vertices
from chassis.urdf import IDLER_TRAVEL_M, JOINT_IDLER, JOINT_PITCH, JOINT_SPROCKET, JOINT_WHEEL0, JOINT_X

__all__ = ["ChainImpl", "ChainNumba", "ChainStart", "LoopPath", "chain_start", "chain_velocities", "closed_hinges",
           "hinge_points"]

# state vector layout of chassis.model (X, Z, pitch, vx, vz, w, q1..q6, qd1..qd6)
_ST_INDEX = np.array([0, 1, 2, 6, 7, 8, 9, 10, 11, 3, 4, 5, 12, 13, 14, 15, 16, 17])
_GROUND = 1
_SHOE = 2
_WHEEL = 4
_TOOTH_GAP_M = 0.03


class LoopPath:
    """Closed hinge-line path around circles (cx, cz, r) given in counter-clockwise order (m)."""

    def __init__(self, circles: list[tuple[float, float, float]]) -> None:
        n = len(circles)
        self.pieces: list[tuple] = []
        tin: list[tuple[float, float] | None] = [None] * n
        tout: list[tuple[float, float] | None] = [None] * n
        lines = []
        for i in range(n):
            ax, az, ra = circles[i]
            bx, bz, rb = circles[(i + 1) % n]
            dx, dz = bx - ax, bz - az
            ll = math.hypot(dx, dz)
            ux, uz = dx / ll, dz / ll
            rhx, rhz = uz, -ux
            sphi = (ra - rb) / ll
            cphi = math.sqrt(1.0 - sphi * sphi)
            nx, nz = sphi * ux + cphi * rhx, sphi * uz + cphi * rhz
            tout[i] = (nx, nz)
            tin[(i + 1) % n] = (nx, nz)
            lines.append(((ax + ra * nx, az + ra * nz), (bx + rb * nx, bz + rb * nz)))
        # start in the middle of the top run (idler -> sprocket) so no wrap is cut
        order = list(range(n - 1, n)) + list(range(0, n - 1))
        for i in order:
            (p0, p1) = lines[i]
            if i == n - 1:
                mid = (0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1]))
                self.pieces.append(("line", mid, p1))
            else:
                self.pieces.append(("line", p0, p1))
            j = (i + 1) % n
            cx, cz, r = circles[j]
            a0 = math.atan2(tin[j][1], tin[j][0])
            a1 = math.atan2(tout[j][1], tout[j][0])
            while a1 < a0:
                a1 += 2 * math.pi
            self.pieces.append(("arc", (cx, cz), r, a0, a1))
        p0, p1 = lines[n - 1]
        mid = (0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1]))
        self.pieces.append(("line", p0, mid))
        self.lengths = np.array([self._len(pc) for pc in self.pieces])
        self.cum = np.concatenate(([0.0], np.cumsum(self.lengths)))
        self.length = float(self.cum[-1])

    @staticmethod
    def _len(pc: tuple) -> float:
        if pc[0] == "line":
            return math.hypot(pc[2][0] - pc[1][0], pc[2][1] - pc[1][1])
        return pc[2] * (pc[4] - pc[3])

    def point(self, s: float) -> tuple[float, float]:
        """Point (x, z) at arc length s (m, modulo the length)."""
        s = s % self.length
        k = min(int(np.searchsorted(self.cum, s, side="right")) - 1, len(self.pieces) - 1)
        u = s - self.cum[k]
        pc = self.pieces[k]
        if pc[0] == "line":
            f = u / self.lengths[k] if self.lengths[k] > 0 else 0.0
            return (pc[1][0] + f * (pc[2][0] - pc[1][0]), pc[1][1] + f * (pc[2][1] - pc[1][1]))
        a = pc[3] + u / pc[2]
        return (pc[1][0] + pc[2] * math.cos(a), pc[1][1] + pc[2] * math.sin(a))


def hinge_points(path: LoopPath, pitch: float, n: int) -> list[tuple[float, float]]:
    """n hinge points along the path from s = 0, consecutive ones exactly `pitch` apart (m)."""
    return _walk(path, pitch, n)[0]


def _walk(path: LoopPath, pitch: float, n: int) -> tuple[list[tuple[float, float]], float]:
    pts = [path.point(0.0)]
    s = 0.0
    for _ in range(n - 1):
        x0, z0 = pts[-1]
        lo, hi = s, s + 1.2 * pitch
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            x, z = path.point(mid)
            if math.hypot(x - x0, z - z0) < pitch:
                lo = mid
            else:
                hi = mid
        s = 0.5 * (lo + hi)
        pts.append(path.point(s))
    return pts, s


def _circles(p: ChassisParameters, z0: float, q0: float, idler_disp: float) -> list[tuple[float, float, float]]:
    """World circles of the hinge line at zero pitch, hull at (0, z0), counter-clockwise order."""
    t2 = 0.5 * p.shoe_thickness_m
    h2 = (0.5 * p.sprocket_pitch_m) ** 2
    # a wrapped shoe is a chord: its middle (not its hinges) rests on the idler, so the hinges
    # lie on sqrt((R + t/2)^2 + (p/2)^2); on the sprocket they lie on the pitch circle; the load
    # wheels sit on the straight lower run (hinges at R + t/2), their small wraps are ignored
    r_wheel = p.wheel_radius_m + t2
    r_idler = math.sqrt((p.idler_radius_m + t2) ** 2 + h2)
    circ = [(p.sprocket_x_m, z0 + p.sprocket_z_m, p.sprocket_pitch_radius_m)]
    for i in range(5, -1, -1):
        circ.append((p.wheel_x_m[i], z0 + p.wheel_centre_z_m + q0, r_wheel))
    circ.append((p.idler_x_m - idler_disp, z0 + p.idler_z_m, r_idler))
    return circ


def closed_hinges(p: ChassisParameters, z0: float, q0: float) -> tuple[list[tuple[float, float]], float]:
    """Hinge points of a closed chain and the idler displacement (m, compression positive) that closes it."""
    pitch = p.sprocket_pitch_m
    n = int(round(LoopPath(_circles(p, z0, q0, 0.0)).length / pitch))

    def gap(d: float) -> float:
        path = LoopPath(_circles(p, z0, q0, d))
        pts, s_last = _walk(path, pitch, n)
        chord = math.hypot(pts[-1][0] - pts[0][0], pts[-1][1] - pts[0][1])
        return (chord if s_last < path.length else -chord) - pitch

    lo, hi = -IDLER_TRAVEL_M * 0.9, IDLER_TRAVEL_M * 0.9
    glo, ghi = gap(lo), gap(hi)
    if glo * ghi > 0:
        raise ValueError("chain cannot be closed within the idler travel: change idler_x_m or sprocket_pitch_m")
    # regula falsi (Illinois): the gap is smooth and monotonic in the idler position
    d = lo
    side = 0
    for _ in range(60):
        d = (lo * ghi - hi * glo) / (ghi - glo)
        gd = gap(d)
        if abs(gd) < 1e-10:
            break
        if (gd > 0) == (glo > 0):
            lo, glo = d, gd
            if side == -1:
                ghi *= 0.5
            side = -1
        else:
            hi, ghi = d, gd
            if side == 1:
                glo *= 0.5
            side = 1
    return hinge_points(LoopPath(_circles(p, z0, q0, d)), pitch, n), d


class ChainStart(NamedTuple):
    """Where the chain starts: hull z (m, centre of mass at rest on flat road, wheels at
    static_compression_m, the lower run's shoes on the road), the hinge points (x, z) in chain
    order (m), the idler position that closes the chain (m, compression positive), and the
    sprocket's joint angle (rad, a tooth on a hinge of its arc) and rate (rad/s, turning with
    the chain at the forward speed)."""

    z0: float
    hinges: list[tuple[float, float]]
    idler: float
    sprocket_angle: float
    sprocket_rate: float


def chain_start(p: ChassisParameters) -> ChainStart:
    """The chain's start geometry (both integrators start from it)."""
    q0 = p.static_compression_m
    t = p.shoe_thickness_m
    # hull placed so the lower run's shoes rest on the road at z = 0 (and on the wheels)
    z0 = p.wheel_radius_m + t - p.wheel_centre_z_m - q0 + 1e-4
    hinges, d_idler = closed_hinges(p, z0, q0)
    # sprocket angle: a tooth on a hinge that lies on the sprocket arc
    sx, sz = p.sprocket_x_m, z0 + p.sprocket_z_m
    hb = min(hinges, key=lambda h: abs(math.hypot(h[0] - sx, h[1] - sz) - p.sprocket_pitch_radius_m)
             + (0.0 if h[0] < sx else 1.0))
    beta = math.atan2(hb[1] - sz, hb[0] - sx)
    phi = (-beta) % (2 * math.pi / p.sprocket_teeth)
    return ChainStart(z0, hinges, d_idler, phi, p.speed_m_per_s / p.sprocket_pitch_radius_m)


def _segment_urdf(p: ChassisParameters, m: int) -> str:
    pitch = p.sprocket_pitch_m
    lx = pitch - _TOOTH_GAP_M
    w = p.track_width_m
    t = p.shoe_thickness_m
    ms = p.shoe_mass_kg
    ixx = ms * (w * w + t * t) / 12
    iyy = ms * (lx * lx + t * t) / 12
    izz = ms * (lx * lx + w * w) / 12

    if p.chain_shoe_shape == "box":
        def geom(off: float) -> str:
            return (f'<collision><origin xyz="{off:.9g} 0 0"/><geometry><box size="{lx:.9g} {w:.9g} {t:.9g}"/>'
                    f'</geometry></collision>')
    else:
        def geom(off: float) -> str:
            return (f'<collision><origin xyz="{off:.9g} 0 0" rpy="1.5707963267948966 0 0"/><geometry>'
                    f'<capsule radius="{0.5 * t:.9g}" length="{w - t:.9g}"/></geometry></collision>')

    def link(name: str, off: float) -> str:
        return (f'<link name="{name}"><inertial><origin xyz="{off:.9g} 0 0"/><mass value="{ms}"/>'
                f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>'
                f'{geom(off)}</link>')

    parts = ['<?xml version="1.0"?><robot name="shoes">', link("s0", 0.0)]
    for k in range(1, m):
        off = 0.5 * pitch if k == 1 else pitch
        parts.append(link(f"s{k}", 0.5 * pitch))
        parts.append(f'<joint name="h{k}" type="continuous"><parent link="s{k - 1}"/><child link="s{k}"/>'
                     f'<origin xyz="{off:.9g} 0 0"/><axis xyz="0 -1 0"/><dynamics damping="0" friction="0"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


class ChainImpl:
    """Per-step work of the chain track: shoes, road, constraints; suspension and tension forces."""

    def __init__(self, ch) -> None:
        """Build shoes, road and constraints into the chassis' PyBullet world.

        ch: the chassis.model.TrackedChassis being built (its hull is already loaded).
        """
        p = ch.params
        self.ch = ch
        cid = ch._cid
        self.cid = cid
        body = ch._body
        q0 = p.static_compression_m
        t = p.shoe_thickness_m
        start = chain_start(p)
        z0, hinges, d_idler = start.z0, start.hinges, start.idler
        self.n_shoes = len(hinges)
        ch._reset_hull(z0=z0, q0=q0, vx=p.speed_m_per_s)
        pb.resetJointState(body, JOINT_IDLER, d_idler, 0.0, physicsClientId=cid)
        self.idler0 = d_idler
        pb.resetJointState(body, JOINT_SPROCKET, start.sprocket_angle, start.sprocket_rate, physicsClientId=cid)
        # drive: the hull's x joint holds the speed (as for the band); the sprocket turns freely
        # with the chain, its teeth keep it meshed; traction is moved to the track's ground side
        pb.setJointMotorControl2(body, JOINT_X, pb.VELOCITY_CONTROL, targetVelocity=p.speed_m_per_s,
                                 force=p.drive_force_max_n, physicsClientId=cid)
        self.lever_z = p.wheel_centre_z_m + q0 - (p.wheel_radius_m + t)
        # collision groups and friction on the chassis' turning parts
        for j in list(range(JOINT_WHEEL0, JOINT_WHEEL0 + 6)) + [JOINT_IDLER, JOINT_SPROCKET]:
            pb.setCollisionFilterGroupMask(body, j, _WHEEL, _SHOE, physicsClientId=cid)
            pb.changeDynamics(body, j, lateralFriction=0.0, restitution=0.0, physicsClientId=cid)
        for j in (-1, 0, 1, 2):
            pb.setCollisionFilterGroupMask(body, j, 0, 0, physicsClientId=cid)
        self._build_road()
        # shoe segments
        n = self.n_shoes
        maximal = p.chain_maximal_coordinates
        nseg = n if maximal else min(p.chain_segments, n)
        bounds = [round(k * n / nseg) for k in range(nseg + 1)]
        self.segments: list[tuple[int, int]] = []  # (body id, number of shoes)
        pitch = p.sprocket_pitch_m
        vel, omg = chain_velocities(hinges, p.speed_m_per_s)
        for k in range(nseg):
            a, b = bounds[k], bounds[k + 1]
            m = b - a
            fd, path = tempfile.mkstemp(suffix=".urdf", prefix="shoes_")
            with os.fdopen(fd, "w") as f:
                f.write(_segment_urdf(p, m))
            h0, h1 = hinges[a], hinges[(a + 1) % n]
            ang0 = math.atan2(h1[1] - h0[1], h1[0] - h0[0])
            centre = (0.5 * (h0[0] + h1[0]), 0.0, 0.5 * (h0[1] + h1[1]))
            orn = pb.getQuaternionFromEuler([0.0, -ang0, 0.0])
            sb = pb.loadURDF(path, basePosition=centre, baseOrientation=orn, flags=pb.URDF_USE_INERTIA_FROM_FILE,
                             useMaximalCoordinates=maximal, physicsClientId=cid)
            os.unlink(path)
            pb.resetBaseVelocity(sb, [vel[a][0], 0.0, vel[a][1]], [0.0, -omg[a], 0.0], physicsClientId=cid)
            prev = ang0
            for j in range(1, m):
                g0, g1 = hinges[(a + j) % n], hinges[(a + j + 1) % n]
                ang = math.atan2(g1[1] - g0[1], g1[0] - g0[0])
                dang = (ang - prev + math.pi) % (2 * math.pi) - math.pi
                pb.resetJointState(sb, j - 1, dang, omg[(a + j) % n] - omg[(a + j - 1) % n], physicsClientId=cid)
                pb.setJointMotorControl2(sb, j - 1, pb.VELOCITY_CONTROL, force=0.0, physicsClientId=cid)
                prev = ang
            for j in range(-1, m - 1):
                pb.setCollisionFilterGroupMask(sb, j, _SHOE, _GROUND | _WHEEL, physicsClientId=cid)
                pb.changeDynamics(sb, j, lateralFriction=p.track_friction, restitution=0.0, linearDamping=0.0,
                                  angularDamping=0.0, activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
                                  physicsClientId=cid)
            self.segments.append((sb, m))
        self._make_links()
        ch._read_joints = list(range(JOINT_SPROCKET + 1))
        self._ctrl = [JOINT_PITCH] + list(range(JOINT_WHEEL0, JOINT_IDLER + 1))
        self._torque = pb.TORQUE_CONTROL
        self._js: tuple = ()
        self.generation = 0
        self._flush_contacts()  # fixes the colliders' order once (see _flush_contacts)
        self._read_all()

    def started(self) -> None:
        """Called once the chassis has set its start inputs (nothing to do for the chain)."""

    def _build_road(self) -> None:
        ch = self.ch
        cid = self.cid
        px, pz = ch.road.profile()
        if np.any(pz < -1e-12):
            raise ValueError("chain track: road heights below 0 are not supported (the road rests on z = 0)")
        shapes = [pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)]
        # convex runs of the part above z = 0, each a prism down to z = -0.05
        k = 0
        npts = len(px)
        w = 2.0 * ch.params.track_width_m
        while k < npts - 1:
            if pz[k] <= 0 and pz[k + 1] <= 0:
                k += 1
                continue
            run = [k]
            j = k + 1
            while j < npts - 1 and not (pz[j] <= 0):
                d1 = (px[j] - px[j - 1], pz[j] - pz[j - 1])
                d2 = (px[j + 1] - px[j], pz[j + 1] - pz[j])
                if d1[0] * d2[1] - d1[1] * d2[0] > 1e-12:
                    break  # concave corner: start a new convex piece
                j += 1
            run.append(j)
            xs = [px[i] for i in range(run[0], run[1] + 1)]
            zs = [pz[i] for i in range(run[0], run[1] + 1)]
            x_hi = min(xs[-1], xs[0] + 60.0)
            verts = []
            for x, z in zip(xs, zs):
                if x > x_hi:
                    z = float(np.interp(x_hi, px, pz))
                    x = x_hi
                for y in (-w, w):
                    verts += [(x, y, z), (x, y, -0.05)]
                if x >= x_hi:
                    break
            shapes.append(pb.createCollisionShape(pb.GEOM_MESH, vertices=verts, physicsClientId=cid))
            k = j
        # a static multibody: as a static rigid body (maximal coordinates) the step was ~10 %
        # cheaper but shoes sank 6 mm into the road and the replay error grew 20x
        self.ground = pb.createMultiBody(0, shapes[0], -1, [0, 0, 0], physicsClientId=cid)
        self.ground_parts = [self.ground]
        for s in shapes[1:]:
            self.ground_parts.append(pb.createMultiBody(0, s, -1, [0, 0, 0], physicsClientId=cid))
        for g in self.ground_parts:
            pb.setCollisionFilterGroupMask(g, -1, _GROUND, _SHOE, physicsClientId=cid)
            pb.changeDynamics(g, -1, lateralFriction=1.0, restitution=0.0, physicsClientId=cid)

    def _make_links(self) -> None:
        """Close the chain between segments: two point-to-point constraints = a hinge about y."""
        cid = self.cid
        p = self.ch.params
        half = 0.5 * p.sprocket_pitch_m
        nseg = len(self.segments)
        self.links: list[int] = []
        for k in range(nseg):
            sa, ma = self.segments[k]
            sb, _ = self.segments[(k + 1) % nseg]
            for y in (-0.1, 0.1):
                c = pb.createConstraint(sa, ma - 2 if ma >= 2 else -1, sb, -1, pb.JOINT_POINT2POINT, [0, 0, 0],
                                        [half, y, 0.0], [-half, y, 0.0], physicsClientId=cid)
                pb.changeConstraint(c, maxForce=p.chain_link_max_force_n, physicsClientId=cid)
                self.links.append(c)

    def _read_all(self) -> None:
        js = pb.getJointStates(self.ch._body, self.ch._read_joints, physicsClientId=self.cid)
        self._js = js
        self._contact_sums = None  # the contact outputs of this state, read on demand
        self.ch._st[_ST_INDEX] = [j[0] for j in js[:9]] + [j[1] for j in js[:9]]

    def step(self, f, f_tension: float) -> None:
        ch = self.ch
        # traction (the x motor's force in the last step) acts at the track's ground side:
        # its moment about the centre of mass, nose-up positive
        drive = self._js[JOINT_X][3]
        m_drive = -self.lever_z * math.cos(ch._st[2]) * drive
        forces = [m_drive, -f[0], -f[1], -f[2], -f[3], -f[4], -f[5], -f_tension]
        pb.setJointMotorControlArray(ch._body, self._ctrl, self._torque, forces=forces, physicsClientId=self.cid)
        pb.stepSimulation(physicsClientId=self.cid)
        self._read_all()

    # --- outputs --------------------------------------------------------------------
    def _contacts(self) -> tuple[list[float], float]:
        """(normal force sum per wheel, track tension) from one getContactPoints call for the
        whole hull body (one call per wheel and one for the idler cost twice as much)."""
        if self._contact_sums is None:
            wheel = [0.0] * 6
            fx = fz = 0.0
            for c in pb.getContactPoints(bodyA=self.ch._body, physicsClientId=self.cid):
                link = c[3]
                if JOINT_WHEEL0 <= link < JOINT_WHEEL0 + 6:
                    wheel[link - JOINT_WHEEL0] += c[9]
                elif link == JOINT_IDLER:
                    n = c[7]
                    fx += c[9] * n[0]
                    fz += c[9] * n[2]
            # the idler: both runs leave it (wrapped by ~180 deg), so the resultant of the
            # shoes' contact forces on it is twice the track tension
            self._contact_sums = (wheel, 0.5 * math.hypot(fx, fz))
        return self._contact_sums

    def wheel_contact_force(self, i: int) -> float:
        return self._contacts()[0][i]

    def tension_displacement(self) -> float:
        return self._js[JOINT_IDLER][0] - self.idler0

    def tension_velocity(self) -> float:
        return self._js[JOINT_IDLER][1]

    def track_tension(self) -> float:
        """Track tension (N) measured at the idler: the resultant of the shoes' contact forces on
        it over 2 (both runs leave the idler, wrapped by ~180 deg)."""
        return self._contacts()[1]

    def hinge_gaps(self) -> np.ndarray:
        """Gap (m) at each inter-segment hinge: distance between the two constraint pivots."""
        gaps = []
        half = 0.5 * self.ch.params.sprocket_pitch_m
        for k in range(len(self.segments)):
            sa, ma = self.segments[k]
            sb, _ = self.segments[(k + 1) % len(self.segments)]
            pa = _link_point(sa, ma - 2 if ma >= 2 else -1, (half, 0.0, 0.0), self.cid)
            pbb = _link_point(sb, -1, (-half, 0.0, 0.0), self.cid)
            gaps.append(math.dist(pa, pbb))
        return np.array(gaps)

    def shoe_positions(self) -> np.ndarray:
        """World (x, z) of every shoe centre (m), in chain order."""
        out = []
        for sb, m in self.segments:
            out.append(pb.getBasePositionAndOrientation(sb, physicsClientId=self.cid)[0])
            if m > 1:
                for ls in pb.getLinkStates(sb, list(range(m - 1)), physicsClientId=self.cid):
                    out.append(ls[0])
        a = np.array(out)
        return a[:, [0, 2]]

    def forces(self) -> dict:
        """Forces of the last physics step (see TrackedChassis.chain_forces)."""
        cid = self.cid
        res = {"idler": [0.0, 0.0], "sprocket": [0.0, 0.0], "road": [0.0, 0.0]}
        for c in pb.getContactPoints(bodyA=self.ch._body, physicsClientId=cid):
            key = "idler" if c[3] == JOINT_IDLER else "sprocket" if c[3] == JOINT_SPROCKET else None
            if key is not None:  # normal on B (a shoe) pointing from B to A: the shoe pushes A along it
                res[key][0] += c[9] * c[7][0]
                res[key][1] += c[9] * c[7][2]
        for g in self.ground_parts:
            for c in pb.getContactPoints(bodyA=g, physicsClientId=cid):
                # the road's force on the shoe (B): normal force against the normal on B, friction
                for mag, d in ((c[9], c[7]), (c[10], c[11]), (c[12], c[13])):
                    res["road"][0] -= mag * d[0]
                    res["road"][1] -= mag * d[2]
        # PyBullet reports no forces of rigid-body (maximal coordinate) constraints
        return {"hinge_n": None, "sprocket_rate_rad_per_s": self._js[JOINT_SPROCKET][1],
                **{k: tuple(v) for k, v in res.items()}}

    def _flush_contacts(self) -> None:
        """Drop every cached contact (and its warm-start impulse) by re-registering the colliders.

        restoreState does not save contact manifolds, so a replay would start with the newer
        ones; doing this on both branches (before save, after restore) makes them equal. The
        colliders are re-added in one fixed order, which saveState/restoreState rely on.
        """
        self.generation += 1
        cid = self.cid
        body = self.ch._body
        for j in list(range(JOINT_WHEEL0, JOINT_WHEEL0 + 6)) + [JOINT_IDLER, JOINT_SPROCKET]:
            pb.setCollisionFilterGroupMask(body, j, _WHEEL, _SHOE, physicsClientId=cid)
        for sb, m in self.segments:
            for j in range(-1, m - 1):
                pb.setCollisionFilterGroupMask(sb, j, _SHOE, _GROUND | _WHEEL, physicsClientId=cid)
        for g in self.ground_parts:
            pb.setCollisionFilterGroupMask(g, -1, _GROUND, _SHOE, physicsClientId=cid)

    def save(self) -> tuple:
        self._flush_contacts()
        return (self._js,)

    def restore(self, s: tuple) -> bool:
        self._js = s[0]
        self._contact_sums = None
        self._flush_contacts()
        return True


def chain_velocities(hinges: list[tuple[float, float]], v: float) -> tuple[list[tuple[float, float]], list[float]]:
    """World centre velocity (m/s) and in-plane angular velocity (rad/s, counter-clockwise) of each
    shoe when the hull moves forward at v and the chain circulates at v relative to it (the
    lower run at rest on the road)."""
    n = len(hinges)
    u = []
    for k in range(n):
        a, b = hinges[(k - 1) % n], hinges[(k + 1) % n]
        dx, dz = b[0] - a[0], b[1] - a[1]
        ln = math.hypot(dx, dz)
        u.append((-v * dx / ln, -v * dz / ln))
    vel, omg = [], []
    for k in range(n):
        h0, h1 = hinges[k], hinges[(k + 1) % n]
        u0, u1 = u[k], u[(k + 1) % n]
        dx, dz = h1[0] - h0[0], h1[1] - h0[1]
        omg.append((dx * (u1[1] - u0[1]) - dz * (u1[0] - u0[0])) / (dx * dx + dz * dz))
        vel.append((v + 0.5 * (u0[0] + u1[0]), 0.5 * (u0[1] + u1[1])))
    return vel, omg


def _link_point(body: int, link: int, local: tuple[float, float, float], cid: int) -> tuple[float, float, float]:
    if link < 0:
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
    else:
        ls = pb.getLinkState(body, link, physicsClientId=cid)
        pos, orn = ls[0], ls[1]
    return pb.multiplyTransforms(pos, orn, local, [0, 0, 0, 1])[0]


class ChainNumba:
    """The chain track on chassis.chain_dynamics (numba): shoes, hinges, contacts and the hull
    multibody in one work vector, a do_step one compiled call; started as ChainImpl starts."""

    generation = 0

    def __init__(self, ch) -> None:
        """Build the packed arrays for chassis ch (a chassis.model.TrackedChassis being built)."""
        p = ch.params
        start = chain_start(p)
        hinges = start.hinges
        n = len(hinges)
        px, pz = ch.road.profile()
        dyn = ChainDynamics(p, px, pz, convex_vertices(px, pz), n)
        ch._dyn = dyn
        ch._st, ch._u, ch._applied = dyn.st, dyn.u, dyn.applied
        dyn.st[:6] = (0.0, start.z0, 0.0, p.speed_m_per_s, 0.0, 0.0)
        dyn.st[6:12] = p.static_compression_m
        dyn.g[:] = (start.idler, start.sprocket_angle, 0.0, start.sprocket_rate)
        vel, omg = chain_velocities(hinges, p.speed_m_per_s)
        h = np.array(hinges)
        h1 = np.roll(h, -1, axis=0)
        sh = dyn.shoes
        sh[:, 0:2] = 0.5 * (h + h1)
        sh[:, 2] = np.arctan2(h1[:, 1] - h[:, 1], h1[:, 0] - h[:, 0])
        sh[:, 3:5] = vel
        sh[:, 5] = omg
        dyn.u[:] = [p.hull_mass_kg * p.gravity_m_per_s2 / 6.0] * 6 + [p.default_tension_force_n]
        dyn.set_references(start.z0, start.idler)
        self.dyn = dyn
        self.n_shoes = n

    def started(self) -> None:
        """The outputs before the first step (accelerations and contact forces zero)."""
        self.dyn.fill_outputs()

    def shoe_positions(self) -> np.ndarray:
        """World (x, z) of every shoe centre (m), in chain order."""
        return self.dyn.shoes[:, :2].copy()

    def hinge_gaps(self) -> np.ndarray:
        """Gap (m) at every hinge: distance between the two shoe ends meeting there."""
        return self.dyn.hinge_gaps()

    def forces(self) -> dict:
        """Forces of the last sub-step (see TrackedChassis.chain_forces)."""
        return {"hinge_n": self.dyn.hinge_forces.copy(), "sprocket_rate_rad_per_s": float(self.dyn.g[3]),
                **resultants(self.dyn.work)}
