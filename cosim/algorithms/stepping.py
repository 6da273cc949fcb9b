"""Stepping algorithms: how one macro step [t_n, t_n + h] is taken (times in s).

* :class:`Jacobi`: every unit steps from inputs extrapolated from outputs at t_n and
  before; the units are independent within a step.
* :class:`GaussSeidel`: units step one after another in ``order``; a later unit's
  inputs use the outputs an earlier unit has just produced at t_n+1.
* :class:`Iterative`: fixed point on each macro step. The units are saved, stepped
  (first from jacobi inputs), then restored and stepped again with inputs from the
  latest iterate of the outputs at t_n+1, until successive iterates of every connected
  output agree within ``abs_tol + rel_tol * |y|`` or ``max_iterations`` is reached.
  ``relaxation`` (0 < w <= 1) blends iterates: y <- y_prev + w (y_new - y_prev). Needs
  every unit to roll back (:class:`cosim.errors.CapabilityError` otherwise).

An algorithm acts only through the master's core (:class:`cosim.core.Core`, its
interface in that module's docstring): ``advance`` sets a unit's inputs and steps it,
``read`` fetches its outputs, ``publish`` makes them the sample at t_n+1 (fresh for later
units), ``push_iterate`` replaces that sample, ``end_macro_step`` closes the step.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar, Literal

from pydantic import Field

from cosim.errors import BadInput, CapabilityError
from cosim.spec import SpecModel

if TYPE_CHECKING:
    from cosim.algorithms.compiled import CouplingPlan
    from cosim.core import Core
    from cosim.master import System

__all__ = ["Algorithm", "AlgorithmSpec", "Jacobi", "GaussSeidel", "Iterative", "JacobiSpec", "GaussSeidelSpec",
           "IterativeSpec"]


class AlgorithmSpec(SpecModel):
    """Base of an algorithm's YAML spec (``master.algorithm``); ``type`` is its name."""

    type: str

    variable_step: ClassVar[bool] = False  # the algorithm decides each step (master.macro_step_s: the base tick)

    def unit_problems(self, units: Sequence[str]) -> list[tuple[tuple[str, ...], str]]:
        """Problems with the unit names this spec refers to: (field path under the spec, message)."""
        return []

    def master_problems(self, macro_step_s: float, extrapolation: str) -> list[tuple[tuple[str, ...], str]]:
        """Problems with the master's other settings: (field path under the spec, message)."""
        return []

    def substep_reference_s(self, macro_step_s: float) -> float:
        """The step a unit's sub-step count refers to (s): the macro step; a variable-step
        algorithm's largest step."""
        return macro_step_s

    def build(self, unit_order: Sequence[str]) -> "Algorithm":  # pragma: no cover - each spec builds its own
        """The algorithm; unit_order: the scenario's preferred stepping order (units that lead first)."""
        raise NotImplementedError


class JacobiSpec(AlgorithmSpec):
    """All units step in parallel on the inputs of the previous exchange."""

    type: Literal["jacobi"] = "jacobi"

    def build(self, unit_order: Sequence[str]) -> "Algorithm":
        return Jacobi()


class GaussSeidelSpec(AlgorithmSpec):
    """Units step one after another; later units see the earlier ones' new outputs."""

    type: Literal["gauss-seidel"] = "gauss-seidel"
    order: list[str] | None = Field(None, description="unit names in stepping order, each once; default: the "
                                    "chassis (units whose kinematics drive the others) first, then the rest in "
                                    "the file's order")

    def unit_problems(self, units: Sequence[str]) -> list[tuple[tuple[str, ...], str]]:
        if self.order is not None and sorted(self.order) != sorted(units):
            return [(("order",), f"order must name each unit once: {', '.join(units)} (got {self.order})")]
        return []

    def build(self, unit_order: Sequence[str]) -> "Algorithm":
        return GaussSeidel(order=list(self.order or unit_order))


