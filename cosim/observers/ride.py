"""The paper's ride metric (Qin et al. 2021, section 5.1): EF and its four crest factors.

CF(s) = max|s| / rms(s) over the window; EF = CF(BA)^2 + CF(BD)^2 + CF(AA)^2 + CF(PA)^2
with BA the hull's bounce (vertical) acceleration (m/s2), BD its bounce displacement (m),
AA its pitch angular acceleration (rad/s2), PA its pitch angle (rad).

Sampling, fixed and independent of the coupling step: the signals are taken on the
output grid g_j = t0 + j * sample_interval_s (t0 the run's start). Each sample j covers
the interval [g_(j-1), g_j]:

    BA_j = (vz(g_j) - vz(g_(j-1))) / dt,   AA_j = (pitch_rate(g_j) - pitch_rate(g_(j-1))) / dt,
    BD_j = z(g_j) - z(g_ref),              PA_j = pitch(g_j) - pitch(g_ref),

the accelerations as the exact means over the interval of what the integrator applied
(the velocity change; a semi-implicit integrator's velocity is continuous across steps),
the displacements at the interval's end, from their values at the first grid point of
the window (the static equilibrium, unless ``bounce_reference_m`` / ``pitch_reference_rad``
are given). The window [t_start, t_end] (s; default the whole run) holds the grid points
from its start to its end. A run whose communication points include the grid points (a
variable-step master stops on them; a fixed step dividing the interval lands on them)
gives the values there; otherwise they are interpolated linearly between the
neighbouring rows (``interpolated_points`` counts them).

Why a fixed interval: the chassis' ``hull.az`` is the mean acceleration over the last
communication step, so sampling it makes the crest factor's peak a mean over one macro
step: at an end-stop impact (a 2e7 N/m stop on a 20 kg wheel, ~3 ms) it grows as the
step shrinks, and EF with it, without converging (bench/bench_settings.py: the step
barrier's EF 298 at 0.5 ms and 200 at 0.25 ms on per-step samples, 121.0 and 121.9 on
5 ms intervals). Default 5 ms: the paper states neither its output rate nor a filter;
a 5 ms mean passes the band ISO 2631-1 weights for whole-body vertical vibration (to
80 Hz: a boxcar of length T is down 3 dB at 0.443 / T = 89 Hz), and at it the shipped
scenarios' EF converges with the coupling step (README, "Converged physics").
Streaming: O(1) per row; rows singly (``observe``) or in blocks (``observe_block``).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from cosim.errors import BadInput
from cosim.observers.base import Observer, column_index

__all__ = ["RideMetrics", "crest_factor", "ride_metrics_of_series", "DEFAULT_SAMPLE_INTERVAL_S"]

DEFAULT_SAMPLE_INTERVAL_S = 5e-3


def crest_factor(values) -> float:
    """max|s| / rms(s) of a sequence; NaN when rms is 0 or the sequence is empty."""
    vals = list(values)
    if not vals:
        return math.nan
    rms = math.sqrt(sum(v * v for v in vals) / len(vals))
    return max(abs(v) for v in vals) / rms if rms > 0 else math.nan


class _Acc:
    __slots__ = ("peak", "sq", "n")

    def __init__(self) -> None:
        self.peak = 0.0
        self.sq = 0.0
        self.n = 0

    def add(self, v: float) -> None:
        a = abs(v)
        if a > self.peak:
            self.peak = a
        self.sq += v * v
        self.n += 1

    def cf(self) -> float:
        if self.n == 0 or self.sq <= 0:
            return math.nan
        return self.peak / math.sqrt(self.sq / self.n)


class RideMetrics(Observer):
    """EF and the four crest factors of one unit's hull signals on a fixed grid (module docstring).

    unit: the chassis unit's name; bounce_velocity / bounce_disp / pitch_rate / pitch: its
    output names (m/s, m, rad/s, rad); sample_interval_s: the grid's interval (s, > 0);
    t_start_s / t_end_s: the window (s); bounce_reference_m / pitch_reference_rad: static
    equilibrium (None: the first grid point of the window).
    ``summary()`` gives EF, CF_BA, CF_BD, CF_AA, CF_PA, peak_bounce_acc (m/s2), the window,
    the references, samples, sample_interval_s and interpolated_points.
    """

    def __init__(
        self,
        *,
        unit: str = "chassis",
        bounce_velocity: str = "hull.vz",
        bounce_disp: str = "hull.z",
        pitch_rate: str = "hull.pitch_rate",
        pitch: str = "hull.pitch",
        sample_interval_s: float = DEFAULT_SAMPLE_INTERVAL_S,
        t_start_s: float | None = None,
        t_end_s: float | None = None,
        bounce_reference_m: float | None = None,
        pitch_reference_rad: float | None = None,
    ) -> None:
        if not (isinstance(sample_interval_s, (int, float)) and math.isfinite(sample_interval_s)
                and sample_interval_s > 0):
            raise BadInput(f"ride metric: sample_interval_s {sample_interval_s!r} must be a positive number of seconds",
                           field="outputs.ride_sample_s")
        self.names = [f"{unit}.{v}" for v in (bounce_velocity, bounce_disp, pitch_rate, pitch)]
        self.dt = float(sample_interval_s)
        self.t_start = t_start_s
        self.t_end = t_end_s
        self._given_refs = (bounce_reference_m, pitch_reference_rad)
        self._idx: list[int] = []
        self.reset(0.0)

    def reset(self, t0: float) -> None:
        """Start a new series on the grid t0 + j * sample_interval_s."""
        self.t0 = t0
        self.ref_bd, self.ref_pa = self._given_refs
        self._acc = [_Acc() for _ in range(4)]
        self._first_t: float | None = None
        self._last_t: float | None = None
        self._prev: tuple[float, ...] | None = None  # the last row: (t, vz, w, z, pitch)
        self._last_grid: tuple[float, float] | None = None  # (vz, w) at the last grid point taken
        w0 = self.t_start if self.t_start is not None else t0
        self._j = max(0, math.ceil((w0 - t0) / self.dt - 1e-9))  # the next grid point to take
        self._j_end = math.inf if self.t_end is None else math.floor((self.t_end - t0) / self.dt + 1e-9)
        self.interpolated = 0

    def needs(self, available: list[str]) -> list[str] | None:
        return list(self.names)

    def start(self, info: Any) -> None:
        self._idx = [column_index(info.columns, c, "RideMetrics") for c in self.names]
        self.reset(info.start_time_s)

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        i_v, i_z, i_w, i_p = self._idx
        self.add(t, row[i_v], row[i_w], row[i_z], row[i_p])

    def observe_block(self, rows: Any) -> None:
        """Rows in time order (a float64 array, the run's columns)."""
        import numpy as np

        i_v, i_z, i_w, i_p = self._idx
        if len(rows) == 0:
            return
        times = rows[:, 0]
        series = rows[:, [i_v, i_w, i_z, i_p]]
        # add()'s grid walk for the whole block: the grid points it would take while these rows
        # come, each at its row or interpolated from the row before (same arithmetic), then
        # taken in order in Python (the sums stay sequential: the same bits as row by row)
        dt = self.dt
        tol = 1e-9 * dt
        t_last = float(times[-1])
        j1 = self._j
        while j1 <= self._j_end and self.t0 + j1 * dt <= t_last + tol:
            j1 += 1
        if j1 > self._j:
            g = self.t0 + np.arange(self._j, j1) * dt
            at = np.searchsorted(times + tol, g, side="left")
            on = np.abs(g - times[at]) <= tol
            prev_t = np.where(at > 0, times[np.maximum(at - 1, 0)], np.nan)
            prev_v = series[np.maximum(at - 1, 0)]
            if self._prev is not None:
                first = at == 0
                prev_t[first] = self._prev[0]
                prev_v = prev_v.copy()
                prev_v[first] = self._prev[1:]
            usable = on | (at > 0) | (self._prev is not None)
            t_at = times[at]
            with np.errstate(all="ignore"):
                f = (g - prev_t) / (t_at - prev_t)
                interp = prev_v + f[:, None] * (series[at] - prev_v)
            vals = np.where(on[:, None], series[at], interp)
            for k in np.flatnonzero(usable):
                if not on[k]:
                    self.interpolated += 1
                self._take(float(g[k]), *vals[k].tolist())
            self._j = j1
        self._prev = (t_last, *series[-1].tolist())

    def add(self, t: float, vz: float, w: float, z: float, pitch: float) -> None:
        """One point of the series at time t (s): velocities (m/s, rad/s), displacements (m, rad)."""
        dt = self.dt
        tol = 1e-9 * dt
        while self._j <= self._j_end:
            g = self.t0 + self._j * dt
            if g > t + tol:
                break
            if abs(g - t) <= tol:
                vals = (vz, w, z, pitch)
            elif self._prev is None:  # the series starts after this grid point
                self._j += 1
                continue
            else:
                tp = self._prev[0]
                f = (g - tp) / (t - tp)
                vals = tuple(a + f * (b - a) for a, b in zip(self._prev[1:], (vz, w, z, pitch)))
                self.interpolated += 1
            self._take(g, *vals)
            self._j += 1
        self._prev = (t, vz, w, z, pitch)

    def _take(self, g: float, vz: float, w: float, z: float, pitch: float) -> None:
        if self._last_grid is None:
            self._first_t = g
            if self.ref_bd is None:
                self.ref_bd = z
            if self.ref_pa is None:
                self.ref_pa = pitch
        else:
            vz0, w0 = self._last_grid
            a = self._acc
            a[0].add((vz - vz0) / self.dt)
            a[1].add(z - self.ref_bd)
            a[2].add((w - w0) / self.dt)
            a[3].add(pitch - self.ref_pa)
        self._last_grid = (vz, w)
        self._last_t = g

    def summary(self) -> dict[str, Any]:
        cfs = [a.cf() for a in self._acc]
        return {
            "EF": sum(c * c for c in cfs),
            "CF_BA": cfs[0],
            "CF_BD": cfs[1],
            "CF_AA": cfs[2],
            "CF_PA": cfs[3],
            "peak_bounce_acc": self._acc[0].peak if self._acc[0].n else math.nan,
            "window_s": [self._first_t, self._last_t],
            "bounce_reference_m": self.ref_bd,
            "pitch_reference_rad": self.ref_pa,
            "samples": self._acc[0].n,
            "sample_interval_s": self.dt,
            "interpolated_points": self.interpolated,
        }


def ride_metrics_of_series(time: Sequence[float], bounce_velocity: Sequence[float], pitch_rate: Sequence[float],
                           bounce_disp: Sequence[float], pitch: Sequence[float], *,
                           sample_interval_s: float = DEFAULT_SAMPLE_INTERVAL_S,
                           window_s: tuple[float | None, float | None] = (None, None),
                           start_time_s: float | None = None) -> dict[str, Any]:
    """The same metric (module docstring) of a recorded series (a run's hull.vz, pitch_rate,
    z, pitch against time, s); start_time_s: the grid's origin (default the first time)."""
    ride = RideMetrics(sample_interval_s=sample_interval_s, t_start_s=window_s[0], t_end_s=window_s[1])
    t = [float(x) for x in time]
    if not t:
        return ride.summary()
    ride.reset(t[0] if start_time_s is None else float(start_time_s))
    for row in zip(t, bounce_velocity, pitch_rate, bounce_disp, pitch):
        ride.add(*(float(x) for x in row))
    return ride.summary()
