"""Generated URDF of the planar hull with its suspension joints (and, for the chain, idler and sprocket).

Frames: world x forward, z up. A world-fixed base carries prismatic-x -> prismatic-z ->
revolute-pitch joints, so the hull moves in its plane only; the hull link's origin is its
centre of mass, so joint `slider_z` is the hull's world z and joint `pitch` its pitch
(axis -y: nose up positive). Each wheel hangs on a prismatic joint along the hull's z
axis, position = compression (m, positive up into the hull), zero at the gas pre-charge
volume; its URDF limit is the hard travel limit. The idler (chain) slides on a prismatic
joint along hull -x (compression positive = pushed in); the sprocket turns about +y
(positive = drives the vehicle forward).
Joint indices: 0 x, 1 z, 2 pitch, 3..8 wheels 1..6, 9 idler, 10 sprocket (chain only).
"""
from __future__ import annotations

import math

from chassis.params import ChassisParameters

__all__ = ["JOINT_X", "JOINT_Z", "JOINT_PITCH", "JOINT_WHEEL0", "JOINT_IDLER", "JOINT_SPROCKET", "IDLER_TRAVEL_M",
           "SPHERE_OFFSET_Y_M", "hull_urdf", "sprocket_tooth_radius"]

JOINT_X = 0
JOINT_Z = 1
JOINT_PITCH = 2
JOINT_WHEEL0 = 3
JOINT_IDLER = 9
JOINT_SPROCKET = 10

_TINY_MASS_KG = 1e-3
_TINY_INERTIA = 1e-6
_BIG = 1e9
#: half distance between the twin contact spheres of a turning wheel (a single sphere on
#: the track's centre line lets a shoe segment roll about x)
SPHERE_OFFSET_Y_M = 0.14
IDLER_TRAVEL_M = 0.15


def _inertial(mass: float, ixx: float, iyy: float, izz: float) -> str:
    return (f'<inertial><origin xyz="0 0 0"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>')


def _sphere(x: float, y: float, z: float, r: float) -> str:
    return (f'<collision><origin xyz="{x:.9g} {y:.9g} {z:.9g}"/>'
            f'<geometry><sphere radius="{r:.9g}"/></geometry></collision>')


def _twin(r: float, x: float = 0.0, z: float = 0.0) -> str:
    return _sphere(x, SPHERE_OFFSET_Y_M, z, r) + _sphere(x, -SPHERE_OFFSET_Y_M, z, r)


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: tuple[float, float, float], limits: tuple[float, float] | None) -> str:
    lim = ""
    if kind == "prismatic":
        lo, hi = limits if limits is not None else (1.0, -1.0)  # lower > upper: no limit
        lim = f'<limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{_BIG}" velocity="{_BIG}"/>'
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz[0]:.9g} {xyz[1]:.9g} {xyz[2]:.9g}"/><axis xyz="{axis[0]} {axis[1]} {axis[2]}"/>'
            f'{lim}<dynamics damping="0" friction="0"/></joint>')


def hull_urdf(params: ChassisParameters, *, chain: bool) -> str:
    """URDF text of the planar hull, its six wheels and (chain=True) idler and sprocket.

    params: the chassis parameters; chain: add collision spheres on wheels, the idler on its
    prismatic joint and the toothed sprocket (the band model has no PyBullet collisions).
    """
    p = params
    tiny = _inertial(_TINY_MASS_KG, _TINY_INERTIA, _TINY_INERTIA, _TINY_INERTIA)
    ip = p.pitch_inertia_kgm2
    parts = ['<?xml version="1.0"?><robot name="tracked_chassis">',
             '<link name="world"/>',
             f'<link name="slider_x">{tiny}</link>',
             f'<link name="slider_z">{tiny}</link>',
             f'<link name="hull">{_inertial(p.hull_mass_kg, ip, ip, ip)}</link>',
             _joint("x", "prismatic", "world", "slider_x", (0, 0, 0), (1, 0, 0), None),
             _joint("z", "prismatic", "slider_x", "slider_z", (0, 0, 0), (0, 0, 1), None),
             _joint("pitch", "continuous", "slider_z", "hull", (0, 0, 0), (0, -1, 0), None)]
    mw = p.wheel_assembly_mass_kg
    iw = 0.5 * mw * p.wheel_radius_m**2
    for i, xw in enumerate(p.wheel_x_m):
        coll = _twin(p.wheel_radius_m) if chain else ""
        parts.append(f'<link name="wheel{i + 1}">{_inertial(mw, iw, iw, iw)}{coll}</link>')
        parts.append(_joint(f"suspension{i + 1}", "prismatic", "hull", f"wheel{i + 1}",
                            (xw, 0.0, p.wheel_centre_z_m), (0, 0, 1),
                            (p.wheel_travel_min_m, p.wheel_travel_max_m)))
    if chain:
        mi = p.idler_mass_kg
        ii = 0.5 * mi * p.idler_radius_m**2
        parts.append(f'<link name="idler">{_inertial(mi, ii, ii, ii)}{_twin(p.idler_radius_m)}</link>')
        parts.append(_joint("tension", "prismatic", "hull", "idler", (p.idler_x_m, 0.0, p.idler_z_m),
                            (-1, 0, 0), (-IDLER_TRAVEL_M, IDLER_TRAVEL_M)))
        ms = p.sprocket_mass_kg
        rp = p.sprocket_pitch_radius_m
        is_ = 0.5 * ms * rp**2
        # the shoes' middles (chords between hinges on the pitch circle) rest on the core
        core = rp * math.cos(math.pi / p.sprocket_teeth) - 0.5 * p.shoe_thickness_m
        shapes = [_twin(core)]
        r_tooth = sprocket_tooth_radius(p)
        for k in range(p.sprocket_teeth):
            a = 2.0 * math.pi * k / p.sprocket_teeth
            shapes.append(_sphere(rp * math.cos(a), 0.0, rp * math.sin(a), r_tooth))
        body = "\n".join(shapes)
        parts.append(f'<link name="sprocket">{_inertial(ms, is_, is_, is_)}{body}</link>')
        parts.append(_joint("sprocket", "continuous", "hull", "sprocket", (p.sprocket_x_m, 0.0, p.sprocket_z_m),
                            (0, 1, 0), None))
    parts.append("</robot>")
    return "\n".join(parts)


def sprocket_tooth_radius(params: ChassisParameters) -> float:
    """Radius (m) of the sphere that stands for one tooth, sitting between two shoes at the pitch circle."""
    return 0.25 * params.sprocket_pitch_m * 0.5