class IterativeSpec(AlgorithmSpec):
    """Fixed-point iteration on each macro step with rollback of every unit."""

    type: Literal["iterative"] = "iterative"
    rel_tol: float = Field(1e-6, ge=0, description="convergence: successive iterates of every exchanged output "
                           "agree within abs_tol + rel_tol * |y|")
    abs_tol: float = Field(1e-9, ge=0, description="absolute part of the convergence test, in the outputs' SI units")
    max_iterations: int = Field(10, ge=2, description="cap on steps of each unit per macro step")
    relaxation: float = Field(1.0, gt=0, le=1, description="under-relaxation factor of the input update")

    def build(self, unit_order: Sequence[str]) -> "Algorithm":
        return Iterative(rel_tol=self.rel_tol, abs_tol=self.abs_tol, max_iterations=self.max_iterations,
                         relaxation=self.relaxation)


class Algorithm:
    """Base of the stepping algorithms; ``spec``: the YAML spec class that builds it."""

    name = "base"
    requires_rollback = False
    variable_step = False
    spec: ClassVar[type[AlgorithmSpec]]

    def check_capabilities(self, system: "System") -> None:
        """Raise CapabilityError if a unit cannot do what this algorithm asks of it."""
        if not self.requires_rollback:
            return
        for u in system.units:
            if not getattr(u, "can_rollback", False):
                raise CapabilityError(
                    f"algorithm {self.name!r} rolls every unit back each macro step, but unit "
                    f"{u.name!r} cannot save and restore its state (e.g. an FMU without "
                    "canGetAndSetFMUstate); use 'jacobi' or 'gauss-seidel'",
                    unit=u.name,
                    capability="rollback",
                )

    def check_macro_step(self, h: float) -> None:
        """Raise BadInput if the master's macro step h (s) does not suit this algorithm."""

    def bind(self, core: "Core") -> None:
        """Resolve names against the units once, before the first step."""

    def do_step(self, core: "Core", n: int, t: float, h: float) -> float | None:  # pragma: no cover
        """Take macro step n from t (s). Fixed step: over h, returns None; variable step
        (``variable_step``): any whole number of ticks up to h, returns the step taken (s)."""
        raise NotImplementedError

    def compile(self, core: "Core"):
        """A generated (t, h) step function doing what do_step does, or None (the master
        asks once the extrapolation history is full and when core.fast_ok)."""
        return None

    def compiled_plan(self, core: "Core") -> "CouplingPlan | None":
        """How this algorithm steps, for the master's compiled loop
        (cosim.algorithms.compiled), or None: it steps through ``do_step`` only."""
        return None

    def adopt_compiled(self, counters: dict) -> None:
        """Take over the state a compiled loop left (its ``counters()``)."""

    def describe(self) -> dict:
        return {"name": self.name}


@dataclass
class Jacobi(Algorithm):
    """All units step in parallel from extrapolated inputs."""

    name = "jacobi"
    spec: ClassVar[type[AlgorithmSpec]] = JacobiSpec

    def compile(self, core: "Core"):
        return core.compile_fast(range(core.n_units), False)

    def do_step(self, core: "Core", n: int, t: float, h: float) -> None:
        advance, read = core.advance, core.read
        nu = core.n_units
        for u in range(nu):
            advance(u, t, h)
        outs = [read(u) for u in range(nu)]
        for u in range(nu):
            core.publish(u, outs[u])
        core.end_macro_step()


@dataclass
class GaussSeidel(Algorithm):
    """Units step in sequence; ``order`` lists unit names (default: as given to System)."""

    order: Sequence[str] | None = None
    name = "gauss-seidel"
    spec: ClassVar[type[AlgorithmSpec]] = GaussSeidelSpec
    _seq: list[int] = field(default_factory=list, repr=False)

    def bind(self, core: "Core") -> None:
        if self.order is None:
            self._seq = list(range(core.n_units))
            return
        names = list(self.order)
        known = core.unit_names
        unknown = [x for x in names if x not in known]
        if unknown or sorted(names) != sorted(known):
            raise BadInput(
                f"gauss-seidel order {names} must list each unit exactly once: {', '.join(known)}",
                field="algorithm.order",
            )
        self._seq = [known.index(x) for x in names]

    def compile(self, core: "Core"):
        return core.compile_fast(self._seq, True)

    def compiled_plan(self, core: "Core") -> "CouplingPlan | None":
        from cosim.algorithms.compiled import CouplingPlan

        return CouplingPlan(first=self._seq[0]) if len(self._seq) == 2 else None

    def do_step(self, core: "Core", n: int, t: float, h: float) -> None:
        advance, read, publish = core.advance, core.read, core.publish
        for u in self._seq:
            advance(u, t, h)
            publish(u, read(u))
        core.end_macro_step()

    def describe(self) -> dict:
        return {"name": self.name, "order": [*self.order] if self.order else None}


