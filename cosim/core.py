"""The master's compiled system state and the narrow interface the algorithms step it through.

:class:`Core` is built by :class:`cosim.master.Master` at the start of a run from a
:class:`cosim.master.System`: the outputs read each step, the connected inputs of every
unit as :class:`Route` records, the event-written inputs, the sample history the
extrapolation draws on and the power ports (:class:`PortWiring`). Units are addressed by
their index ``u`` (the order of ``System.units``); a unit's outputs and inputs by slot
(the order of :meth:`Core.output_names` / :meth:`Core.input_names`). Values are SI in
each unit's own signs; times in s.

What an algorithm may use (everything else is the master's):

* topology, read only: ``n_units``, ``unit_names``, ``units`` (capabilities only:
  ``accepts_input_law``, ``set_input_law``, ``applied_inputs``, ``step_granule_s``),
  :meth:`input_names`, :meth:`output_names`, :meth:`routes`, :meth:`connected_outputs`,
  :meth:`substeps`, ``order`` (extrapolation order), ``has_feedthrough``;
* samples: :meth:`sample` (the outputs published at t_n, k = 0, and before),
  :meth:`n_samples`;
* stepping: :meth:`advance` (inputs from the extrapolated samples, then step, in
  sub-steps), :meth:`advance_assuming` (the same with one unit's sample at t_n+1 taken
  as given), :meth:`set_inputs` / :meth:`step` (explicit inputs, plain step),
  :meth:`record_inputs` (the inputs a unit applied, for observers and power ports),
  :meth:`inputs_from` (a unit's inputs for given source outputs), :meth:`read`;
* the macro step's result: :meth:`publish` (the sample at t_n+1), :meth:`push_iterate`
  (replace it), :meth:`refresh_outputs` (feedthrough units re-read),
  :meth:`end_macro_step` (once per macro step, last; a variable-step algorithm gives the
  step it took), :meth:`refreshes` (a feedthrough unit), :meth:`port_residuals` (each power
  port's energy residual and the energy it carried over a step about to be published, J);
* ``port_residuals_each_step``: set it True in ``bind`` to have the power ports' residuals
  (``energy[...]`` columns) computed at every macro step; otherwise, when nothing reads
  them during the run (no correction applied, no per-row observer, fixed step), the master
  computes them per block of rows from the recorded columns, with the same arithmetic;
* ``tick_s``: the master's macro step (a variable-step algorithm's base tick, s);
* rollback: :meth:`save_state`, :meth:`restore_state`, :meth:`free_state`;
* speed: :meth:`compile_fast` (a generated jacobi / gauss-seidel step).

Inputs are extrapolated as the mean over the coming (sub-)step of the polynomial through
the last 1/2/3 samples (cosim.algorithms.extrapolation); Integer and Boolean inputs are
copied from the newest sample.

Feedthrough refresh, skipped where it cannot change anything: a unit whose inputs were all
computed, over the step just taken, from samples its sources had already published at
t_n+1 (constant extrapolation, no energy correction on its inputs: gauss-seidel's later
units) was stepped on exactly the values the refresh would set, by the same arithmetic,
so setting them again and re-reading its outputs gives the same bits; ``end_macro_step``
and the generated step leave such a unit alone (``skip_redundant_refresh``).

Rows for the observers (the master's part): :meth:`row` builds one row as a list;
:meth:`make_capture` gives a generated ``capture(t)`` that packs the row into bytes,
and :meth:`take_block` turns the captured rows into one float64 array (columns
:meth:`columns`; Integer and Boolean values as exact floats), filling the port columns
when they are computed per block.
"""
from __future__ import annotations

import operator
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from cosim.algorithms.correction import EnergyCorrection, PowerPort, find_power_ports
from cosim.algorithms.extrapolation import mean_weights
from cosim.connections import split_ref
from cosim.errors import BadInput, ConnectionError
from cosim.units.base import Unit, VariableInfo

if TYPE_CHECKING:
    from cosim.master import System

__all__ = ["Core", "Route", "PortWiring"]


