"""Chassis parameters: the one place for every value of the in-plane tracked chassis.

Source: Qin et al. 2021, Table 3 (wheel, piston) and Table 4 (hull mass, chassis length and
height, sprocket, idler, load wheels, track width). Everything Table 4 does not give (wheel
spacing, hull pitch inertia, sprocket/idler positions, shoe mass, pretension, contact and
solver settings) is a stated choice below, each with its reason.

Frames: the hull frame has its origin at the hull centre of mass, x forward (direction of
travel), z up, pitch nose-up positive. Positions "in the hull frame" are relative to the
centre of mass at zero pitch. SI units everywhere (m, kg, N, s, rad).
Signs: suspension joint position is the cylinder's relative displacement, compression
positive (wheel moves up into the hull), zero at the gas pre-charge volume.
"""
from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from paramcheck import CheckedParameters

__all__ = ["ChassisParameters", "UNSTATED_RANGES"]


class ChassisParameters(CheckedParameters):
    """All parameters of the tracked chassis (frozen; NaN, inf or a value outside a field's
    bounds is refused naming the field and its range). Defaults are the project's reading."""

    # --- hull (Table 4) -------------------------------------------------------------
    hull_mass_kg: float = Field(1250.0, gt=0, description="sprung half-vehicle mass (Table 4); the 6 x 20 kg wheel assemblies come on top")
    hull_length_m: float = Field(3.771, gt=0, description="chassis length (Table 4), used for the pitch inertia")
    hull_height_m: float = Field(0.633, gt=0, description="chassis height (Table 4), used for the pitch inertia")
    hull_pitch_inertia_kgm2: float | None = Field(
        None, gt=0,
        description="pitch inertia about the centre of mass; None = uniform box of hull_length x hull_height: "
        "m (L^2 + H^2) / 12 = 1523 kg m2 for the defaults (choice: the paper gives none)")

    # --- load wheels and suspension (Table 3, Table 4) ------------------------------------
    wheel_x_m: tuple[float, float, float, float, float, float] = Field(
        (1.40, 0.84, 0.28, -0.28, -0.84, -1.40),
        description="wheel centre x in the hull frame, front (cylinder 1) first; choice: 0.56 m spacing, "
        "symmetric about the centre of mass, leaves 0.14 m between 0.42 m wheels, spans 2.8 m of the 3.771 m chassis")
    wheel_radius_m: float = Field(0.21, gt=0, description="load wheel radius (Table 4: 420 mm diameter)")
    wheel_mass_kg: float = Field(16.0, gt=0, description="load wheel mass (Table 3)")
    piston_mass_kg: float = Field(4.0, ge=0, description="piston mass (Table 3), moves with the wheel")
    wheel_centre_z_m: float = Field(
        -0.40, lt=0,
        description="wheel centre z in the hull frame at zero cylinder displacement (gas pre-charge volume); choice")
    wheel_travel_min_m: float = Field(
        -0.16, description="hard extension limit of the suspension joint (compression positive); beyond the "
        "FMU's end stops (155 mm stroke split into L and 155 mm - L), only a safety limit")
    wheel_travel_max_m: float = Field(
        0.16, description="hard compression limit (joint limit); the hull frame is hull_frame_clearance_m beyond")
    hull_frame_clearance_m: float = Field(
        0.01, gt=0, description="gap between the wheel top at the hard compression limit and the hull frame: "
        "PyBullet's limit constraint lets a wheel hitting it at ~2 m/s overshoot by ~4 mm, so the wheel still "
        "never reaches the hull")
    static_compression_m: float = Field(
        0.0022,
        description="cylinder compression at the initial static equilibrium; the hull is placed so every wheel "
        "sits at this compression on flat ground. Default: Table 1 gas spring (7e5 Pa gauge, V0 2.64e-4 m3, "
        "n 1.3) carrying 1250 kg / 6; set it to the FMU's static x for a quiet start")

    # --- idler on the tension cylinder (Table 4) -----------------------------------------
    idler_radius_m: float = Field(0.15, gt=0, description="idler (tension wheel) radius (Table 4: 300 mm)")
    idler_x_m: float = Field(1.72, description="idler centre x in the hull frame (front); choice")
    idler_z_m: float = Field(-0.20, description="idler centre z in the hull frame; choice: its bottom clears the "
                             "ground by ~0.29 m so the front run meets the 200 mm step")
    idler_mass_kg: float = Field(15.0, gt=0, description="idler mass (chain model); choice")

    # --- sprocket (Table 4) --------------------------------------------------------------
    sprocket_teeth: int = Field(12, ge=6, description="number of sprocket teeth (Table 4)")
    sprocket_pitch_m: float = Field(0.09, gt=0, description="sprocket (and track) pitch (Table 4)")
    sprocket_tooth_height_m: float = Field(0.028, gt=0, description="sprocket tooth height (Table 4)")
    sprocket_x_m: float = Field(-1.70, description="sprocket centre x in the hull frame (rear, driving); choice")
    sprocket_z_m: float = Field(-0.18, description="sprocket centre z in the hull frame; choice")
    sprocket_mass_kg: float = Field(25.0, gt=0, description="sprocket mass (chain model); choice")

    # --- track ---------------------------------------------------------------------------
    track_width_m: float = Field(0.35, gt=0, description="track width (Table 4)")
    shoe_thickness_m: float = Field(0.03, gt=0, description="track (shoe / band) thickness; choice")
    shoe_mass_kg: float = Field(2.0, gt=0, description="mass of one 90 mm shoe (~22 kg/m of track); choice")
    track_pretension_n: float = Field(
        3000.0, gt=0,
        description="static track tension (about a quarter of the half-vehicle weight); choice: the tension "
        "pulls the end wheels up by ~0.7 T each, so 3 kN loads them with ~4.2 kN against 2.2 kN for the inner "
        "ones (6 kN made it 6.2 kN); the band still climbs the 200 mm step at 2 kN. Sets the default "
        "tension.force input: tension_force = 2 x pretension (idler wrapped by ~180 deg)")
    track_friction: float = Field(0.8, gt=0, description="shoe-ground friction coefficient (chain); rubber on concrete")

    # --- band track (fast fidelity) ------------------------------------------------------
    band_contact_stiffness_n_per_m: float = Field(
        2.0e6, gt=0, description="penalty stiffness of a wheel/band contact with the road (rubber track on "
        "concrete); static sag ~1.1 mm; wheel-hop frequency 50 Hz, resolved at 1 ms")
    band_contact_damping_ns_per_m: float = Field(
        6000.0, ge=0, description="penalty damping of the band contact (~0.5 of critical for a 20 kg wheel)")
    band_span_damping_ns_per_m: float = Field(
        3000.0, ge=0, description="damping of a band span deflected by a road corner (kills span chatter)")
    band_integrator: Literal["numba", "pybullet"] = Field(
        "numba", description="what integrates the band chassis' multibody (hull x/z/pitch, six wheels): "
        "'numba' (chassis.band_dynamics: the same semi-implicit Euler, speed motor and travel limits as "
        "PyBullet's Featherstone solver, a whole do_step in one compiled call, ~20x faster; agrees with "
        "PyBullet to ~1e-9 m over a 20 s traverse) or 'pybullet' (the reference). The chain is always PyBullet")
    band_tension_per_tension_force: float = Field(
        0.5, gt=0, description="band tension per newton of tension cylinder force: the idler is wrapped by "
        "~180 deg so both runs pull it, T = F / 2")

    # --- drive -----------------------------------------------------------------------------
    speed_m_per_s: float = Field(1.0 / 3.6, description="constant forward speed (paper: 1 km/h)")
    drive_force_max_n: float = Field(
        5.0e4, gt=0, description="force limit of the speed control (band: hull x velocity motor); "
        "far above what the obstacles need so the speed is held")

    # --- simulation ------------------------------------------------------------------------
    gravity_m_per_s2: float = Field(9.81, gt=0)
    physics_step_s: float = Field(0.001, gt=0, description="PyBullet fixed time step (1 ms: chain contacts "
                                  "hold together at 1 ms, not at 2 ms without substeps)")
    solver_iterations: int = Field(10, ge=1, description="constraint solver iterations (chain: 10 is the fastest "
                                   "setting that holds the chain; band has no PyBullet contacts)")
    contact_breaking_threshold_m: float = Field(
        0.005, gt=0, description="distance beyond which PyBullet drops a cached contact point (default 0.02); "
        "5 mm keeps fewer idle contacts around the chain (~10 % faster, smaller hinge gaps)")
    constraint_erp: float = Field(0.8, gt=0, le=1, description="error reduction of joint constraints (chain "
                                  "hinges, joint limits) per step; PyBullet's default 0.2 lets the chain stretch "
                                  "~2 mm per hinge under tension (idler out by 9 cm), 0.8 keeps it to ~0.2 mm")
    chain_link_max_force_n: float = Field(
        1.0e6, gt=0, description="max force of the constraints closing the chain between segments "
        "(PyBullet's default 500 N tears the track open)")
    chain_shoe_shape: Literal["box", "capsule"] = Field(
        "capsule", description="collision shape of a shoe: a rod across the track (capsule: 2 road contact "
        "points, ~2.5x faster) or a plate (box: 4 points)")
    chain_maximal_coordinates: bool = Field(
        True, description="each shoe a separate rigid body (maximal coordinates) joined by hinge constraints "
        "(~2x faster than multibody segments: contacts on rigid bodies are cheaper)")
    chain_segments: int = Field(12, ge=1, description="number of multibody segments the chain is cut into "
                                "(joined by point-to-point constraints; faster than one long chain)")

    @model_validator(mode="after")
    def _check(self) -> "ChassisParameters":
        if not self.wheel_travel_min_m < self.static_compression_m < self.wheel_travel_max_m:
            raise ValueError(
                f"static_compression_m={self.static_compression_m} must lie inside the travel limits "
                f"({self.wheel_travel_min_m}, {self.wheel_travel_max_m})")
        xs = self.wheel_x_m
        if any(xs[i] <= xs[i + 1] for i in range(5)):
            raise ValueError(f"wheel_x_m={xs} must be strictly decreasing (cylinder 1 is the front)")
        if min(xs[i] - xs[i + 1] for i in range(5)) <= 2 * self.wheel_radius_m:
            raise ValueError("wheel_x_m spacing must exceed the wheel diameter (wheels would overlap)")
        return self

    # --- derived values ----------------------------------------------------------------------
    @property
    def pitch_inertia_kgm2(self) -> float:
        """Hull pitch inertia (kg m2): the given value or the uniform-box value."""
        if self.hull_pitch_inertia_kgm2 is not None:
            return self.hull_pitch_inertia_kgm2
        return self.hull_mass_kg * (self.hull_length_m**2 + self.hull_height_m**2) / 12.0

    @property
    def wheel_assembly_mass_kg(self) -> float:
        """Mass moving with one suspension joint: wheel + piston (kg)."""
        return self.wheel_mass_kg + self.piston_mass_kg

    @property
    def sprocket_pitch_radius_m(self) -> float:
        """Pitch radius of the sprocket: p / (2 sin(pi / z)) (m)."""
        return self.sprocket_pitch_m / (2.0 * math.sin(math.pi / self.sprocket_teeth))

    @property
    def default_tension_force_n(self) -> float:
        """Tension cylinder force that gives track_pretension_n (N)."""
        return self.track_pretension_n / self.band_tension_per_tension_force


