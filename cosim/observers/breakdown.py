"""Suspension-breakdown events from the ``cylinder[i].end_stop`` outputs (one unit, or one per cylinder).

end_stop is +1 at the top stop (positive breakdown: the wheel has compressed the
cylinder fully), -1 at the bottom stop (negative breakdown: full extension), 0 free.
An event is one stay at a stop: which cylinder (1 = front), which stop, when it was
entered and left (s; ``end_s`` None if still there at the end), and its duration.

With ``sample_interval_s`` the flags are read on the output grid t0 + j * interval (the
ride metric's, cosim.observers.ride): a stay starts at the first grid point with the flag
set and ends at the first without it, so the events and the time at the stops do not
change definition with the communication step (a grid point between two rows takes the
flag of the row before it: the last value the unit reported). Without it, every row.
"""
from __future__ import annotations

from typing import Any

from cosim.observers.base import Observer, column_index

__all__ = ["Breakdowns"]


class Breakdowns(Observer):
    """Watches ``unit.cylinder[i].end_stop`` for i in ``cylinders``.

    unit: the hydraulic unit's name; cylinders: cylinder numbers; pattern: variable
    name with ``{i}``; columns: instead, cylinder number -> full column name (one unit
    per cylinder, e.g. {3: "strut3.cylinder[3].end_stop"}); sample_interval_s: read the
    flags on that grid (s; None: every row). ``events`` lists dicts:
    cylinder, stop ("top"/"bottom"), value (+1/-1), start_s, end_s, duration_s.
    """

    def __init__(self, *, unit: str = "hydraulics", cylinders=range(1, 7), pattern: str = "cylinder[{i}].end_stop",
                 columns: dict[int, str] | None = None, sample_interval_s: float | None = None) -> None:
        self.dt = sample_interval_s
        self._t0 = 0.0
        self._j = 0
        self._prev: tuple[float, list[Any]] | None = None
        if columns is not None:
            self.cylinders = list(columns)
            self._names = [columns[i] for i in self.cylinders]
        else:
            self.cylinders = list(cylinders)
            self._names = [f"{unit}.{pattern.format(i=i)}" for i in self.cylinders]
        self.events: list[dict[str, Any]] = []
        self._idx: list[int] = []
        self._state: list[int] = []
        self._open: list[dict | None] = []
        self._t = 0.0

    def needs(self, available: list[str]) -> list[str] | None:
        return list(self._names)

    def start(self, info: Any) -> None:
        self._idx = [column_index(info.columns, name, "Breakdowns") for name in self._names]
        self._state = [0] * len(self._idx)
        self._open = [None] * len(self._idx)
        self.events = []
        self._t0 = info.start_time_s
        self._j = 0
        self._prev = None

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        dt = self.dt
        if dt is None:
            self._sample(t, row)
            return
        tol = 1e-9 * dt
        while True:
            g = self._t0 + self._j * dt
            if g > t + tol:
                break
            if abs(g - t) <= tol:
                self._sample(g, row)
            elif self._prev is not None:
                self._sample(g, self._prev)
            self._j += 1
        self._prev = row

    def _sample(self, t: float, row: list[Any]) -> None:
        self._t = t
        for k, i in enumerate(self._idx):
            v = int(row[i])
            if v != self._state[k]:
                self._change(k, v, t)

    def observe_block(self, rows: Any) -> None:
        """The same per block: only the rows where a cylinder's end_stop changes are visited
        (on a sample grid, every row, as ``observe``)."""
        import numpy as np

        times = rows[:, 0]
        if self.dt is not None:
            # observe's grid sampling for the whole block: each grid point g up to the last row
            # (g <= t + tol) takes the first row reaching it if that row is at g, else the row
            # before it (the previous block's last one for the first; none before any row)
            dt = self.dt
            tol = 1e-9 * dt
            t_last = float(times[-1])
            j_end = self._j
            while self._t0 + j_end * dt <= t_last + tol:  # one pass per grid point of the block, no Python per row
                j_end += 1
            if j_end == self._j:
                self._prev = rows[-1]
                return
            g = self._t0 + np.arange(self._j, j_end) * dt
            at = np.searchsorted(times + tol, g, side="left")
            on = np.abs(g - times[at]) <= tol
            src = np.where(on, at, at - 1)
            keep = src >= 0
            if self._prev is None:
                g, src = g[keep], src[keep]
            block = rows if self._prev is None else np.vstack((rows, np.asarray(self._prev, dtype=float)[None, :]))
            src = np.where(src < 0, len(block) - 1, src)  # -1: the previous block's last row
            self._j = j_end
            self._prev = rows[-1]
            if len(g):
                self._changes(block[src], g)
            return
        self._changes(rows, times)

    def _changes(self, rows: Any, times: Any) -> None:
        """Apply the end_stop flags of rows (a 2-D array) read at times, in order."""
        import numpy as np

        self._t = float(times[-1])
        found = []
        for k, i in enumerate(self._idx):
            v = rows[:, i].astype(np.int64)  # int() of each value, as observe does
            prev = np.concatenate(([self._state[k]], v[:-1]))
            found += [(int(j), k, int(v[j])) for j in np.flatnonzero(v != prev)]
        for j, k, v in sorted(found):  # in time, then cylinder order: the events list as row by row
            self._change(k, v, float(times[j]))

    def _change(self, k: int, v: int, t: float) -> None:
        """Cylinder slot k's end_stop became v at time t: close its open event, open a new one."""
        ev = self._open[k]
        if ev is not None:
            ev["end_s"] = t
            ev["duration_s"] = t - ev["start_s"]
            self._open[k] = None
        if v != 0:
            ev = {
                "cylinder": self.cylinders[k],
                "stop": "top" if v > 0 else "bottom",
                "value": 1 if v > 0 else -1,
                "start_s": t,
                "end_s": None,
                "duration_s": None,
            }
            self.events.append(ev)
            self._open[k] = ev
        self._state[k] = v

    def finish(self, result: Any) -> None:
        for ev in self._open:
            if ev is not None:
                ev["duration_s"] = self._t - ev["start_s"]
