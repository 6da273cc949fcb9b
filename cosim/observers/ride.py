"""The paper's ride metric (Qin et al. 2021, section 5.1): EF and its four crest factors.

CF(s) = max|s| / rms(s) over the window; EF = CF(BA)^2 + CF(BD)^2 + CF(AA)^2 + CF(PA)^2
with BA the hull's bounce (vertical) acceleration (m/s2), BD its bounce displacement (m),
AA its pitch angular acceleration (rad/s2), PA its pitch angle (rad). Displacements are
taken from the static equilibrium: BD = hull.z minus its value at the first sample of
the window and PA = hull.pitch minus its value there, unless the equilibrium values are
given (``bounce_reference_m`` / ``pitch_reference_rad``). The window is [t_start, t_end]
(s; default the whole run) and is reported with the result. Streaming: O(1) memory,
rows taken in blocks (one code path: ``observe`` hands its row on as a block of one).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from cosim.observers.base import Observer, column_index

__all__ = ["RideMetrics", "crest_factor"]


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

    def add(self, v) -> None:
        """Take the samples v (1-D float array): the peak skips NaN as ``a > peak`` does,
        the sum of squares runs in sample order (the bits of a running Python sum)."""
        a = np.abs(v)
        a = a[~np.isnan(a)]
        if len(a) and a.max() > self.peak:
            self.peak = float(a.max())
        self.sq = float(np.cumsum(np.concatenate(([self.sq], v * v)))[-1])
        self.n += len(v)

    def cf(self) -> float:
        if self.n == 0 or self.sq <= 0:
            return math.nan
        return self.peak / math.sqrt(self.sq / self.n)


class RideMetrics(Observer):
    """EF and the four crest factors of one unit's hull signals.

    unit: the chassis unit's name; bounce_acc / bounce_disp / pitch_acc / pitch: its
    output names; t_start_s / t_end_s: the window (s); bounce_reference_m /
    pitch_reference_rad: static equilibrium (None: first sample of the window).
    ``summary()`` gives EF, CF_BA, CF_BD, CF_AA, CF_PA, peak_bounce_acc (m/s2), the window.
    """

    def __init__(
        self,
        *,
        unit: str = "chassis",
        bounce_acc: str = "hull.az",
        bounce_disp: str = "hull.z",
        pitch_acc: str = "hull.pitch_acc",
        pitch: str = "hull.pitch",
        t_start_s: float | None = None,
        t_end_s: float | None = None,
        bounce_reference_m: float | None = None,
        pitch_reference_rad: float | None = None,
    ) -> None:
        self.names = [f"{unit}.{v}" for v in (bounce_acc, bounce_disp, pitch_acc, pitch)]
        self.t_start = t_start_s
        self.t_end = t_end_s
        self.ref_bd = bounce_reference_m
        self.ref_pa = pitch_reference_rad
        self._acc = [_Acc() for _ in range(4)]
        self._idx: list[int] = []
        self._first_t: float | None = None
        self._last_t: float | None = None

    def needs(self, available: list[str]) -> list[str] | None:
        return list(self.names)

    def start(self, info: Any) -> None:
        self._idx = [column_index(info.columns, c, "RideMetrics") for c in self.names]
        self._acc = [_Acc() for _ in range(4)]
        self._first_t = self._last_t = None

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        self.observe_block(np.asarray([row], dtype=np.float64))

    def observe_block(self, rows: Any) -> None:
        t = rows[:, 0]
        keep = np.ones(len(t), dtype=bool)
        if self.t_start is not None:
            keep &= ~(t < self.t_start - 1e-12)
        if self.t_end is not None:
            keep &= ~(t > self.t_end + 1e-12)
        if not keep.all():
            rows = rows[keep]
        if not len(rows):
            return
        i_ba, i_bd, i_aa, i_pa = self._idx
        if self._first_t is None:
            self._first_t = float(rows[0, 0])
            if self.ref_bd is None:
                self.ref_bd = float(rows[0, i_bd])
            if self.ref_pa is None:
                self.ref_pa = float(rows[0, i_pa])
        self._last_t = float(rows[-1, 0])
        a = self._acc
        a[0].add(rows[:, i_ba])
        a[1].add(rows[:, i_bd] - self.ref_bd)
        a[2].add(rows[:, i_aa])
        a[3].add(rows[:, i_pa] - self.ref_pa)

    def summary(self) -> dict[str, Any]:
        cfs = [a.cf() for a in self._acc]
        return {
            "EF": sum(c * c for c in cfs),
            "CF_BA": cfs[0],
            "CF_BD": cfs[1],
            "CF_AA": cfs[2],
            "CF_PA": cfs[3],
            "peak_bounce_acc": self._acc[0].peak,
            "window_s": [self._first_t, self._last_t],
            "bounce_reference_m": self.ref_bd,
            "pitch_reference_rad": self.ref_pa,
            "samples": self._acc[0].n,
        }