# Ranges of the choices the paper leaves open (Table 4 does not give them; issue 13), for
# the sensitivity study and the paper-configuration fit (scenarios/sensitivity/unstated.yaml,
# docs/sensitivity.md). name -> (low, high, why); the defaults above stay the nominal.
# A name that is not a field says which fields it sets.
UNSTATED_RANGES: dict[str, tuple[float, float, str]] = {
    "track_pretension_n": (2000.0, 6000.0, "N; reasoned: 2 kN is the lowest at which the band still climbs the 200 mm step (as measured for this field); 6 kN (half the half-vehicle weight) loads the end wheels ~3x the inner ones"),
    "wheel_spacing_m": (0.50, 0.60, "m, sets wheel_x_m = spacing x (2.5, 1.5, .. -2.5); reasoned: >= 80 mm between the 420 mm wheels; <= 0.60 keeps the end wheels (x +-1.5 m) inside the idler and sprocket centres"),
    "idler_x_m": (1.62, 1.78, "m; reasoned: the track's front end (idler + shoe) within -5 %..+1 % of Table 4's 3.771 m chassis length"),
    "idler_z_m": (-0.26, -0.14, "m; reasoned: the idler's bottom 0.21-0.33 m above the road, above the 200 mm step so the front run meets its edge"),
    "sprocket_x_m": (-1.76, -1.62, "m; reasoned: the track's rear end (sprocket tips + shoe) within -5 %..+1 % of the 3.771 m chassis length"),
    "sprocket_z_m": (-0.24, -0.12, "m; reasoned: the sprocket's bottom 0.20-0.32 m above the road, as the idler"),
    "hull_pitch_inertia_kgm2": (1000.0, 2100.0, "kg m2; reasoned: radius of gyration 0.24-0.35 of the 3.771 m length (uniform box, the default: 0.29); mass at mid-length lowers it, at the ends raises it"),
    "shoe_mass_kg": (1.0, 3.5, "kg per 90 mm shoe = 11-39 kg/m; reasoned: 350 mm rubber tracks with steel cores ~10-20 kg/m, steel shoes of this pitch up to ~40 kg/m"),
    "band_contact_stiffness_n_per_m": (5.0e5, 8.0e6, "N/m; reasoned: static sag 4.4-0.3 mm under the 2.2 kN inner-wheel load, the span of rubber track pads on concrete"),
    "band_contact_damping_ns_per_m": (2000.0, 12000.0, "N s/m; reasoned: 0.15-1.0 of critical for a 20 kg wheel on the default 2e6 N/m (2 sqrt(k m) = 12.6 kN s/m)"),
}
