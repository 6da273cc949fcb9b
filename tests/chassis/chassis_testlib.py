"""Helpers for the chassis tests: a linear spring-damper suspension in the loop."""
from __future__ import annotations

import numpy as np
from chassis import TrackedChassis

__all__ = ["G", "road_penetration", "spring_loop", "traverse"]

G = 9.81


def spring_loop(ch: TrackedChassis, *, k: float, c: float, x_free: float, t_end: float,
                extra=None, record=(), every: int = 1) -> dict[str, np.ndarray]:
    """Step `ch` with cylinder forces F_i = k (x_i - x_free) + c v_i (+ extra(step, i) N).

    k: N/m, c: N s/m, x_free: spring's unloaded compression (m), t_end: s. Records the
    named outputs every `every` physics steps; returns name -> array.
    """
    h = ch.params.physics_step_s
    n = int(round(t_end / h))
    rec: dict[str, list[float]] = {name: [] for name in record}
    names_x = [f"cylinder[{i}].displacement" for i in range(1, 7)]
    names_v = [f"cylinder[{i}].velocity" for i in range(1, 7)]
    names_f = [f"cylinder[{i}].force" for i in range(1, 7)]
    for s in range(n):
        for i in range(6):
            f = k * (ch.get_value(names_x[i]) - x_free) + c * ch.get_value(names_v[i])
            if extra is not None:
                f += extra(s, i)
            ch.set_value(names_f[i], f)
        ch.do_step(s * h, h)
        if s % every == 0:
            for name in record:
                rec[name].append(ch.get_value(name))
    return {name: np.array(v) for name, v in rec.items()}




def road_penetration(road, centres: np.ndarray, radius: float) -> np.ndarray:
    """Depth (m, > 0 = into the road) of circles of `radius` at world centres (..., 2) in the
    road polyline, from plain point-segment distances (independent of the chassis code)."""
    px, pz = road.profile()
    a = np.stack([px[:-1], pz[:-1]], axis=1)
    d = np.stack([np.diff(px), np.diff(pz)], axis=1)
    pts = centres.reshape(-1, 2)
    rel = pts[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nkj,kj->nk", rel, d) / np.einsum("kj,kj->k", d, d), 0.0, 1.0)
    close = a[None, :, :] + t[..., None] * d[None, :, :]
    dist = np.linalg.norm(pts[:, None, :] - close, axis=2).min(axis=1)
    below = pts[:, 1] < np.interp(pts[:, 0], px, pz)
    dist = np.where(below, -dist, dist)
    return (radius - dist).reshape(centres.shape[:-1])


def traverse(ch: TrackedChassis, *, t_end: float, k: float = 60e3, c: float = 4e3, every: int = 10,
             shoes: bool = False) -> dict[str, np.ndarray]:
    """Run with F_i = F_static_i + k (x_i - x_static) + c v_i; collect geometry and extremes."""
    p = ch.params
    f0 = ch.static_cylinder_forces()
    x0 = p.static_compression_m
    h = p.physics_step_s
    n = int(round(t_end / h))
    wc, sc, vx, gaps = [], [], [], []
    x_min, x_max, z_max = np.inf, -np.inf, -np.inf
    for s in range(n):
        for i in range(6):
            x = ch.get_value(f"cylinder[{i + 1}].displacement")
            v = ch.get_value(f"cylinder[{i + 1}].velocity")
            x_min = min(x_min, x)
            x_max = max(x_max, x)
            ch.set_value(f"cylinder[{i + 1}].force", f0[i] + k * (x - x0) + c * v)
        ch.do_step(s * h, h)
        vx.append(ch.get_value("hull.vx"))
        z_max = max(z_max, ch.get_value("hull.z"))
        if s % every == 0:
            wc.append(ch.wheel_centres_m())
            if shoes:
                sc.append(ch.shoe_centres_m())
                gaps.append(ch.hinge_gaps_m().max())
    out = {"wheel_centres": np.array(wc), "vx": np.array(vx), "x_min": x_min, "x_max": x_max,
           "z_max": z_max, "hull_x_end": ch.get_value("hull.x")}
    if shoes:
        out["shoe_centres"] = np.array(sc)
        out["gap_max"] = float(np.max(gaps))
    return out
