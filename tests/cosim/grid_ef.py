"""The ride metric written again for the tests, in numpy from the recorded series (not
cosim.observers.ride): the grid t0 + j dt inside the window, the series linearly
interpolated onto it (a run whose rows include the grid points gives their values),
BA and AA the bounce velocity and pitch rate changes over each interval / dt, BD and PA
the displacements at the interval ends from their values at the window's first grid
point; CF = max|s| / rms(s), EF = sum of the four CF^2 (paper section 5.1)."""
from __future__ import annotations

import math

import numpy as np


def grid_crest_factors(df, window_s, dt: float = 5e-3, t0: float | None = None) -> dict[str, float]:
    """CF_BA, CF_BD, CF_AA, CF_PA and EF of a run's series (a DataFrame with time,
    chassis.hull.vz / z / pitch_rate / pitch) over window_s = (start, end or None)."""
    t = df["time"].to_numpy(dtype=float)
    t0 = float(t[0]) if t0 is None else t0
    start = t0 if window_s[0] is None else window_s[0]
    end = t[-1] if window_s[1] is None else window_s[1]
    j0 = math.ceil((start - t0) / dt - 1e-9)
    j1 = math.floor((min(end, t[-1]) - t0) / dt + 1e-9)
    g = t0 + dt * np.arange(j0, j1 + 1)
    vz, z, w, p = (np.interp(g, t, df[f"chassis.hull.{c}"].to_numpy(dtype=float))
                   for c in ("vz", "z", "pitch_rate", "pitch"))
    sig = {"CF_BA": np.diff(vz) / dt, "CF_BD": (z - z[0])[1:], "CF_AA": np.diff(w) / dt, "CF_PA": (p - p[0])[1:]}
    out = {k: float(np.abs(s).max() / np.sqrt(np.mean(s * s))) for k, s in sig.items()}
    out["EF"] = sum(c * c for c in out.values())
    return out
