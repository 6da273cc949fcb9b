"""The observer interface: read-only consumers of the master's rows.

``start(info)`` receives :class:`cosim.master.RunInfo` (the row's columns, the time grid);
``observe(n, t, row)`` is called at t0 (n = 0) and after every macro step with the row
at t_n (s); ``row`` is a new list per call, shared by all observers: read it, keep it if you
like, never change it;
``needs(available)`` (optional) names the columns it reads so the master can skip
the rest; ``finish(result)`` is called once, also after a failure or Ctrl-C, with the RunResult.

Blocks (optional, instead of ``observe``): an observer defining ``observe_block(rows)``
receives the rows in blocks: ``rows`` is a read-only 2-D float64 numpy array, one row
per communication point in time order (``rows[:, 0]`` the time in s, rows at irregular
times allowed), columns those of ``info.columns``; Integer and Boolean values come as
exact floats (cast them back, e.g. with :func:`typed_column`). The first block starts
with the row at t0; blocks follow each other without gaps; the master hands over the
rows captured before a failure or Ctrl-C too, before ``finish``. An observer that stops
the run raises :class:`cosim.errors.UnitError` with ``time`` = the offending row's time:
the run then ends at the row before it, and the observers after it in the list get the
rows before it (those before it in the list have seen the whole block). Blocks spare
the master a Python list and a call per observer per step: the built-in observers all
take them.
"""
from __future__ import annotations

from typing import Any

__all__ = ["Observer", "column_index", "typed_column"]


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


def typed_column(values: Any, var_type: str) -> list[Any]:
    """A block's column as Python values of the variable's type: ``Real`` floats,
    ``Integer`` ints, ``Boolean`` bools (values: a 1-D float array)."""
    import numpy as np

    if var_type == "Integer":
        return np.asarray(values).astype(np.int64).tolist()
    if var_type == "Boolean":
        return (np.asarray(values) != 0).tolist()
    return np.asarray(values, dtype=np.float64).tolist()
