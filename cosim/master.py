"""The co-simulation master: a system of units, their connections, and the step loop.

Time: communication points are ``t_n = t0 + n * h`` from the integer counter n (never
accumulated); a run of ``t_end`` takes ``N = floor((t_end - t0) / h + 1e-9)`` macro steps.
All values are SI in each unit's own signs (connections convert with gain/offset).

Per macro step n: the scenario events due at step n are written to their inputs (an
event is the only writer of an input from outside, and only of an unconnected input);
the algorithm sets every connected input from extrapolated source samples (plus the
energy correction), steps the units (each in ``substeps`` equal sub-steps if asked,
inputs re-extrapolated per sub-step) and reads their outputs at t_n+1; the power ports'
residuals are updated; every observer receives the row at t_n+1: an observer with
``observe_block(rows)`` in blocks of up to ``block_rows`` rows (a read-only float64 array,
one row per communication point, columns as below, Integer and Boolean values as exact
floats; cosim.observers.base), any other as a list per row right after the step.

The row an observer sees (columns fixed at start): ``time``, then every output of every
unit as ``unit.variable``, then every connected input, then every event-written input, as
``unit.variable`` holding the value used over the step that ended at that time (at
t0: the value the first step will use with constant extrapolation), then per power port
``energy[<port>].step_J`` and ``energy[<port>].total_J`` (residual of the step and the
running energy error, J; see cosim.algorithms.correction).

Entry point::

    system = System(units=[a, b], connections=connect("b.force", "a.force") + ...)
    master = Master(system, algorithm="jacobi", macro_step=1e-3,
                    extrapolation="linear", observers=[Recorder("out/ts.parquet")])
    result = master.run(t_end=10.0)   # RunResult; result.status == "completed"
"""
from __future__ import annotations

import gc
import math
import sys
import threading
import time as _time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cosim.algorithms.compiled import FAIL_FIRST, CompiledCoupling, build_coupling
from cosim.algorithms.correction import EnergyCorrection
from cosim.algorithms.extrapolation import extrapolation_order
from cosim.algorithms.registry import make_algorithm
from cosim.algorithms.stepping import Algorithm
from cosim.connections import Connection, closest, validate_connections
from cosim.core import Core
from cosim.errors import BadInput, CosimError, RunFailed, UnitError
from cosim.units.base import Unit, VariableInfo

__all__ = ["Event", "System", "Master", "RunResult", "RunInfo", "Core"]


@dataclass(frozen=True)
class Event:
    """A scenario event: at ``time_s`` (s) write ``value`` to input ``unit.variable``.

    Applied before the macro step starting at the first communication point >= time_s.
    """

    time_s: float
    unit: str
    variable: str
    value: float | int | bool


@dataclass
class RunResult:
    """Outcome of :meth:`Master.run`.

    status: ``completed`` / ``stopped`` (a unit asked to stop: UnitError, e.g. fmi2Discard)
    / ``failed`` (any other error) / ``interrupted`` (Ctrl-C); steps: macro steps done;
    end_time_s: last communication point reached; error: the exception, if any;
    wall_time_s: the whole run (setup, initialisation, steps, observers' finish);
    loop_time_s / loop_cpu_s: the macro-step loop alone (wall / process CPU time, s).
    With a variable-step algorithm (``algorithm.variable_step``) macro_step_s is the base
    tick every step is a whole multiple of, and steps counts the communication steps taken.
    """

    status: str
    steps: int
    start_time_s: float
    end_time_s: float
    macro_step_s: float
    wall_time_s: float
    message: str = ""
    error: BaseException | None = None
    algorithm: dict = field(default_factory=dict)
    loop_time_s: float = 0.0
    loop_cpu_s: float = 0.0
    extrapolation: str = "constant"

    @property
    def ok(self) -> bool:
        return self.status == "completed"

    def raise_for_status(self) -> None:
        """Raise RunFailed (chained to the cause) unless completed."""
        if self.ok:
            return
        if isinstance(self.error, RunFailed):
            raise self.error
        raise RunFailed(f"run {self.status} at t = {self.end_time_s:.6g} s: {self.message}") from self.error

    def as_dict(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "steps": self.steps,
            "start_time_s": self.start_time_s,
            "end_time_s": self.end_time_s,
            "macro_step_s": self.macro_step_s,
            "wall_time_s": self.wall_time_s,
            "loop_time_s": self.loop_time_s,
            "loop_cpu_s": self.loop_cpu_s,
            "message": self.message,
            "algorithm": self.algorithm,
            "extrapolation": self.extrapolation,
        }


