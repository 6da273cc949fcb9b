"""Ctrl-C and SIGTERM as one clean interrupt: the run stops between two macro steps.

Python's own SIGINT handler raises KeyboardInterrupt wherever the interpreter is; inside
a pythonfmu FMU's Python code (called through the FMU's C wrapper) the wrapper turns it
into fmi2Fatal, so a Ctrl-C was reported as a failed FMU about one time in three, and
SIGTERM (what `timeout` and batch schedulers send) killed the process with no summary.
Here both signals set a pending interrupt while a run's master loop is going (a
:class:`StepBoundary` observer is started) and the observer raises KeyboardInterrupt at
the next communication point, outside every unit (in the master's compiled loop: after
the block of steps it is in, a few ms); the master then ends the run as
``interrupted`` and the caller saves what was computed. Outside a master loop the
interrupt is raised at once. Later signals are ignored until the command returns, so
they cannot cut the saving of partial results short (SIGKILL still ends everything).
"""
from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from typing import Any

from cosim.observers.base import Observer

__all__ = ["handle_interrupts", "StepBoundary"]

SIGNALS = (signal.SIGINT, signal.SIGTERM)
# pending: the signal's name waiting for a step boundary; delivered: the interrupt was raised;
# loops: master loops running with a StepBoundary observer
_state: dict[str, Any] = {"pending": None, "delivered": False, "loops": 0}


def _deliver(name: str) -> None:
    _state["delivered"] = True
    _state["pending"] = None
    raise KeyboardInterrupt(name)


def _handler(signum: int, frame: object) -> None:
    name = signal.Signals(signum).name
    if _state["delivered"] or _state["pending"]:
        return  # one interrupt per command: the results are being saved
    if _state["loops"]:
        _state["pending"] = name  # raised by StepBoundary between two steps
        return
    _deliver(name)


@contextlib.contextmanager
def handle_interrupts() -> Iterator[None]:
    """SIGINT and SIGTERM handled as described in the module docstring while the block
    runs (main thread only; elsewhere signals cannot be handled and nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _state.update(pending=None, delivered=False, loops=0)
    before = {s: signal.signal(s, _handler) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in before.items():
            signal.signal(s, h)


class StepBoundary(Observer):
    """Raises a pending interrupt (Ctrl-C, SIGTERM) after a macro step, outside every unit."""

    # reads no row: the compiled loop may call it once per block (cosim.master)
    between_steps = True

    def needs(self, available: list[str]) -> list[str] | None:
        return []

    def start(self, info: Any) -> None:
        _state["loops"] += 1

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        if _state["pending"]:
            _deliver(_state["pending"])


    def finish(self, result: Any) -> None:
        # a signal on the last step stays pending: the run is complete and is saved as such;
        # a later run of the same command is interrupted at its first step
        _state["loops"] = max(0, _state["loops"] - 1)
