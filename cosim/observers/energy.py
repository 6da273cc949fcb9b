"""Energy residual at each force/velocity interface (read from the master's port columns).

The master computes, per power port, the energy the coupling created over each macro
step and its running total (J; see cosim.algorithms.correction for the definition and
the sign); this observer keeps the per-port peak |step residual|, the final total and
the peak |total|. Ports exist when the Master has ``correction=...`` or
``measure_energy=True``.
"""
from __future__ import annotations

from typing import Any

from cosim.observers.base import Observer

__all__ = ["InterfaceEnergy"]


class InterfaceEnergy(Observer):
    """Per-port summary of the interface energy residual; ``summary()`` -> dict by port."""

    def __init__(self) -> None:
        self.ports: list[str] = []
        self._idx: list[tuple[int, int]] = []
        self._peak_step: list[float] = []
        self._peak_total: list[float] = []
        self._total: list[float] = []

    def needs(self, available: list[str]) -> list[str] | None:
        return []  # the port columns are always in the row

    def start(self, info: Any) -> None:
        self.ports = list(info.ports)
        cols = info.columns
        self._idx = [(cols.index(f"energy[{p}].step_J"), cols.index(f"energy[{p}].total_J")) for p in self.ports]
        n = len(self.ports)
        self._peak_step, self._peak_total, self._total = [0.0] * n, [0.0] * n, [0.0] * n

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        for k, (i, j) in enumerate(self._idx):
            s, tot = abs(row[i]), row[j]
            if s > self._peak_step[k]:
                self._peak_step[k] = s
            if abs(tot) > self._peak_total[k]:
                self._peak_total[k] = abs(tot)
            self._total[k] = tot

    def observe_block(self, rows: Any) -> None:
        """The same per block (a NaN residual is skipped by the peaks, as in observe)."""
        import numpy as np

        for k, (i, j) in enumerate(self._idx):
            for col, peaks in ((rows[:, i], self._peak_step), (rows[:, j], self._peak_total)):
                a = np.abs(col)
                a = a[~np.isnan(a)]
                if len(a) and a.max() > peaks[k]:
                    peaks[k] = float(a.max())
            self._total[k] = float(rows[-1, j])

    def summary(self) -> dict[str, dict[str, float]]:
        return {
            p: {"total_J": self._total[k], "peak_abs_total_J": self._peak_total[k], "peak_abs_step_J": self._peak_step[k]}
            for k, p in enumerate(self.ports)
        }