@dataclass(frozen=True)
class RunInfo:
    """What observers learn at start: the row's columns and the time grid."""

    columns: list[str]
    start_time_s: float
    macro_step_s: float
    n_steps: int  # macro steps (variable step: ticks, the most steps the run can take)
    variables: dict[str, VariableInfo]  # "unit.variable" -> info
    ports: list[str]
    end_time_s: float = math.nan  # the last communication point (s)
    variable_step: bool = False  # rows come at irregular times (whole multiples of macro_step_s)
    output_interval_s: float | None = None  # the master stops at every t0 + j * this (variable step)


class System:
    """Units and validated connections.

    units: the units (names unique, without '.'); connections: Connection objects (or
    lists of them, as returned by :func:`cosim.connections.connect`).
    """

    def __init__(self, *, units: Sequence[Unit], connections: Iterable[Connection | Sequence[Connection]] = ()) -> None:
        self.units = list(units)
        names = [u.name for u in self.units]
        for n in names:
            if not n or "." in n:
                raise BadInput(f"unit name {n!r} must be non-empty and contain no '.'", field="units")
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise BadInput(f"unit names must be unique; repeated: {', '.join(dup)}", field="units")
        self.variables: dict[str, dict[str, VariableInfo]] = {u.name: dict(u.variables()) for u in self.units}
        flat: list[Connection] = []
        for c in connections:
            if isinstance(c, Connection):
                flat.append(c)
            else:
                flat.extend(c)
        self.connections = validate_connections(flat, self.variables)

    def unit(self, name: str) -> Unit:
        for u in self.units:
            if u.name == name:
                return u
        raise BadInput(f"no unit {name!r}; units: {', '.join(self.variables)}")


