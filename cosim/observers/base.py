"""The observer interface: read-only consumers of the master's rows.

``start(info)`` receives :class:`cosim.master.RunInfo` (the row's columns, the time grid);
``observe(n, t, row)`` is called at t0 (n = 0) and after every macro step with the row
at t_n (s); ``row`` is a new list per call, shared by all observers: read it, keep it if you
like, never change it;
``needs(available)`` (optional) names the columns it reads so the master can skip
the rest; ``finish(result)`` is called once, also after a failure or Ctrl-C, with the RunResult.
"""
from __future__ import annotations

from typing import Any

__all__ = ["Observer", "column_index"]


class Observer:
    """Base class with no-op hooks."""

    def needs(self, available: list[str]) -> list[str] | None:
        """The ``unit.variable`` columns this observer reads (None: all outputs).

        The master reads only the outputs that connections or observers need, so
        naming them saves FMU calls every step."""
        return None

    def start(self, info: Any) -> None:
        """Learn the columns (info.columns) before the first row."""

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        """One row at communication point n, time t (s)."""

    def finish(self, result: Any) -> None:
        """The run ended (any status)."""


def column_index(columns: list[str], name: str, who: str) -> int:
    """Index of ``name`` in ``columns``; BadInput with the closest names otherwise."""
    from cosim.connections import closest
    from cosim.errors import BadInput

    try:
        return columns.index(name)
    except ValueError:
        hint = closest(name, columns)
        raise BadInput(f"{who}: no column {name!r} in the run; closest: {', '.join(hint)}", field=who) from None
