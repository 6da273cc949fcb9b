"""The unit interface: what the master needs from anything it co-simulates.

A unit is one simulator (an FMU, the PyBullet chassis, a scripted test model) seen
through named variables. Times are in seconds; variable values are SI (the unit string
in :class:`VariableInfo` says which). Signs are the unit's own; connections carry
gain/offset where two units disagree.

The master calls, in order: ``variables()``, ``setup(t0)``, ``set()`` of start values,
``initialize()``, then per macro step ``set()`` / ``step(t, h)`` / ``get()``, and finally
``terminate()``. For speed it asks each unit once for a compiled getter/setter
(:meth:`UnitBase.make_getter` / :meth:`UnitBase.make_setter`) and calls those every step;
the defaults fall back on ``get``/``set`` so a unit only has to implement the protocol.

Optional capability (``accepts_input_law``): over the coming steps some inputs follow a
linear law of time and of the unit's own outputs, evaluated at the unit's internal
steps (:class:`InputLaw`); the linear-implicit coupling uses it to hand a unit a local
linear model of the unit that drives those inputs (cosim.algorithms.linear_implicit).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, runtime_checkable

__all__ = [
    "Causality",
    "InputLaw",
    "Value",
    "VarType",
    "VariableInfo",
    "Unit",
    "UnitBase",
    "UnitKernel",
]

Causality = Literal["input", "output", "parameter", "local", "independent", "calculatedParameter", "structuralParameter"]
VarType = Literal["Real", "Integer", "Boolean"]
Value = float | int | bool


@dataclass(frozen=True)
class VariableInfo:
    """One variable of a unit.

    name: the unit's own name for it (FMI structured names allowed, e.g. ``cylinder[1].force``);
    causality: ``input`` / ``output`` / ``parameter`` / ...; type: ``Real`` / ``Integer`` /
    ``Boolean``; unit: SI unit string (``N``, ``m/s``; ``None`` when not declared);
    start: start value if declared.
    """

    name: str
    causality: str
    type: str = "Real"
    unit: str | None = None
    description: str = ""
    start: Value | None = None


@dataclass(frozen=True)
class InputLaw:
    """Inputs as a linear law over the coming steps.

    u_i(t) = u_i + rate_i (t - t_start_s) + sum over terms of g (y_k(t) - y_ref), where u_i
    is the value last set. terms: (input name, output name, g, y_ref), g in the input's
    unit per the output's unit, y_ref in the output's unit; rates: (input name, du/dt in
    the input's unit per s); t_start_s: the time the rates count from (s).
    """

    terms: tuple[tuple[str, str, float, float], ...]
    rates: tuple[tuple[str, float], ...] = ()
    t_start_s: float = 0.0


@runtime_checkable
class Unit(Protocol):
    """What the master requires of a unit (see docs/architecture.md, "Unit interface")."""

    name: str
    can_rollback: bool

    def variables(self) -> dict[str, VariableInfo]: ...

    def setup(self, start_time: float) -> None: ...

    def initialize(self) -> None: ...

    def set(self, values: dict[str, Value]) -> None: ...

    def get(self, names: list[str]) -> list[Value]: ...

    def step(self, t: float, h: float) -> None: ...

    def save_state(self) -> object: ...

    def restore_state(self, s: object) -> None: ...

    def terminate(self) -> None: ...


@dataclass
class UnitKernel:
    """A unit's model as compiled functions on flat arrays, for the master's compiled loop.

    module: an importable module defining numba functions ``kstep(st, fp, ip, u, h, t) -> int``
    (advance ``st`` from t over h (s) on the inputs ``u``; 0 ok, else the step failed) and
    ``kout(st, fp, ip, u, y)`` (outputs into ``y``); state: float64, everything a step
    changes (a copy restores it exactly); fpar / ipar: float64 / int64 constants; inputs:
    float64, every input the model holds (Booleans as 0/1), possibly a view of state;
    input_slots / output_slots: variable name -> index in inputs / y; n_outputs: len(y);
    files: the source files the module's compiled code depends on (the loop's cache key);
    finite_inputs: the unit refuses non-finite inputs (the loop then stops with its error);
    failure: what a nonzero ``kstep`` status means, for the error message;
    commit(seconds): called once after the loop stepped the arrays for ``seconds`` (s) so the
    unit's own object agrees with them again (e.g. an FMU takes the state back).
    """

    module: str
    state: Any
    fpar: Any
    ipar: Any
    inputs: Any
    input_slots: dict[str, int]
    output_slots: dict[str, int]
    n_outputs: int
    files: tuple = ()
    finite_inputs: bool = False
    failure: str = "its step failed"
    commit: Callable[[float], None] = field(default=lambda seconds: None)


class UnitBase(ABC):
    """Convenience base: implements the optional fast paths on top of get/set.

    Subclasses implement the abstract methods; ``free_state`` is optional (a token
    from ``save_state`` that is no longer needed, e.g. an fmi2FMUstate to free).
    """

    name: str
    can_rollback: bool = False
    accepts_input_law: bool = False

    @abstractmethod
    def variables(self) -> dict[str, VariableInfo]:
        """All variables by name."""

    def input_law_problems(self, pairs: Sequence[tuple[str, str]]) -> list[str]:
        """Why (input, output) pairs cannot be law terms here (empty list: all can)."""
        return [f"unit {self.name!r} does not accept input laws"]

    def set_input_law(self, law: InputLaw | None) -> None:
        """Make inputs follow ``law`` over the coming steps (None: held inputs again)."""
        raise NotImplementedError(f"unit {self.name!r} does not accept input laws")

    def applied_inputs(self, names: Sequence[str]) -> list[Value]:
        """Mean over the last step of the named inputs as applied (under a law), else as set."""
        return self.get(list(names))

    def setup(self, start_time: float) -> None:
        """Prepare to start at ``start_time`` (s); parameters may still be set after this."""

    def initialize(self) -> None:
        """Finish initialisation; after this only inputs may be set."""

    @abstractmethod
    def set(self, values: dict[str, Value]) -> None:
        """Set inputs (or, before ``initialize``, parameters) by name."""

    @abstractmethod
    def get(self, names: list[str]) -> list[Value]:
        """Values of the named variables, in the same order."""

    @abstractmethod
    def step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` (s); raise UnitError on discard or failure."""

    def save_state(self) -> object:
        """A token restoring the full current state (only when ``can_rollback``)."""
        raise NotImplementedError(f"unit {self.name!r} cannot save its state")

    def restore_state(self, s: object) -> None:
        """Return to the state saved in token ``s``."""
        raise NotImplementedError(f"unit {self.name!r} cannot restore a state")

    def free_state(self, s: object) -> None:
        """Release a state token (default: nothing to release)."""

    def terminate(self) -> None:
        """End the simulation and release resources; idempotent."""

    def compiled_kernel(self) -> UnitKernel | None:
        """The model as compiled functions for the master's compiled loop (after
        ``initialize``), or None: the master then steps this unit through ``step``."""
        return None

    # --- fast paths (override for speed) -------------------------------------------
    def make_stepper(self) -> Callable[[float, float], None]:
        """A callable (t, h) doing ``step``; the master calls it every (sub)step."""
        return self.step

    def make_getter(self, names: Sequence[str]) -> Callable[[], list[Value]]:
        """A callable returning the current values of ``names`` as a new list."""
        names = list(names)
        get = self.get
        return lambda: get(names)

    def make_setter(self, names: Sequence[str]) -> Callable[[Sequence[Value]], None]:
        """A callable setting ``names`` to a sequence of values in the same order."""
        names = list(names)
        set_ = self.set

        def setter(values: Sequence[Value]) -> None:
            set_(dict(zip(names, values)))

        return setter
