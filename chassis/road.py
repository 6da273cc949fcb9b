"""Road profiles: flat run-in, then an obstacle, as a piecewise-linear height z(x).

Frame: world x forward (direction of travel), z up, the flat road at z = 0. The vehicle's
hull centre of mass starts at x = 0, so `obstacle_start_m` is the run-in length measured
from there (the track's front end is ~1.9 m ahead of the centre of mass).
Units: m, rad. Vertical faces are tilted by `face_tilt_rad` (the paper tilts them slightly
to help the solver): a face of height h then runs over h * tan(face_tilt_rad).

Kinds (paper Fig. 11):
- ``flat``: no obstacle.
- ``trapezoid``: barrier of `height_m` (176 mm, rail height), base `length_m`, top
  `top_length_m`.
- ``step``: step up by `height_m` (200 mm, rail board); with `length_m` set, a plateau of
  that length and a step down, otherwise it stays up.
- ``crts``: a simplified CRTS crossing: two rails (trapezoids of `height_m`, foot
  `rail_foot_m`, head `rail_head_m`) at `rail_gauge_m` between heads' centres.
- ``points``: your own list of (x, z) points, x strictly increasing, relative to
  `obstacle_start_m`; flat z = 0 is added before and after.
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["Road"]

_FAR_BEHIND_M = -50.0
_FAR_AHEAD_M = 500.0


class Road(BaseModel):
    """A road profile (frozen): flat run-in, then the obstacle; all dimensions in m."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["flat", "trapezoid", "step", "crts", "points"] = "trapezoid"
    obstacle_start_m: float = Field(2.5, description="x where the obstacle's foot starts (run-in length from the hull centre of mass)")
    height_m: float | None = Field(None, gt=0, description="obstacle height; default 0.176 (trapezoid, crts) or 0.200 (step)")
    length_m: float | None = Field(None, gt=0, description="trapezoid base length (default 0.6); step plateau length (default: stays up)")
    top_length_m: float = Field(0.2, gt=0, description="trapezoid top length")
    face_tilt_rad: float = Field(0.05, ge=0, lt=0.5, description="tilt of vertical faces from the vertical")
    rail_gauge_m: float = Field(1.435, gt=0, description="crts: distance between the rails")
    rail_foot_m: float = Field(0.150, gt=0, description="crts: rail foot width")
    rail_head_m: float = Field(0.073, gt=0, description="crts: rail head width")
    points: tuple[tuple[float, float], ...] | None = Field(None, description="points: (x, z) list, x relative to obstacle_start_m")

    @model_validator(mode="after")
    def _check(self) -> "Road":
        if self.kind == "points":
            if not self.points or len(self.points) < 2:
                raise ValueError("road kind 'points' needs `points`: a list of at least two (x, z) pairs")
            xs = [p[0] for p in self.points]
            if any(b <= a for a, b in zip(xs, xs[1:])):
                raise ValueError(f"road points: x must be strictly increasing, got {xs}")
        elif self.points is not None:
            raise ValueError(f"road `points` is only valid with kind 'points' (kind is {self.kind!r})")
        if self.kind == "trapezoid":
            base = self.length_m if self.length_m is not None else 0.6
            if base <= self.top_length_m:
                raise ValueError(f"trapezoid length_m={base} must exceed top_length_m={self.top_length_m}")
        return self

    def _height(self) -> float:
        if self.height_m is not None:
            return self.height_m
        return 0.200 if self.kind == "step" else 0.176

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        """Polyline of the road (x, z) in m, x strictly increasing, flat far before and after."""
        x0 = self.obstacle_start_m
        h = self._height()
        dx_face = h * math.tan(self.face_tilt_rad)
        pts: list[tuple[float, float]]
        if self.kind == "flat":
            pts = []
        elif self.kind == "trapezoid":
            base = self.length_m if self.length_m is not None else 0.6
            run = 0.5 * (base - self.top_length_m)
            pts = [(x0, 0.0), (x0 + run, h), (x0 + run + self.top_length_m, h), (x0 + base, 0.0)]
        elif self.kind == "step":
            pts = [(x0, 0.0), (x0 + dx_face, h)]
            if self.length_m is not None:
                x1 = x0 + dx_face + self.length_m
                pts += [(x1, h), (x1 + dx_face, 0.0)]
            else:
                pts += [(_FAR_AHEAD_M, h)]
        elif self.kind == "crts":
            pts = []
            inset = 0.5 * (self.rail_foot_m - self.rail_head_m)
            for xc in (x0 + 0.5 * self.rail_foot_m, x0 + 0.5 * self.rail_foot_m + self.rail_gauge_m):
                a = xc - 0.5 * self.rail_foot_m
                pts += [(a, 0.0), (a + inset, h), (a + inset + self.rail_head_m, h), (a + self.rail_foot_m, 0.0)]
        else:
            pts = [(x0 + px, pz) for px, pz in self.points or ()]
        if not pts or pts[0][0] > _FAR_BEHIND_M:
            pts = [(_FAR_BEHIND_M, 0.0)] + pts
        if pts[-1][0] < _FAR_AHEAD_M:
            pts = pts + [(_FAR_AHEAD_M, pts[-1][1])]
        x = np.array([p[0] for p in pts], dtype=float)
        z = np.array([p[1] for p in pts], dtype=float)
        keep = np.concatenate(([True], np.diff(x) > 1e-12))
        return x[keep], z[keep]

    def height_at(self, x: float | np.ndarray) -> float | np.ndarray:
        """Road height z (m) at world x (m)."""
        px, pz = self.profile()
        return np.interp(x, px, pz)
