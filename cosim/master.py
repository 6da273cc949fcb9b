"""The co-simulation master: a system of units, their connections, and the step loop.

Time: communication points are ``t_n = t0 + n * h`` from the integer counter n (never
accumulated); a run of ``t_end`` takes ``N = floor((t_end - t0) / h + 1e-9)`` macro steps.
All values are SI in each unit's own signs (connections convert with gain/offset).

Per macro step n: the scenario events due at step n are written to their inputs (an
event is the only writer of an input from outside, and only of an unconnected input);
the algorithm sets every connected input from extrapolated source samples (plus the
energy correction), steps the units (each in ``substeps`` equal sub-steps if asked,
inputs re-extrapolated per sub-step) and reads their outputs at t_n+1; the power ports'
residuals are updated; every observer receives the row at t_n+1.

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

import math
import time as _time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from cosim.algorithms.correction import EnergyCorrection, PowerPort, find_power_ports
from cosim.algorithms.extrapolation import extrapolation_order, mean_weights
from cosim.algorithms.stepping import Algorithm, make_algorithm
from cosim.connections import Connection, closest, split_ref, validate_connections
from cosim.errors import BadInput, CapabilityError, ConnectionError, CosimError, RunFailed, UnitError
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
    n_steps: int
    variables: dict[str, VariableInfo]  # "unit.variable" -> info
    ports: list[str]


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


class Core:
    """The master's compiled state, used by the algorithms (see cosim.algorithms.stepping)."""

    def __init__(
        self,
        system: System,
        *,
        order: int,
        substeps: Mapping[str, int],
        correction: EnergyCorrection | None,
        measure_ports: bool,
        event_targets: list[tuple[str, str]],
        feedthrough: Sequence[str] = (),
        read: Mapping[str, set[str]] | None = None,
    ) -> None:
        self.units = system.units
        self.n_units = len(self.units)
        self.unit_names = [u.name for u in self.units]
        idx = {n: i for i, n in enumerate(self.unit_names)}
        self.order = order
        vars_ = system.variables
        # outputs read each step: all, or (read given) the connected ones plus those observers need
        needed: dict[str, set[str]] | None = None
        if read is not None:
            needed = {n: set(read.get(n, ())) for n in self.unit_names}
            for c in system.connections:
                needed[c.source_unit].add(c.source_var)
        self.out_names = [
            [n for n, v in vars_[u.name].items() if v.causality == "output" and (needed is None or n in needed[u.name])]
            for u in self.units
        ]
        out_index = [{n: i for i, n in enumerate(names)} for names in self.out_names]
        # driven inputs: connected ones (set every step) and event-only ones (set when an event fires)
        self.in_names: list[list[str]] = [[] for _ in self.units]
        routes: list[list[tuple[int, int, float, float, bool, bool]]] = [[] for _ in self.units]
        self.connected_outputs: list[list[int]] = [[] for _ in self.units]
        for c in system.connections:
            tu, su = idx[c.target_unit], idx[c.source_unit]
            si = out_index[su][c.source_var]
            real = vars_[c.target_unit][c.target_var].type == "Real"
            self.in_names[tu].append(c.target_var)
            routes[tu].append((su, si, c.gain, c.offset, real, c.is_identity))
            if si not in self.connected_outputs[su]:
                self.connected_outputs[su].append(si)
        self.ev_names: list[list[str]] = [[] for _ in self.units]
        for uname, var in event_targets:
            u = idx[uname]
            if var not in self.in_names[u] and var not in self.ev_names[u]:
                self.ev_names[u].append(var)
        self.ev_slot = [{n: j for j, n in enumerate(names)} for names in self.ev_names]
        self.ev_inputs = [[_start(vars_[u.name][n]) for n in names] for u, names in zip(self.units, self.ev_names)]
        self.ev_setters: list[Any] = []
        self.routes = routes
        self.real_slots = [[j for j, r in enumerate(rs) if r[4]] for rs in routes]
        self.in_slot = [{n: j for j, n in enumerate(names)} for names in self.in_names]
        self.getters: list[Any] = []
        self.setters: list[Any] = []
        self.inputs: list[list[Any]] = []
        for u, names in zip(self.units, self.in_names):
            vi = vars_[u.name]
            self.inputs.append([_start(vi[n]) for n in names])
        self.sub = [int(substeps.get(n, 1)) for n in self.unit_names]
        self.refresh = [idx[n] for n in feedthrough if self.routes[idx[n]]]
        self._refreshed: dict[int, list[Any]] = {}
        self.keep = max(order + 1, 2)
        self.hist: list[list[list[Any]]] = [[] for _ in self.units]
        self.fresh = [False] * self.n_units
        self.n = 0
        # power ports
        self.correction = correction
        self.ports: list[PowerPort] = []
        self.port_data: list[list] = []  # per port: [a, ja, b, ib, ia, jb, gF, oF, gv, ov, sign]
        self.port_delta: list[float] = []
        self.port_delta_b: list[float] = []
        self.port_v2: list[float] = []
        self.port_sig: list[list[float]] = []
        self.port_step: list[float] = []
        self.port_total: list[float] = []
        self.unit_ports: list[list[tuple[int, int, int]]] = [[] for _ in self.units]  # (slot, port, which)
        ports: list[PowerPort] = []
        if correction is not None:
            ports = list(correction.ports) if correction.ports is not None else find_power_ports(
                system.connections, vars_, sign=correction.sign
            )
            if not ports:
                raise BadInput(
                    "energy correction: no force/velocity port found (a force connection into a unit "
                    "in N paired with a velocity connection out of it in m/s); list ports explicitly",
                    field="correction.ports",
                )
        elif measure_ports:
            ports = find_power_ports(system.connections, vars_, sign=1.0)
        for p in ports:
            self._add_port(p, system, idx, out_index)
        self.apply_correction = correction is not None and correction.apply
        self._h = 0.0

    def _add_port(self, p: PowerPort, system: System, idx: dict, out_index: list) -> None:
        fa, fvar = split_ref(p.force)
        va, vvar = split_ref(p.velocity)
        fconn = [c for c in system.connections if c.target == p.force]
        if not fconn:
            raise ConnectionError(f"power port {p.force}: no connection drives it", target=p.force)
        fc = fconn[0]
        vconn = [c for c in system.connections if c.source == p.velocity and c.target_unit == fc.source_unit]
        if fa != va or not vconn:
            raise ConnectionError(
                f"power port {p.force} / {p.velocity}: needs {p.velocity} -> an input of {fc.source_unit} "
                f"and {fc.source} -> {p.force} on the same unit",
                source=p.velocity,
                target=p.force,
            )
        vc = vconn[0]
        a, b = idx[fa], idx[fc.source_unit]
        ja = self.in_slot[a][fvar]
        ib = out_index[b][fc.source_var]
        ia = out_index[a][vvar]
        jb = self.in_slot[b][vc.target_var]
        k = len(self.ports)
        self.ports.append(p)
        self.port_data.append([a, ja, b, ib, ia, jb, fc.gain, fc.offset, vc.gain, vc.offset, p.sign])
        self.port_delta.append(0.0)
        self.port_delta_b.append(0.0)
        self.port_v2.append(0.0)
        self.port_sig.append([0.0, 0.0])
        self.port_step.append(0.0)
        self.port_total.append(0.0)
        self.unit_ports[a].append((ja, k, 0))
        if self.correction is not None and self.correction.mode == "signal":
            self.unit_ports[b].append((jb, k, 1))

    def bind_io(self) -> None:
        """Compile each unit's getter/setter (after ``setup``: an FMU needs its instance)."""
        self.getters = [_getter(u, names) for u, names in zip(self.units, self.out_names)]
        self.setters = [_setter(u, names) if names else None for u, names in zip(self.units, self.in_names)]
        self.ev_setters = [_setter(u, names) if names else None for u, names in zip(self.units, self.ev_names)]

        self.fast_ok = all(m == 1 for m in self.sub)
        self.steppers = [_stepper(u) for u in self.units]

    def compile_fast(self, seq: Sequence[int], sequential: bool):
        """A generated function (t, h) doing one macro step as straight-line code.

        seq: the units in stepping order; sequential: False for jacobi (every unit's
        inputs from the samples at t_n and before), True for gauss-seidel (a unit
        published earlier in seq is a fresh sample at t_n+1 for the later ones). Same
        arithmetic as the general path (weights from ``mean_weights`` over the whole
        step, feedthrough refresh at the end); only for a full history (n >= order),
        one sub-step per unit (``fast_ok``); power ports are updated as in end_macro_step.
        Binds the history lists.
        """
        ns: dict[str, Any] = {"_refresh": self.refresh_outputs, "_ports": self._update_ports,
                              "_D": self.port_delta, "_DB": self.port_delta_b}
        corr = {}  # (unit, slot) -> correction term, as compute_inputs adds it
        if self.apply_correction:
            for u in range(self.n_units):
                for j, k, which in self.unit_ports[u]:
                    corr[(u, j)] = f"_DB[{k}]" if which else f"_D[{k}]"
        lines = ["def fast(t, h):"]
        done: set[int] = set()
        order = self.order
        for u in range(self.n_units):
            ns[f"H{u}"] = self.hist[u]
            ns[f"V{u}"] = self.inputs[u]
            ns[f"S{u}"] = self.setters[u]
            ns[f"T{u}"] = self.steppers[u]
            ns[f"G{u}"] = self.getters[u]

        def publish(u: int) -> None:
            lines.append(f"    H{u}.insert(0, G{u}())")
            lines.append(f"    del H{u}[{self.keep}:]")

        for u in seq:
            for j, (src, i, g, o, real, ident) in enumerate(self.routes[u]):
                fresh = sequential and src in done
                if order == 0 or not real:
                    x = f"H{src}[0][{i}]"
                else:
                    w = mean_weights(order + 1, fresh)
                    x = " + ".join(f"{wq!r} * H{src}[{q}][{i}]" for q, wq in enumerate(w))
                val = x if ident else f"{g!r} * ({x}) + {o!r}"
                if (u, j) in corr:
                    val = f"({val}) + {corr[(u, j)]}"
                lines.append(f"    V{u}[{j}] = {val}")
            if self.routes[u]:
                lines.append(f"    S{u}(V{u})")
            lines.append(f"    T{u}(t, h)")
            if sequential:
                publish(u)
                done.add(u)
        if not sequential:
            for u in seq:
                publish(u)
        if self.refresh:
            lines.append("    _refresh([" + ", ".join(f"H{u}[0]" for u in range(self.n_units)) + "])")
            for u in self.refresh:
                lines.append(f"    H{u}[0] = _R[{u}]")
            ns["_R"] = self._refreshed
        if self.ports:
            lines.append("    _ports()")
        exec(compile("\n".join(lines), "<cosim.master fast step>", "exec"), ns)  # noqa: S102 - generated from our own tables
        return ns["fast"]

    # --- used by the algorithms ---------------------------------------------------------
    def compute_inputs(self, u: int, a: float = 0.0, b: float = 1.0) -> list[Any]:
        """Set ``inputs[u]``'s connected slots from the sources' samples over [a, b] of the step."""
        vals = self.inputs[u]
        hist, fresh, order = self.hist, self.fresh, self.order
        for j, (s, i, g, o, real, ident) in enumerate(self.routes[u]):
            hs = hist[s]
            if order == 0 or not real:
                x = hs[0][i]
            else:
                w = mean_weights(min(len(hs), order + 1), fresh[s], a, b)
                x = 0.0
                for q, wq in enumerate(w):
                    x += wq * hs[q][i]
            vals[j] = x if ident else g * x + o
        self._add_correction(u, vals)
        return vals

    def held_inputs(self, u: int, outs: Sequence[Sequence[Any]], *, correction: bool = False) -> list[Any]:
        """Unit u's inputs (a new list) with the connected slots at the sources' values in
        ``outs`` (one output list per unit), plus the energy correction if asked."""
        vals = list(self.inputs[u])
        for j, (s, i, g, o, real, ident) in enumerate(self.routes[u]):
            x = outs[s][i]
            vals[j] = x if ident else g * x + o
        if correction:
            self._add_correction(u, vals)
        return vals

    def _add_correction(self, u: int, vals: list[Any]) -> None:
        if self.apply_correction:
            for j, k, which in self.unit_ports[u]:
                vals[j] += self.port_delta_b[k] if which else self.port_delta[k]

    def advance(self, u: int, t: float, h: float) -> None:
        """Set unit u's inputs and step it over [t, t + h] (in ``sub[u]`` sub-steps)."""
        m = self.sub[u]
        step = self.steppers[u]
        setter = self.setters[u]
        if m == 1:
            if setter is not None:
                setter(self.compute_inputs(u))
            step(t, h)
            return
        hs = h / m
        if setter is not None and self.order == 1:
            # linear: the mean over a sub-step is the line's value at its middle; two
            # evaluations per macro step instead of one per sub-step (Booleans, integers
            # and uncorrected slots are not interpolated)
            p1 = list(self.compute_inputs(u, 0.0, 0.5))
            p3 = self.compute_inputs(u, 0.5, 1.0)
            vals = list(p3)
            real = self.real_slots[u]
            slope = [2.0 * (p3[j] - p1[j]) for j in real]
            for k in range(m):
                w = (k + 0.5) / m - 0.25
                for j, d in zip(real, slope):
                    vals[j] = p1[j] + w * d
                setter(vals)
                step(t + k * hs, hs)
            self.inputs[u][:] = vals
            return
        for k in range(m):
            if setter is not None and (k == 0 or self.order > 0):
                setter(self.compute_inputs(u, k / m, (k + 1) / m))
            step(t + k * hs, hs)

    def read(self, u: int) -> list[Any]:
        return self.getters[u]()

    def publish(self, u: int, y: list[Any]) -> None:
        """Make y the sample of unit u at t_n+1 (fresh for the rest of this macro step)."""
        hs = self.hist[u]
        hs.insert(0, y)
        del hs[self.keep :]
        self.fresh[u] = True

    def push_iterate(self, u: int, y: list[Any]) -> None:
        """Replace unit u's sample at t_n+1 by a new iterate."""
        self.hist[u][0] = y

    def free_state(self, u: int, token: object) -> None:
        free = getattr(self.units[u], "free_state", None)
        if free is not None:
            free(token)

    def refresh_outputs(self, outs: list[list[Any]]) -> None:
        """Re-read the feedthrough units' outputs with their inputs at the values the
        sources have in ``outs`` (outputs at t_n+1, one list per unit; updated in place)."""
        for u in self.refresh:
            self.setters[u](self.held_inputs(u, outs))
            outs[u] = self._refreshed[u] = self.read(u)

    def end_macro_step(self) -> None:
        fresh = self.fresh
        if self.refresh:
            self.refresh_outputs([hs[0] for hs in self.hist])
            for u in self.refresh:
                self.hist[u][0] = self._refreshed[u]
        for u in range(self.n_units):
            fresh[u] = False
        if self.ports:
            self._update_ports()

    def _update_ports(self) -> None:
        h = self._h
        hist, inputs = self.hist, self.inputs
        corr = self.correction
        apply = self.apply_correction
        for k, (a, ja, b, ib, ia, jb, gf, of, gv, ov, sign) in enumerate(self.port_data):
            ha, hb = hist[a], hist[b]
            v_new, v_old = ha[0][ia], ha[1][ia]
            f_new = gf * hb[0][ib] + of
            f_old = gf * hb[1][ib] + of
            f_used = inputs[a][ja]
            v_used = (inputs[b][jb] - ov) / gv
            r = sign * h * (f_used * 0.5 * (v_old + v_new) - v_used * 0.5 * (f_old + f_new))
            self.port_step[k] = r
            total = self.port_total[k] + r
            self.port_total[k] = total
            if not apply:
                continue
            if corr.mode == "power":
                ms = self.port_v2[k] = self.port_v2[k] + corr.smoothing * (v_new * v_new - self.port_v2[k])
                vf2 = max(corr.velocity_floor_m_per_s ** 2, corr.relative_floor ** 2 * ms)
                self.port_delta[k] = -corr.gain * sign * total * v_new / (h * (v_new * v_new + vf2))
            else:
                # signal mode: the impulse and displacement the held inputs missed
                df = self.port_sig[k][0] + h * (0.5 * (f_old + f_new) - f_used)
                dv = self.port_sig[k][1] + h * (0.5 * (v_old + v_new) - v_used)
                self.port_sig[k] = [df, dv]
                self.port_delta[k] = corr.gain * df / h
                self.port_delta_b[k] = corr.gain * dv / h * gv

    def start(self, h: float, passes: int = 3) -> None:
        """Initial exchange at t0: outputs -> inputs -> outputs, ``passes`` times (outputs
        with direct feedthrough then see their inputs' start values from the connections)."""
        self._h = h
        save = self.apply_correction
        self.apply_correction = False
        for _ in range(passes):
            for u in range(self.n_units):
                self.hist[u][:] = [self.read(u)]
            for u in range(self.n_units):
                if self.routes[u]:
                    self.setters[u](self.compute_inputs(u))
        for u in range(self.n_units):
            self.hist[u][:] = [self.read(u)]
        self.apply_correction = save

    def row(self, t: float) -> list[Any]:
        r = [t]
        for u in range(self.n_units):
            r.extend(self.hist[u][0])
        for vals in self.inputs:
            r.extend(vals)
        for vals in self.ev_inputs:
            r.extend(vals)
        for k in range(len(self.ports)):
            r.append(self.port_step[k])
            r.append(self.port_total[k])
        return r

    def columns(self) -> list[str]:
        cols = ["time"]
        for name, outs in zip(self.unit_names, self.out_names):
            cols.extend(f"{name}.{v}" for v in outs)
        for name, ins in zip(self.unit_names, self.in_names):
            cols.extend(f"{name}.{v}" for v in ins)
        for name, ins in zip(self.unit_names, self.ev_names):
            cols.extend(f"{name}.{v}" for v in ins)
        for p in self.ports:
            cols.append(f"energy[{p.name}].step_J")
            cols.append(f"energy[{p.name}].total_J")
        return cols