@dataclass
class Iterative(Algorithm):
    """Fixed-point iteration per macro step with rollback of every unit.

    rel_tol / abs_tol: convergence on successive output iterates (abs_tol in the
    outputs' SI units); max_iterations: cap on unit re-steps per macro step (>= 2);
    relaxation: 0 < w <= 1.
    """

    rel_tol: float = 1e-9
    abs_tol: float = 1e-12
    max_iterations: int = 10
    relaxation: float = 1.0
    name = "iterative"
    spec: ClassVar[type[AlgorithmSpec]] = IterativeSpec
    requires_rollback = True
    iterations_total: int = field(default=0, repr=False)
    iterations_max: int = field(default=0, repr=False)
    not_converged_steps: int = field(default=0, repr=False)

    def __post_init__(self) -> None:
        if not (0.0 < self.relaxation <= 1.0):
            raise BadInput(f"iterative relaxation {self.relaxation} must be in (0, 1]", field="algorithm.relaxation")
        if self.max_iterations < 2:
            raise BadInput(f"iterative max_iterations {self.max_iterations} must be >= 2", field="algorithm.max_iterations")
        if self.rel_tol < 0 or self.abs_tol < 0:
            raise BadInput("iterative tolerances must be >= 0", field="algorithm.rel_tol")

    def bind(self, core: "Core") -> None:
        self.iterations_total = self.iterations_max = self.not_converged_steps = 0

    def do_step(self, core: "Core", n: int, t: float, h: float) -> None:
        nu = core.n_units
        advance, read = core.advance, core.read
        watch = [core.connected_outputs(u) for u in range(nu)]  # per unit: outputs that feed inputs
        tokens = [core.save_state(u) for u in range(nu)]
        try:
            for u in range(nu):
                advance(u, t, h)
            prev = [read(u) for u in range(nu)]
            if core.has_feedthrough:
                core.refresh_outputs(prev)
            for u in range(nu):
                core.publish(u, prev[u])
            w = self.relaxation
            rtol, atol = self.rel_tol, self.abs_tol
            k = 1
            converged = False
            while k < self.max_iterations:
                for u in range(nu):
                    core.restore_state(u, tokens[u])
                for u in range(nu):
                    advance(u, t, h)
                new = [read(u) for u in range(nu)]
                if core.has_feedthrough:
                    core.refresh_outputs(new)
                k += 1
                converged = True
                for u in range(nu):
                    pu, nw = prev[u], new[u]
                    for i in watch[u]:
                        if abs(nw[i] - pu[i]) > atol + rtol * abs(nw[i]):
                            converged = False
                            break
                    if not converged:
                        break
                if w != 1.0 and not converged and k < self.max_iterations:
                    for u in range(nu):
                        pu, nw = prev[u], new[u]
                        for i in watch[u]:
                            nw[i] = pu[i] + w * (nw[i] - pu[i])
                for u in range(nu):
                    core.push_iterate(u, new[u])
                prev = new
                if converged:
                    break
        finally:
            for u in range(nu):
                core.free_state(u, tokens[u])
        self.iterations_total += k
        self.iterations_max = max(self.iterations_max, k)
        if not converged:
            self.not_converged_steps += 1
        core.end_macro_step()

    def describe(self) -> dict:
        return {
            "name": self.name,
            "rel_tol": self.rel_tol,
            "abs_tol": self.abs_tol,
            "max_iterations": self.max_iterations,
            "relaxation": self.relaxation,
            "iterations_total": self.iterations_total,
            "iterations_max": self.iterations_max,
            "not_converged_steps": self.not_converged_steps,
        }