class Route(NamedTuple):
    """One connected input slot of a unit: ``input = gain * output + offset``.

    source: index of the unit driving it; output: slot in that unit's read outputs;
    gain, offset: the connection's (target unit per source unit, target unit);
    real: the input is Real (extrapolated) rather than Integer/Boolean (copied);
    identity: gain 1 and offset 0 (copied without arithmetic).
    """

    source: int
    output: int
    gain: float
    offset: float
    real: bool
    identity: bool


class PortWiring(NamedTuple):
    """A power port in slots: the force into unit ``a`` and the velocity out of it.

    a: the unit receiving the force; force_slot: its input slot; b: the unit producing
    the force; force_output: b's output slot; velocity_output: a's output slot of the
    velocity; velocity_slot: b's input slot it drives; force_gain/offset,
    velocity_gain/offset: the two connections'; sign: the port's power sign.
    """

    a: int
    force_slot: int
    b: int
    force_output: int
    velocity_output: int
    velocity_slot: int
    force_gain: float
    force_offset: float
    velocity_gain: float
    velocity_offset: float
    sign: float


class Core:
    """The compiled system: read outputs, routed inputs, history, ports (module docstring)."""

    # class-wide switch of the redundant-refresh skip (tests compare against the full refresh)
    skip_redundant_refresh = True

    def __init__(
        self,
        system: "System",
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
        # Real outputs first, then Integer, then Boolean (each in the unit's order): an FMU
        # reads each type in one call and hands the values on without reordering them
        rank = {"Real": 0, "Integer": 1, "Boolean": 2}
        self._out_names = [
            sorted((n for n, v in vars_[u.name].items()
                    if v.causality == "output" and (needed is None or n in needed[u.name])),
                   key=lambda n, vs=vars_[u.name]: rank.get(vs[n].type, 3))
            for u in self.units
        ]
        out_index = [{n: i for i, n in enumerate(names)} for names in self._out_names]
        # driven inputs: connected ones (set every step) and event-only ones (set when an event fires)
        self._in_names: list[list[str]] = [[] for _ in self.units]
        routes: list[list[Route]] = [[] for _ in self.units]
        self._connected_outputs: list[list[int]] = [[] for _ in self.units]
        for c in system.connections:
            tu, su = idx[c.target_unit], idx[c.source_unit]
            si = out_index[su][c.source_var]
            real = vars_[c.target_unit][c.target_var].type == "Real"
            self._in_names[tu].append(c.target_var)
            routes[tu].append(Route(su, si, c.gain, c.offset, real, c.is_identity))
            if si not in self._connected_outputs[su]:
                self._connected_outputs[su].append(si)
        self._routes: list[tuple[Route, ...]] = [tuple(rs) for rs in routes]
        self._ev_names: list[list[str]] = [[] for _ in self.units]
        for uname, var in event_targets:
            u = idx[uname]
            if var not in self._in_names[u] and var not in self._ev_names[u]:
                self._ev_names[u].append(var)
        self._ev_slot = [{n: j for j, n in enumerate(names)} for names in self._ev_names]
        self._ev_inputs = [[_start(vars_[u.name][n]) for n in names] for u, names in zip(self.units, self._ev_names)]
        self._ev_setters: list[Any] = []
        self._real_slots = [[j for j, r in enumerate(rs) if r.real] for rs in self._routes]
        self._in_slot = [{n: j for j, n in enumerate(names)} for names in self._in_names]
        self._getters: list[Any] = []
        self._setters: list[Any] = []
        self._steppers: list[Any] = []
        self._inputs: list[list[Any]] = [[_start(vars_[u.name][n]) for n in names]
                                         for u, names in zip(self.units, self._in_names)]
        self._sub = [int(substeps.get(n, 1)) for n in self.unit_names]
        self._refresh = [idx[n] for n in feedthrough if self._routes[idx[n]]]
        self.has_feedthrough = bool(self._refresh)
        self._refreshed: dict[int, list[Any]] = {}
        # which units drive which: a unit's inputs are "at t_n+1" (refresh redundant) while
        # every source it computed them from stays as published
        self._sources = [sorted({r.source for r in rs}) for rs in self._routes]
        self._dependents = [[u for u in range(self.n_units) if s in self._sources[u]] for s in range(self.n_units)]
        self._at_end = [False] * self.n_units
        self._keep = max(order + 1, 2)
        self._hist: list[list[list[Any]]] = [[] for _ in self.units]
        self._fresh = [False] * self.n_units
        self.fast_ok = False
        # power ports
        self.correction = correction
        self.ports: list[PowerPort] = []
        self._wiring: list[PortWiring] = []
        self._port_delta: list[float] = []
        self._port_delta_b: list[float] = []
        self._port_v2: list[float] = []
        self._port_sig: list[list[float]] = []
        self._port_step: list[float] = []
        self._port_total: list[float] = []
        self._unit_ports: list[list[tuple[int, int, int]]] = [[] for _ in self.units]  # (slot, port, which)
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
        self._apply_correction = correction is not None and correction.apply
        self._h = 0.0
        self.port_residuals_each_step = False
        self._defer_ports = False
        self._cap: dict[str, Any] | None = None
        self.tick_s = 0.0

    def _add_port(self, p: PowerPort, system: "System", idx: dict, out_index: list) -> None:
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
        w = PortWiring(a, self._in_slot[a][fvar], b, out_index[b][fc.source_var], out_index[a][vvar],
                       self._in_slot[b][vc.target_var], fc.gain, fc.offset, vc.gain, vc.offset, p.sign)
        k = len(self.ports)
        self.ports.append(p)
        self._wiring.append(w)
        self._port_delta.append(0.0)
        self._port_delta_b.append(0.0)
        self._port_v2.append(0.0)
        self._port_sig.append([0.0, 0.0])
        self._port_step.append(0.0)
        self._port_total.append(0.0)
        self._unit_ports[a].append((w.force_slot, k, 0))
        if self.correction is not None and self.correction.mode == "signal":
            self._unit_ports[b].append((w.velocity_slot, k, 1))

    # ---------------------------------------------------------------- the master's part
    def bind_io(self) -> None:
        """Compile each unit's getter/setter/stepper (after ``setup``: an FMU needs its instance)."""
        self._getters = [_getter(u, names) for u, names in zip(self.units, self._out_names)]
        self._setters = [_setter(u, names) if names else None for u, names in zip(self.units, self._in_names)]
        self._ev_setters = [_setter(u, names) if names else None for u, names in zip(self.units, self._ev_names)]
        self.fast_ok = all(m == 1 for m in self._sub)
        self._steppers = [_stepper(u) for u in self.units]

    # the master's compiled loop (cosim.algorithms.compiled) reads the topology through these
    @property
    def correction_applied(self) -> bool:
        """Whether an energy correction changes the inputs (not only measured)."""
        return self._apply_correction

    def event_names(self, u: int) -> list[str]:
        """Unit u's event-written inputs (not connected), in their column order."""
        return list(self._ev_names[u])

    def port_wiring(self) -> list[PortWiring]:
        """The power ports in slots (the order of ``ports`` and of the energy columns)."""
        return list(self._wiring)

    def port_energies(self) -> tuple[list[float], list[float]]:
        """Each port's last step residual and running total (J)."""
        return list(self._port_step), list(self._port_total)

    def event_slot(self, u: int, variable: str) -> int:
        """Slot of an event-written input of unit u (for :meth:`write_event`)."""
        return self._ev_slot[u][variable]

    def write_event(self, u: int, slot: int, value: Any) -> None:
        """Write an event's value into unit u's event-written input ``slot`` (and the unit)."""
        vals = self._ev_inputs[u]
        vals[slot] = value
        self._ev_setters[u](vals)

    def start(self, h: float, passes: int = 3) -> None:
        """Initial exchange at t0: outputs -> inputs -> outputs, ``passes`` times (outputs
        with direct feedthrough then see their inputs' start values from the connections)."""
        self._h = self.tick_s = h
        save = self._apply_correction
        self._apply_correction = False
        for _ in range(passes):
            for u in range(self.n_units):
                self._hist[u][:] = [self.read(u)]
            for u in range(self.n_units):
                if self._routes[u]:
                    self._setters[u](self.compute_inputs(u))
        for u in range(self.n_units):
            self._hist[u][:] = [self.read(u)]
        self._apply_correction = save
        self._at_end = [False] * self.n_units

    def row(self, t: float) -> list[Any]:
        """The observers' row at time t (see :meth:`columns`)."""
        r = [t]
        for u in range(self.n_units):
            r.extend(self._hist[u][0])
        for vals in self._inputs:
            r.extend(vals)
        for vals in self._ev_inputs:
            r.extend(vals)
        for k in range(len(self.ports)):
            r.append(self._port_step[k])
            r.append(self._port_total[k])
        return r

    def make_capture(self, *, defer_ports: bool):
        """A generated ``capture(t)`` keeping the row at time t (s) for :meth:`take_block`.

        The row is packed at once into bytes (C doubles: one struct call per step, half
        the cost of converting Python lists to an array later), in the order of
        :meth:`columns`. defer_ports: compute the port columns per block in
        :meth:`take_block` instead of per step (only when no correction is applied and
        nothing reads them during the run).
        """
        import struct

        defer = bool(defer_ports and self.ports and not self._apply_correction and not self.port_residuals_each_step)
        self._defer_ports = defer
        parts = ["t"]
        ns: dict[str, Any] = {"EV": self._ev_inputs}
        for u in range(self.n_units):
            if self._out_names[u]:
                ns[f"H{u}"] = self._hist[u]
                parts.append(f"*H{u}[0]")
        for u in range(self.n_units):
            if self._in_names[u]:
                ns[f"V{u}"] = self._inputs[u]
                parts.append(f"*V{u}")
        for u in range(self.n_units):
            if self._ev_names[u]:
                parts.append(f"*EV[{u}]")
        ncol = len(self.columns())
        width = ncol - (2 * len(self.ports) if defer else 0)
        if self.ports and not defer:
            ns.update(S=self._port_step, Q=self._port_total)
            parts += [f"{x}[{k}]" for k in range(len(self.ports)) for x in ("S", "Q")]
        rows: list[bytes] = []
        self._cap = {"rows": rows, "width": width, "ncol": ncol, "prev": None,
                     "port_columns": self._port_columns() if defer else []}
        ns.update(A=rows.append, P=struct.Struct(f"<{width}d").pack)
        src = f"def capture(t):\n    A(P({', '.join(parts)}))"
        exec(compile(src, "<cosim.core capture>", "exec"), ns)  # noqa: S102 - generated from our own tables
        return ns["capture"]

    def take_block(self) -> "np.ndarray | None":
        """The rows captured since the last call as one read-only float64 array (rows x
        :meth:`columns`), or None if there are none; clears the capture."""
        cap = self._cap
        if cap is None or not cap["rows"]:
            return None
        rows = cap["rows"]
        k, width, ncol = len(rows), cap["width"], cap["ncol"]
        packed = np.frombuffer(b"".join(rows), dtype=np.float64).reshape(k, width)
        rows.clear()
        if width == ncol:
            arr = packed  # read-only already: a view of the bytes
        else:
            arr = np.empty((k, ncol), dtype=np.float64)
            arr[:, :width] = packed
            self._block_ports(arr, width)
        arr.flags.writeable = False
        return arr

    def _port_columns(self) -> list[tuple[int, int, int, int]]:
        """Per port: columns of a's velocity output, b's force output, a's force input, b's velocity input."""
        out0 = [1 + sum(len(x) for x in self._out_names[:u]) for u in range(self.n_units)]
        n_out = sum(len(x) for x in self._out_names)
        in0 = [1 + n_out + sum(len(x) for x in self._in_names[:u]) for u in range(self.n_units)]
        return [(out0[a] + ia, out0[b] + ib, in0[a] + ja, in0[b] + jb)
                for (a, ja, b, ib, ia, jb, *_rest) in self._wiring]

    def _block_ports(self, arr: "np.ndarray", c: int) -> None:
        """The port columns of a block from its own columns: _update_ports' arithmetic, elementwise
        (all ports at once) and in the same order (running totals accumulated sequentially down
        the rows), so the same bits."""
        cap = self._cap
        h = self._h
        prev = cap["prev"]
        cv, cf, cfu, cvu = (list(x) for x in zip(*cap["port_columns"]))
        w = self._wiring
        gf, of = np.array([x.force_gain for x in w]), np.array([x.force_offset for x in w])
        gv, ov = np.array([x.velocity_gain for x in w]), np.array([x.velocity_offset for x in w])
        sign = np.array([x.sign for x in w])
        v_new = arr[:, cv]
        f_new = gf * arr[:, cf] + of
        if prev is None:  # the first row (t0): nothing stepped yet
            v_prev = f_prev = np.full(len(w), np.nan)
        else:
            v_prev, f_prev = prev[cv], gf * prev[cf] + of
        v_old = np.vstack((v_prev, v_new[:-1]))
        f_old = np.vstack((f_prev, f_new[:-1]))
        f_used = arr[:, cfu]
        v_used = (arr[:, cvu] - ov) / gv
        with np.errstate(all="ignore"):  # a diverging run: inf and NaN as the per-step floats give them
            r = sign * h * (f_used * 0.5 * (v_old + v_new) - v_used * 0.5 * (f_old + f_new))
        if prev is None:
            r[0] = 0.0
        total = np.cumsum(np.vstack((np.array(self._port_total), r)), axis=0)[1:]
        n = len(w)
        arr[:, c:c + 2 * n:2] = r
        arr[:, c + 1:c + 2 * n:2] = total
        self._port_step[:] = r[-1].tolist()
        self._port_total[:] = total[-1].tolist()
        cap["prev"] = arr[-1].copy()

    def columns(self) -> list[str]:
        """time, read outputs, connected inputs, event-written inputs, port energies."""
        cols = ["time"]
        for name, outs in zip(self.unit_names, self._out_names):
            cols.extend(f"{name}.{v}" for v in outs)
        for name, ins in zip(self.unit_names, self._in_names):
            cols.extend(f"{name}.{v}" for v in ins)
        for name, ins in zip(self.unit_names, self._ev_names):
            cols.extend(f"{name}.{v}" for v in ins)
        for p in self.ports:
            cols.append(f"energy[{p.name}].step_J")
            cols.append(f"energy[{p.name}].total_J")
        return cols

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
        ns: dict[str, Any] = {"_ports": self._update_ports,
                              "_D": self._port_delta, "_DB": self._port_delta_b}
        corr = {}  # (unit, slot) -> correction term, as compute_inputs adds it
        if self._apply_correction:
            for u in range(self.n_units):
                for j, k, which in self._unit_ports[u]:
                    corr[(u, j)] = f"_DB[{k}]" if which else f"_D[{k}]"
        lines = ["def fast(t, h):"]
        done: set[int] = set()
        order = self.order
        for u in range(self.n_units):
            ns[f"H{u}"] = self._hist[u]
            ns[f"V{u}"] = self._inputs[u]
            ns[f"S{u}"] = self._setters[u]
            ns[f"T{u}"] = self._steppers[u]
            ns[f"G{u}"] = self._getters[u]

        def publish(u: int) -> None:
            lines.append(f"    H{u}.insert(0, G{u}())")
            lines.append(f"    del H{u}[{self._keep}:]")

        for u in seq:
            plain: dict[int, list[tuple[int, int]]] = {}  # source -> (slot, output) copied as they are
            for j, (src, i, g, o, real, ident) in enumerate(self._routes[u]):
                fresh = sequential and src in done
                if (order == 0 or not real) and ident and (u, j) not in corr:
                    plain.setdefault(src, []).append((j, i))
                    continue
                if order == 0 or not real:
                    x = f"H{src}[0][{i}]"
                else:
                    w = mean_weights(order + 1, fresh)
                    x = " + ".join(f"{wq!r} * H{src}[{q}][{i}]" for q, wq in enumerate(w))
                val = x if ident else f"{g!r} * ({x}) + {o!r}"
                if (u, j) in corr:
                    val = f"({val}) + {corr[(u, j)]}"
                lines.append(f"    V{u}[{j}] = {val}")
            for src, pairs in plain.items():
                # one C-level pick per source instead of an index and a store per slot
                slots, outs = [j for j, _ in pairs], [i for _, i in pairs]
                lo = slots[0]
                if slots == list(range(lo, lo + len(slots))) and len(outs) > 1:
                    ns[f"K{u}_{src}"] = operator.itemgetter(*outs)
                    lines.append(f"    V{u}[{lo}:{lo + len(slots)}] = K{u}_{src}(H{src}[0])")
                else:
                    lines += [f"    V{u}[{j}] = H{src}[0][{i}]" for j, i in pairs]
            if self._routes[u]:
                lines.append(f"    S{u}(V{u})")
            lines.append(f"    T{u}(t, h)")
            if sequential:
                publish(u)
                done.add(u)
        if not sequential:
            for u in seq:
                publish(u)
        # gauss-seidel, constant extrapolation: a unit all of whose sources stepped before it,
        # without correction terms, already stepped on the refreshed values (module docstring)
        seq = list(seq)
        before = {u: set(seq[:k]) for k, u in enumerate(seq)}
        todo = [u for u in self._refresh if not (
            self.skip_redundant_refresh and sequential and order == 0 and set(self._sources[u]) <= before[u]
            and not any((u, j) in corr for j in range(len(self._routes[u]))))]
        if todo:
            ns["_refresh_units"] = self._refresh_units
            lines.append(f"    _refresh_units({todo!r}, [" + ", ".join(f"H{u}[0]" for u in range(self.n_units)) + "])")
            for u in todo:
                lines.append(f"    H{u}[0] = _R[{u}]")
            ns["_R"] = self._refreshed
        if self.ports and not self._defer_ports:
            lines.append("    _ports()")
        exec(compile("\n".join(lines), "<cosim.core fast step>", "exec"), ns)  # noqa: S102 - generated from our own tables
        return ns["fast"]

    # ---------------------------------------------------------------- topology (algorithms)
    def input_names(self, u: int) -> list[str]:
        """Unit u's connected inputs, in slot order (a copy)."""
        return list(self._in_names[u])

    def output_names(self, u: int) -> list[str]:
        """Unit u's read outputs, in slot order (a copy)."""
        return list(self._out_names[u])

    def routes(self, u: int) -> tuple[Route, ...]:
        """Unit u's connected inputs as routes, in slot order."""
        return self._routes[u]

    def connected_outputs(self, u: int) -> list[int]:
        """Slots of unit u's outputs that drive some input."""
        return self._connected_outputs[u]

    def substeps(self, u: int) -> int:
        """Sub-steps unit u takes per macro step."""
        return self._sub[u]

    # ---------------------------------------------------------------- samples
    def sample(self, u: int, k: int = 0) -> list[Any]:
        """Unit u's outputs k samples back (k = 0: the newest published, at t_n); do not modify."""
        return self._hist[u][k]

    def n_samples(self, u: int) -> int:
        """How many samples of unit u the history holds (1 .. order + 1, at least 2 kept)."""
        return len(self._hist[u])

    # ---------------------------------------------------------------- stepping (algorithms)
    def compute_inputs(self, u: int, a: float = 0.0, b: float = 1.0) -> list[Any]:
        """Set unit u's connected input slots from the sources' samples averaged over [a, b]
        of the step (fractions) and return them (the core's list: copy before keeping)."""
        vals = self._inputs[u]
        hist, fresh, order = self._hist, self._fresh, self.order
        for j, (s, i, g, o, real, ident) in enumerate(self._routes[u]):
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
        # constant extrapolation from sources all published at t_n+1: these are the values
        # a feedthrough refresh would set (module docstring)
        self._at_end[u] = order == 0 and all(fresh[s] for s in self._sources[u]) and not (
            self._apply_correction and self._unit_ports[u])
        return vals

    def inputs_from(self, u: int, outs: Sequence[Sequence[Any]], *, correction: bool = False) -> list[Any]:
        """Unit u's inputs (a new list) with the connected slots at the sources' values in
        ``outs`` (one output list per unit), plus the energy correction if asked."""
        vals = list(self._inputs[u])
        for j, (s, i, g, o, real, ident) in enumerate(self._routes[u]):
            x = outs[s][i]
            vals[j] = x if ident else g * x + o
        if correction:
            self._add_correction(u, vals)
        return vals

    def _add_correction(self, u: int, vals: list[Any]) -> None:
        if self._apply_correction:
            for j, k, which in self._unit_ports[u]:
                vals[j] += self._port_delta_b[k] if which else self._port_delta[k]

    def set_inputs(self, u: int, values: Sequence[Any]) -> None:
        """Write ``values`` (slot order) to unit u's connected inputs and record them as used."""
        self._inputs[u][:] = values
        self._at_end[u] = False
        setter = self._setters[u]
        if setter is not None:
            setter(values)

    def record_inputs(self, u: int, values: Sequence[Any]) -> None:
        """Record ``values`` as the inputs unit u applied over the step (observers, ports) without
        writing them to the unit (e.g. the mean of an input law)."""
        self._inputs[u][:] = values
        self._at_end[u] = False

    def step(self, u: int, t: float, h: float) -> None:
        """Step unit u over [t, t + h] on the inputs it holds."""
        self._steppers[u](t, h)

    def advance(self, u: int, t: float, h: float) -> None:
        """Set unit u's inputs from the extrapolated samples and step it over [t, t + h]
        (in its sub-steps, inputs re-extrapolated per sub-step)."""
        m = self._sub[u]
        step = self._steppers[u]
        setter = self._setters[u]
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
            real = self._real_slots[u]
            slope = [2.0 * (p3[j] - p1[j]) for j in real]
            for k in range(m):
                w = (k + 0.5) / m - 0.25
                for j, d in zip(real, slope):
                    vals[j] = p1[j] + w * d
                setter(vals)
                step(t + k * hs, hs)
            self._inputs[u][:] = vals
            return
        for k in range(m):
            if setter is not None and (k == 0 or self.order > 0):
                setter(self.compute_inputs(u, k / m, (k + 1) / m))
            step(t + k * hs, hs)

    @contextmanager
    def _assumed(self, source: int, y: list[Any]):
        saved = list(self._hist[source])
        self.publish(source, y)
        try:
            yield
        finally:
            self._hist[source][:] = saved
            self._fresh[source] = False
            self._stale(source)

    def advance_assuming(self, u: int, t: float, h: float, source: int, y: list[Any]) -> None:
        """:meth:`advance` unit u with unit ``source``'s sample at t + h taken as ``y`` (fresh);
        the history is left as it was."""
        with self._assumed(source, y):
            self.advance(u, t, h)

    def read(self, u: int) -> list[Any]:
        """Unit u's read outputs now (a new list, slot order)."""
        return self._getters[u]()

    def publish(self, u: int, y: list[Any]) -> None:
        """Make y the sample of unit u at t_n+1 (fresh for the rest of this macro step)."""
        hs = self._hist[u]
        hs.insert(0, y)
        del hs[self._keep :]
        self._fresh[u] = True
        self._stale(u)

    def push_iterate(self, u: int, y: list[Any]) -> None:
        """Replace unit u's sample at t_n+1 by a new iterate."""
        self._hist[u][0] = y
        self._stale(u)

    def _stale(self, source: int) -> None:
        """Unit source's newest sample changed: inputs computed from it are no longer current."""
        for d in self._dependents[source]:
            self._at_end[d] = False

    def port_residuals(self, old: Sequence[Sequence[Any]], new: Sequence[Sequence[Any]],
                       h: float) -> list[tuple[float, float]]:
        """Per power port, for a step of h (s) from outputs ``old`` to ``new`` (one list per
        unit) with the inputs recorded now (side-effect free, before the step is published):
        (energy residual, J, the ``energy[<port>].step_J`` the step would give; energy the
        port carried, h max(|P_a|, |P_b|), J)."""
        out = []
        inputs = self._inputs
        for a, ja, b, ib, ia, jb, gf, of, gv, ov, sign in self._wiring:
            p_a = inputs[a][ja] * 0.5 * (old[a][ia] + new[a][ia])
            p_b = (inputs[b][jb] - ov) / gv * 0.5 * (gf * (old[b][ib] + new[b][ib]) + 2.0 * of)
            out.append((sign * h * (p_a - p_b), h * max(abs(p_a), abs(p_b))))
        return out

    def save_state(self, u: int) -> object:
        """Unit u's state token (the unit must roll back)."""
        return self.units[u].save_state()

    def restore_state(self, u: int, token: object) -> None:
        """Return unit u to a saved state."""
        self.units[u].restore_state(token)

    def free_state(self, u: int, token: object) -> None:
        """Release a state token of unit u (if the unit frees tokens)."""
        free = getattr(self.units[u], "free_state", None)
        if free is not None:
            free(token)

    def refresh_outputs(self, outs: list[list[Any]]) -> None:
        """Re-read the feedthrough units' outputs with their inputs at the values the
        sources have in ``outs`` (outputs at t_n+1, one list per unit; updated in place)."""
        self._refresh_units(self._refresh, outs)

    def _refresh_units(self, units: Sequence[int], outs: list[list[Any]]) -> None:
        for u in units:
            self._setters[u](self.inputs_from(u, outs))
            outs[u] = self._refreshed[u] = self.read(u)

    def refreshes(self, u: int) -> bool:
        """Whether unit u is a feedthrough unit re-read by :meth:`end_macro_step`."""
        return u in self._refresh

    def end_macro_step(self, h: float | None = None, refresh: bool = True) -> None:
        """Close the macro step: feedthrough refresh (of the units it can change), fresh
        flags, power ports (h: the step just taken, s, when it is not the master's macro
        step; refresh False: the algorithm published the feedthrough units' outputs at their
        end inputs already)."""
        if h is not None:
            self._h = h
        fresh = self._fresh
        if self._refresh and refresh:
            at_end = self._at_end if self.skip_redundant_refresh else [False] * self.n_units
            todo = [u for u in self._refresh if not at_end[u]]
            if todo:
                outs = [hs[0] for hs in self._hist]
                self._refresh_units(todo, outs)
                for u in todo:
                    self._hist[u][0] = self._refreshed[u]
        for u in range(self.n_units):
            fresh[u] = False
            self._at_end[u] = False
        if self.ports and not self._defer_ports:
            self._update_ports()

    def _update_ports(self) -> None:
        h = self._h
        hist, inputs = self._hist, self._inputs
        corr = self.correction
        apply = self._apply_correction
        with np.errstate(all="ignore"):  # a diverging run: inf and NaN as the per-step floats give them
            self._update_ports_in(h, hist, inputs, corr, apply)

    def _update_ports_in(self, h: float, hist: list, inputs: list, corr: Any, apply: bool) -> None:
        for k, (a, ja, b, ib, ia, jb, gf, of, gv, ov, sign) in enumerate(self._wiring):
            ha, hb = hist[a], hist[b]
            v_new, v_old = ha[0][ia], ha[1][ia]
            f_new = gf * hb[0][ib] + of
            f_old = gf * hb[1][ib] + of
            f_used = inputs[a][ja]
            v_used = (inputs[b][jb] - ov) / gv
            r = sign * h * (f_used * 0.5 * (v_old + v_new) - v_used * 0.5 * (f_old + f_new))
            self._port_step[k] = r
            total = self._port_total[k] + r
            self._port_total[k] = total
            if not apply:
                continue
            if corr.mode == "power":
                ms = self._port_v2[k] = self._port_v2[k] + corr.smoothing * (v_new * v_new - self._port_v2[k])
                vf2 = max(corr.velocity_floor_m_per_s ** 2, corr.relative_floor ** 2 * ms)
                self._port_delta[k] = -corr.gain * sign * total * v_new / (h * (v_new * v_new + vf2))
            else:
                # signal mode: the impulse and displacement the held inputs missed
                df = self._port_sig[k][0] + h * (0.5 * (f_old + f_new) - f_used)
                dv = self._port_sig[k][1] + h * (0.5 * (v_old + v_new) - v_used)
                self._port_sig[k] = [df, dv]
                self._port_delta[k] = corr.gain * df / h
                self._port_delta_b[k] = corr.gain * dv / h * gv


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