def _start(v: VariableInfo) -> Any:
    if v.start is not None:
        return v.start
    return {"Real": 0.0, "Integer": 0, "Boolean": False}.get(v.type, 0.0)


def _getter(unit: Unit, names: list[str]):
    make = getattr(unit, "make_getter", None)
    if make is not None:
        return make(names)
    get = unit.get
    return lambda: get(names)


def _stepper(unit: Unit):
    make = getattr(unit, "make_stepper", None)
    return make() if make is not None else unit.step


def _setter(unit: Unit, names: list[str]):
    make = getattr(unit, "make_setter", None)
    if make is not None:
        return make(names)
    set_ = unit.set
    return lambda values: set_(dict(zip(names, values)))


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
    (FMUUnit reads it from ModelStructure; pythonfmu FMUs always say True).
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
        loop0 = loop1 = cpu0 = cpu1 = None
        core: Core | None = None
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
            )
            observers = self.observers
            for ob in observers:
                ob.start(info)
            if observers:
                row0 = core.row(t0)
                for ob in observers:
                    ob.observe(0, t0, row0)
            events = [(self._event_step(e), core.unit_names.index(e.unit), e) for e in self.events]
            ev_i, n_ev = 0, len(events)
            do_step = self.algorithm.do_step
            fast = None
            compile_at = core.order if core.fast_ok else -1
            compile_fast = getattr(self.algorithm, "compile", None)
            ev_inputs, ev_slot, ev_setters = core.ev_inputs, core.ev_slot, core.ev_setters
            loop0, cpu0 = _time.perf_counter(), _time.process_time()
            for n in range(n_total):
                t = t0 + n * h
                if n == compile_at and compile_fast is not None:
                    fast = compile_fast(core)
                while ev_i < n_ev and events[ev_i][0] <= n:
                    _, u, e = events[ev_i]
                    ev_inputs[u][ev_slot[u][e.variable]] = e.value
                    ev_setters[u](ev_inputs[u])
                    ev_i += 1
                if fast is not None:
                    fast(t, h)
                else:
                    do_step(core, n, t, h)
                if observers:
                    t1 = t0 + (n + 1) * h
                    row = core.row(t1)
                    for ob in observers:
                        ob.observe(n + 1, t1, row)
            n = n_total
            loop1, cpu1 = _time.perf_counter(), _time.process_time()
        except UnitError as exc:
            status, message, error = "stopped", str(exc), exc
        except KeyboardInterrupt as exc:
            status, message, error = "interrupted", "interrupted by the user", exc
        except CosimError as exc:
            status, message, error = "failed", str(exc), exc
        except Exception as exc:  # noqa: BLE001 - a unit's own failure must still leave the partial results
            status, message, error = "failed", f"{type(exc).__name__}: {exc}", exc
        result = RunResult(
            status=status,
            steps=n,
            start_time_s=t0,
            end_time_s=t0 + n * h,
            macro_step_s=h,
            wall_time_s=_time.perf_counter() - wall0,
            message=message,
            error=error,
            algorithm=self.algorithm.describe(),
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

    def _event_step(self, e: Event) -> int:
        k = (e.time_s - self.t0) / self.h
        return max(0, int(math.ceil(k - 1e-9)))