class Master:
    """Runs a :class:`System`.

    algorithm: ``"jacobi"`` | ``"gauss-seidel"`` | ``"iterative"`` | ``"linear-implicit"`` or an
    Algorithm instance (GaussSeidel(order=[...]), Iterative(rel_tol=..., max_iterations=...,
    relaxation=...), LinearImplicit(receiver=..., jacobian=...));
    macro_step: h (s, > 0); start_time: t0 (s); extrapolation: ``constant`` | ``linear`` |
    ``quadratic``; correction: None, ``"energy"`` (EnergyCorrection()) or an
    EnergyCorrection; measure_energy: compute the port residuals without correcting
    (ports found automatically, sign +1); observers: read-only observers; events:
    Event list; substeps: unit name -> number of sub-steps per macro step;
    feedthrough: names of units whose outputs depend directly on their inputs (e.g. a
    spring given a displacement): after each macro step their inputs are set to the
    values at t_n+1 and their outputs re-read, so an output at t_n+1 does not carry the
    step-mean input (without this, such an output is only first-order accurate whatever
    the extrapolation). ``"auto"``: the units whose ``direct_feedthrough`` is True
    (FMUUnit reads it from ModelStructure; pythonfmu FMUs always say True);
    block_rows: rows per block handed to block observers (``observe_block``; >= 1; default
    256, the compiled loop's 2048): a divergence they detect stops the run at the end of
    the block, reported at the row where it happened (module docstring).
    output_interval: s (> 0) or None; the output grid t0 + j * output_interval. A
    variable-step algorithm never steps over its points (nor over an event's or the end
    time), so observers get rows there (the ride metric samples on it); it must then be a
    whole multiple of macro_step. Fixed-step algorithms land on it when it is a multiple of
    their step.
    compiled: run the whole loop compiled (cosim.algorithms.compiled) where the units offer
    compiled kernels, the algorithm a compiled plan and every observer takes blocks (same
    arithmetic, same rows); False: always step the units through their interface.
    ``RunResult.algorithm["compiled_loop"]`` says which ran (and why not).

    Variable step (an algorithm with ``variable_step = True``, e.g. ``adaptive``):
    macro_step is the base tick; time is t0 + k * macro_step from the integer tick
    counter k; each ``do_step(core, n, t, h_max)`` may take any whole number of ticks up
    to h_max (the distance to the next event, output grid point or the end) and returns
    the step it took (s).
    """

    def __init__(
        self,
        system: System,
        *,
        macro_step: float,
        algorithm: str | Algorithm = "jacobi",
        start_time: float = 0.0,
        extrapolation: str = "constant",
        correction: str | EnergyCorrection | None = None,
        measure_energy: bool = False,
        observers: Sequence[Any] = (),
        events: Sequence[Event] = (),
        substeps: Mapping[str, int] | None = None,
        feedthrough: Sequence[str] | str = (),
        block_rows: int | None = None,
        output_interval: float | None = None,
        compiled: bool = True,
    ) -> None:
        if not (isinstance(macro_step, (int, float)) and math.isfinite(macro_step) and macro_step > 0):
            raise BadInput(f"macro_step must be a positive number of seconds, got {macro_step!r}", field="macro_step")
        self.system = system
        self.h = float(macro_step)
        self.t0 = float(start_time)
        self.algorithm = make_algorithm(algorithm)
        self.extrapolation = extrapolation
        self.order = extrapolation_order(extrapolation)
        if correction == "energy":
            correction = EnergyCorrection()
        elif isinstance(correction, str):
            raise BadInput(f"correction {correction!r} must be None or 'energy'", field="correction")
        self.correction = correction
        self.measure_energy = measure_energy
        self.observers = list(observers)
        if block_rows is not None and (not isinstance(block_rows, int) or block_rows < 1):
            raise BadInput(f"block_rows {block_rows!r} must be an integer >= 1", field="block_rows")
        self.block_rows = block_rows  # None: 256 rows, 2048 in the compiled loop
        self.compiled = bool(compiled)
        self.substeps = dict(substeps or {})
        for name, m in self.substeps.items():
            if name not in system.variables:
                raise BadInput(f"substeps: no unit {name!r}; units: {', '.join(system.variables)}", field="substeps")
            if not isinstance(m, int) or m < 1:
                raise BadInput(f"substeps[{name}] = {m!r} must be an integer >= 1", field="substeps")
        if feedthrough == "auto":
            feedthrough = [u.name for u in system.units if getattr(u, "direct_feedthrough", False)]
        self.feedthrough = list(feedthrough)
        for name in self.feedthrough:
            if name not in system.variables:
                raise BadInput(f"feedthrough: no unit {name!r}; units: {', '.join(system.variables)}", field="feedthrough")
        self.algorithm.check_capabilities(system)
        self.algorithm.check_macro_step(self.h)
        self.variable_step = bool(getattr(self.algorithm, "variable_step", False))
        self.output_interval = None
        self._grid_ticks = 0
        if output_interval is not None:
            ok = isinstance(output_interval, (int, float)) and math.isfinite(output_interval) and output_interval > 0
            if not ok:
                raise BadInput(f"output_interval must be a positive number of seconds, got {output_interval!r}",
                               field="output_interval")
            self.output_interval = float(output_interval)
            m = round(self.output_interval / self.h)
            if m >= 1 and abs(m * self.h - self.output_interval) <= 1e-9 * self.output_interval:
                self._grid_ticks = int(m)
            elif self.variable_step:
                raise BadInput(f"output_interval {output_interval!r} s must be a whole multiple of the base tick "
                               f"macro_step = {self.h!r} s (the variable-step master stops on every grid point)",
                               field="output_interval")
        self.events = sorted(events, key=lambda e: e.time_s)
        self._event_targets = self._validate_events()
        self.core: Core | None = None

    def _validate_events(self) -> list[tuple[str, str]]:
        sysv = self.system.variables
        connected = {c.target for c in self.system.connections}
        targets = []
        for k, e in enumerate(self.events):
            where = f"events[{k}] ({e.unit}.{e.variable} at {e.time_s} s)"
            if e.unit not in sysv:
                hint = closest(e.unit, sysv)
                raise BadInput(f"{where}: no unit {e.unit!r}; closest: {', '.join(hint)}", field="events")
            vs = sysv[e.unit]
            if e.variable not in vs:
                hint = closest(e.variable, [n for n, v in vs.items() if v.causality == "input"])
                raise BadInput(f"{where}: unit {e.unit!r} has no variable {e.variable!r}; closest: {', '.join(hint)}", field="events")
            if vs[e.variable].causality != "input":
                raise BadInput(f"{where}: {e.variable} is a {vs[e.variable].causality}, events write inputs", field="events")
            if f"{e.unit}.{e.variable}" in connected:
                raise BadInput(f"{where}: input is driven by a connection; an event may only write an unconnected input", field="events")
            if (e.unit, e.variable) not in targets:
                targets.append((e.unit, e.variable))
        return targets

    def _observed_outputs(self) -> dict[str, set[str]] | None:
        """Outputs the observers need, by unit (None: all). An observer may define
        ``needs(available) -> list[str] | None`` naming the ``unit.variable`` columns it
        reads; without it, or returning None, every output is read every step."""
        out: dict[str, set[str]] = {}
        available = [f"{u}.{n}" for u, vs in self.system.variables.items() for n in vs]
        for ob in self.observers:
            needs = getattr(ob, "needs", None)
            names = needs(available) if needs is not None else None
            if names is None:
                return None
            for ref in names:
                if ref == "time" or "." not in ref:
                    continue
                u, _, var = ref.partition(".")
                out.setdefault(u, set()).add(var)
        return out

    def n_steps(self, t_end: float) -> int:
        """Number of macro steps to reach t_end (s) from t0 without passing it."""
        if not math.isfinite(t_end) or t_end < self.t0:
            raise BadInput(f"t_end {t_end!r} must be >= start time {self.t0}", field="t_end")
        return int(math.floor((t_end - self.t0) / self.h + 1e-9))

    def run(self, t_end: float) -> RunResult:
        """Simulate from t0 to t_end (s); return a RunResult (partial results kept by observers)."""
        n_total = self.n_steps(t_end)
        h, t0 = self.h, self.t0
        wall0 = _time.perf_counter()
        status, message, error = "completed", "", None
        n = 0
        progress = [0, 0]  # variable step: (steps taken, ticks reached), kept if the run fails
        loop0 = loop1 = cpu0 = cpu1 = None
        core: Core | None = None
        blocks: _Blocks | None = None
        frozen = False
        row_ob = None  # a single-row observer that raised on the row last captured
        compiled_ran = False  # the loop ran compiled (cosim.algorithms.compiled)
        compiled_note = "not reached"
        tripped: int | None = None  # rows up to where a block observer stopped the run
        units = self.system.units
        started: list[Any] = []
        try:
            core = Core(
                self.system,
                read=self._observed_outputs(),
                order=self.order,
                substeps=self.substeps,
                correction=self.correction,
                measure_ports=self.measure_energy,
                event_targets=self._event_targets,
                feedthrough=self.feedthrough,
            )
            self.core = core
            for u in units:
                started.append(u)
                u.setup(t0)
            core.bind_io()
            self.algorithm.bind(core)
            for u in units:
                u.initialize()
            core.start(h)
            info = RunInfo(
                columns=core.columns(),
                start_time_s=t0,
                macro_step_s=h,
                n_steps=n_total,
                variables={f"{u.name}.{k}": v for u in units for k, v in self.system.variables[u.name].items()},
                ports=[p.name for p in core.ports],
                end_time_s=t0 + n_total * h,
                variable_step=self.variable_step,
                output_interval_s=self.output_interval,
            )
            for ob in self.observers:
                ob.start(info)
            block_obs = [ob for ob in self.observers if hasattr(ob, "observe_block")]
            observers = [ob for ob in self.observers if not hasattr(ob, "observe_block")]
            # deferred port columns assume the fixed step h on every row
            capture = core.make_capture(defer_ports=not observers and not self.variable_step) if block_obs else None
            blocks = _Blocks(core, block_obs)
            if capture is not None:
                capture(t0)
            if observers:
                row0 = core.row(t0)
                for ob in observers:
                    ob.observe(0, t0, row0)
            events = []
            for e in self.events:
                u = core.unit_names.index(e.unit)
                events.append((self._event_step(e), u, core.event_slot(u, e.variable), e.value))
            coupling, why = None, "off (Master(compiled=False))"
            if self.compiled:
                if any(not getattr(ob, "between_steps", False) for ob in observers):
                    why = "a single-row observer (without observe_block)"
                else:
                    coupling, why = build_coupling(core, self.algorithm.compiled_plan(core), units,
                                                   [(u, core.event_names(u)[slot]) for _, u, slot, _ in events])
            compiled_note = why if coupling is None else ""
            ev_i, n_ev = 0, len(events)
            do_step = self.algorithm.do_step
            fast = None
            compile_at = core.order if core.fast_ok else -1
            compile_fast = getattr(self.algorithm, "compile", None)
            write_event = core.write_event
            k_block, block_rows = 1, self.block_rows or 256
            # what exists before the loop (modules, models, units) is never garbage of the
            # loop: frozen, the collector's full passes visit only the loop's own objects
            # (they were 6 % of the loop, each pass walking numba's and pybullet's heaps)
            gc.freeze()
            frozen = True
            loop0, cpu0 = _time.perf_counter(), _time.process_time()
            if coupling is not None:
                compiled_ran = True
                self._run_compiled(coupling, core, events, n_total, progress, blocks, observers)
            elif self.variable_step:
                def emit(step: int, t1: float) -> None:
                    """One row at t1 after step number ``step``: captured for the block
                    observers, handed to the single-row ones."""
                    nonlocal k_block, row_ob
                    if capture is not None:
                        capture(t1)
                        k_block += 1
                        if k_block >= block_rows:
                            blocks.deliver()
                            k_block = 0
                    if observers:
                        row = core.row(t1)
                        for ob in observers:
                            row_ob = ob
                            ob.observe(step, t1, row)
                        row_ob = None

                self._run_variable(core, events, n_total, progress, emit)
            for n in range(0 if self.variable_step or compiled_ran else n_total):
                t = t0 + n * h
                if n == compile_at and compile_fast is not None:
                    fast = compile_fast(core)
                while ev_i < n_ev and events[ev_i][0] <= n:
                    _, u, slot, value = events[ev_i]
                    write_event(u, slot, value)
                    ev_i += 1
                if fast is not None:
                    fast(t, h)
                else:
                    do_step(core, n, t, h)
                t1 = t0 + (n + 1) * h
                if capture is not None:
                    capture(t1)
                    k_block += 1
                    if k_block >= block_rows:
                        blocks.deliver()
                        k_block = 0
                if observers:
                    row = core.row(t1)
                    for ob in observers:
                        row_ob = ob
                        ob.observe(n + 1, t1, row)
                    row_ob = None
            n = progress[0] if self.variable_step or compiled_ran else n_total
            blocks.deliver()
            loop1, cpu1 = _time.perf_counter(), _time.process_time()
        except _Tripped as exc:
            status, message, error, n = "stopped", str(exc.error), exc.error, exc.steps
            tripped = n
        except UnitError as exc:
            status, message, error = "stopped", str(exc), exc
        except KeyboardInterrupt as exc:
            status, message, error = "interrupted", "interrupted by the user", exc
        except CosimError as exc:
            status, message, error = "failed", str(exc), exc
        except Exception as exc:  # noqa: BLE001 - a unit's own failure must still leave the partial results
            status, message, error = "failed", f"{type(exc).__name__}: {exc}", exc
        if frozen:
            gc.unfreeze()
        if (self.variable_step or compiled_ran) and tripped is None:
            n = progress[0]
        if blocks is not None and status != "completed":
            # the rows captured before the failure still reach the block observers; a
            # divergence among them is the earlier, and so the reported, cause
            # that row goes to the block observers listed before the single-row one that raised
            # on it, as if they had all taken single rows
            late = set()
            if row_ob is not None:
                at = self.observers.index(row_ob)
                late = {id(b) for b in blocks.observers if self.observers.index(b) > at}
            try:
                blocks.deliver(without_last=late)
            except _Tripped as exc:
                status, message, error, n = "stopped", str(exc.error), exc.error, min(n, exc.steps)
                tripped = n
            except Exception:  # noqa: BLE001 - the first error is the one to report
                pass
        if self.variable_step or compiled_ran:
            ticks = progress[1]
            if tripped is not None and tripped < progress[0]:
                # a block observer stopped the run at an earlier row: the time of that row
                at = getattr(error, "time", None)
                ticks = round((at - t0) / h) if at is not None else ticks
        else:
            ticks = n
        result = RunResult(
            status=status,
            steps=n,
            start_time_s=t0,
            end_time_s=t0 + ticks * h,
            macro_step_s=h,
            wall_time_s=_time.perf_counter() - wall0,
            message=message,
            error=error,
            algorithm={**self.algorithm.describe(), "compiled_loop": compiled_ran,
                       **({"compiled_loop_not_used": compiled_note} if not compiled_ran else {})},
            extrapolation=self.extrapolation,
            loop_time_s=((loop1 or _time.perf_counter()) - loop0) if loop0 is not None else 0.0,
            loop_cpu_s=((cpu1 or _time.process_time()) - cpu0) if cpu0 is not None else 0.0,
        )
        for ob in self.observers:
            try:
                ob.finish(result)
            except Exception as exc:  # noqa: BLE001
                if result.error is None:
                    result.status, result.message, result.error = "failed", f"observer {ob!r}: {exc}", exc
        for u in started:
            try:
                u.terminate()
            except Exception:  # noqa: BLE001 - terminate after a failure may fail again; the first error is the one to report
                pass
        if isinstance(error, (BadInput,)) and n == 0 and core is None:
            raise error
        return result

    def _run_variable(self, core: Core, events: list, k_end: int, progress: list[int],
                      emit: Callable[[int, float], None]) -> None:
        """The variable-step loop: ticks k = 0 .. k_end; each step ends at most at the next
        event tick, output grid point or k_end (progress: [steps, ticks], updated per step;
        emit(step, t): the row after each step)."""
        h, t0 = self.h, self.t0
        do_step = self.algorithm.do_step
        write_event = core.write_event
        grid = self._grid_ticks
        ev_i, n_ev = 0, len(events)
        k = n = 0
        while k < k_end:
            while ev_i < n_ev and events[ev_i][0] <= k:
                _, u, slot, value = events[ev_i]
                write_event(u, slot, value)
                ev_i += 1
            limit = k_end
            if ev_i < n_ev and events[ev_i][0] < limit:
                limit = events[ev_i][0]
            if grid:
                g = (k // grid + 1) * grid
                if g < limit:
                    limit = g
            taken = do_step(core, n, t0 + k * h, (limit - k) * h)
            m = round(taken / h) if taken is not None else -1
            if not (1 <= m <= limit - k) or abs(m * h - taken) > 1e-9 * taken:
                raise RunFailed(f"algorithm {self.algorithm.name!r} took a step of {taken!r} s at t = "
                                f"{t0 + k * h:.9g} s: it must be a whole number of ticks ({h:g} s) up to "
                                f"{(limit - k) * h:.9g} s")
            k += m
            n += 1
            progress[0], progress[1] = n, k
            emit(n, t0 + k * h)

    def _run_compiled(self, cc: CompiledCoupling, core: Core, events: list, k_end: int, progress: list[int],
                      blocks: "_Blocks", between: list[Any]) -> None:
        """The loop compiled (cosim.algorithms.compiled): chunks of at most block_rows steps,
        each ending at the next event tick or the end, its rows handed to the block observers;
        events: the run's (step, unit, event slot, value), in time order;
        between: observers reading no row (``between_steps``), called once after each chunk
        with its last step and time (row None); progress: [steps, ticks], updated per chunk.
        The units get their arrays back at the end, also after a failure or Ctrl-C (which
        is seen between chunks)."""
        h, t0 = self.h, self.t0
        grid = self._grid_ticks if self.variable_step else 0
        ev_i, n_ev = 0, len(events)
        ncol = len(core.columns())
        # larger blocks than the Python path's: the observers' per-block cost was a fifth of
        # the compiled run at 256 rows; 2048 steps are ~50 ms, the latency of a Ctrl-C here
        n_rows = self.block_rows or 2048
        k = steps = chunk = 0
        blocks.deliver()  # the t0 row, captured before the loop
        # the block observers take each chunk's rows on their own thread while the loop (no
        # GIL held) computes the next; should one of them stop the run, the loop goes back
        # to the end of the chunk it stopped in, as if it had taken the rows right away
        pump = _BlockThread(blocks) if blocks.observers else None
        snaps: dict[int, tuple] = {}
        try:
            while k < k_end and not (pump is not None and pump.failed is not None):
                while ev_i < n_ev and events[ev_i][0] <= k:
                    _, u, slot, value = events[ev_i]
                    cc.write_event(u, core.event_names(u)[slot], value)
                    ev_i += 1
                limit = k_end
                if ev_i < n_ev and events[ev_i][0] < limit:
                    limit = events[ev_i][0]
                rows = np.empty((n_rows, ncol))
                status, r, k = cc.run_chunk(t0, h, k, limit, grid, rows)
                steps += r
                progress[0], progress[1] = steps, k
                if r:
                    block = rows[:r]
                    block.flags.writeable = False
                    if pump is None:
                        blocks.deliver(block)
                    else:
                        snaps[chunk] = cc.snapshot()
                        pump.put(chunk, block)
                        for old in [c for c in snaps if c < pump.done]:
                            del snaps[old]
                        chunk += 1
                    for ob in between:
                        ob.observe(steps, float(block[-1, 0]), None)
                if status >= FAIL_FIRST:
                    raise cc.error(status, t0 + k * h)
        finally:
            # every chunk computed reaches the observers; a stop among them is the earlier
            # cause, and so the reported one
            failed = pump.close() if pump is not None else None
            if failed is not None:
                cc.restore(snaps[failed[0]])
            cc.finish(h)
            self.algorithm.adopt_compiled(cc.counters())
            if failed is not None:
                raise failed[1]

    def _event_step(self, e: Event) -> int:
        k = (e.time_s - self.t0) / self.h
        return max(0, int(math.ceil(k - 1e-9)))


class _Tripped(Exception):
    """A block observer stopped the run (UnitError) at a row: steps = rows before it, less the t0 row."""

    def __init__(self, error: UnitError, steps: int) -> None:
        super().__init__(str(error))
        self.error, self.steps = error, steps


class _Blocks:
    """Hands the captured rows to the block observers, in order; a UnitError one of them
    raises (e.g. a divergence) is located at its row (by time): the observers after it get
    the rows before that row, the run reports the steps up to the row before it."""

    def __init__(self, core: Core, observers: list[Any]) -> None:
        self.core, self.observers = core, observers
        self.delivered = 0  # rows handed on so far (row 0 is t0)

    def deliver(self, rows: "np.ndarray | None" = None, without_last: set[int] = frozenset()) -> None:
        """Hand on the rows captured since the last call (or ``rows``, a read-only block the
        compiled loop wrote); without_last: ids of observers that get them without the last row."""
        if not self.observers:
            return
        if rows is None:
            rows = self.core.take_block()
        if rows is None:
            return
        n0 = self.delivered
        self.delivered += len(rows)
        for j, ob in enumerate(self.observers):
            try:
                if id(ob) in without_last:
                    if len(rows) > 1:
                        ob.observe_block(rows[:-1])
                    continue
                ob.observe_block(rows)
            except UnitError as exc:
                k = _row_at(rows, exc.time)
                for later in self.observers[j + 1:]:
                    if k:
                        later.observe_block(rows[:k])
                raise _Tripped(exc, max(0, n0 + k - 1)) from exc


class _BlockThread:
    """Hands blocks to :class:`_Blocks` on a second thread, in order, at most two waiting.

    put(chunk, block) queues a block; done: blocks delivered whole so far; failed: (chunk, the
    exception its delivery raised) once one did (later blocks are dropped); close() waits
    until every queued block is delivered and returns failed. While any runs, Python switches
    threads every 0.5 ms instead of 5 ms: the loop waits for the GIL after each chunk (the
    interval is the process's: counted, so runs on several threads of a sweep worker put
    the user's value back when the last ends).
    """

    _active = 0
    _switch = 0.0
    _lock = threading.Lock()

    def __init__(self, blocks: _Blocks) -> None:
        import queue

        self.blocks = blocks
        self.done = 0
        self.failed: tuple[int, BaseException] | None = None
        self._queue: Any = queue.Queue(maxsize=2)
        with _BlockThread._lock:
            if _BlockThread._active == 0:
                _BlockThread._switch = sys.getswitchinterval()
                sys.setswitchinterval(5e-4)
            _BlockThread._active += 1
        self._thread = threading.Thread(target=self._work, name="cosim-block-observers", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            chunk, block = item
            if self.failed is None:
                try:
                    self.blocks.deliver(block)
                    self.done = chunk + 1
                except BaseException as exc:  # noqa: BLE001 - handed to the master's thread
                    self.failed = (chunk, exc)

    def put(self, chunk: int, block: np.ndarray) -> None:
        self._queue.put((chunk, block))

    def close(self) -> tuple[int, BaseException] | None:
        self._queue.put(None)
        self._thread.join()
        with _BlockThread._lock:
            _BlockThread._active -= 1
            if _BlockThread._active == 0:
                sys.setswitchinterval(_BlockThread._switch)
        return self.failed


def _row_at(rows: Any, t: float | None) -> int:
    """Index of the row at time t in a block (the last row if t is not one of its times)."""
    if t is not None:
        hits = (rows[:, 0] == t).nonzero()[0]
        if len(hits):
            return int(hits[0])
    return len(rows) - 1
