"""Small scripted units with state in Python, for tests and benchmarks.

:class:`LinearUnit` is a linear time-invariant system ``x' = A x + B u``, ``y = C x + D u``
integrated exactly for inputs held over each step (zero-order hold, transition matrices
from the matrix exponential), so every error a test measures comes from the coupling,
not from the unit. It accepts input laws (cosim.units.base.InputLaw, any input on any
output) and integrates them exactly too: u = u_set + r (t - t_start) + G (y - y_ref) with
y = C x + D u is solved for u and the closed loop is stepped by the matrix exponential of
the system augmented with time. State save/restore copies the state list: a rollback and replay is
bit-identical.

:func:`two_mass_split` builds the analytic test system used by tests and benchmarks:
two masses on a line, each tied to a wall by a spring, joined by a spring (and an
optional damper). Positions x1, x2 (m) are positive in the same direction, from the
unloaded rest position; velocities (m/s) likewise; the coupling force ``force`` (N) is
the force the coupling spring/damper exerts on mass 1, positive along +x.
Units of the split:

* ``mass1``: input ``force`` (N); outputs ``position`` (m), ``velocity`` (m/s).
* ``mass2``: mass 2 with the coupling element; input ``port_velocity`` (m/s, of mass 1)
  for ``coupling="force-velocity"`` (the coupling spring's extension is integrated from
  it) or ``port_position`` (m) for ``coupling="force-displacement"``; outputs ``force`` (N) and
  its own ``position``/``velocity``.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.linalg import expm

from cosim.errors import UnitError
from cosim.units.base import InputLaw, UnitBase, Value, VariableInfo

__all__ = [
    "LinearUnit",
    "TwoMassParameters",
    "two_mass_split",
    "two_mass_exact",
    "two_mass_exact_series",
    "two_mass_energy",
]


class LinearUnit(UnitBase):
    """An LTI unit ``x' = A x + B u``, ``y = C x + D u``, exact for held inputs.

    name: unit name; a, b, c, d: system matrices (SI); x0: initial state;
    inputs / outputs: (name, unit) pairs in the order of u / y; can_rollback: whether
    it offers save/restore (False models a unit without rollback);
    fail_at_time_s: raise UnitError when asked to step past this time (tests of
    failure handling), None never.
    """

    def __init__(
        self,
        *,
        name: str,
        a: Sequence[Sequence[float]],
        b: Sequence[Sequence[float]],
        c: Sequence[Sequence[float]],
        d: Sequence[Sequence[float]],
        x0: Sequence[float],
        inputs: Sequence[tuple[str, str]],
        outputs: Sequence[tuple[str, str]],
        can_rollback: bool = True,
        fail_at_time_s: float | None = None,
    ) -> None:
        self.name = name
        self.can_rollback = can_rollback
        self._a = np.asarray(a, dtype=float)
        self._b = np.asarray(b, dtype=float)
        self._c = [list(map(float, row)) for row in c]
        self._d = [list(map(float, row)) for row in d]
        self._x0 = [float(v) for v in x0]
        self._x = list(self._x0)
        self._in_names = [n for n, _ in inputs]
        self._out_names = [n for n, _ in outputs]
        self._in_index = {n: i for i, n in enumerate(self._in_names)}
        self._out_index = {n: i for i, n in enumerate(self._out_names)}
        self._u = [0.0] * len(self._in_names)
        self._vars = {n: VariableInfo(n, "input", "Real", u) for n, u in inputs}
        self._vars.update({n: VariableInfo(n, "output", "Real", u) for n, u in outputs})
        self._fail_at = fail_at_time_s
        self._law: InputLaw | None = None
        self._applied = list(self._u)
        self._out_fn = _affine_fn(self._c, self._d)
        self._step_fns: dict[float, Any] = {}
        self._cache: dict[float, tuple[list[list[float]], list[list[float]]]] = {}
        self.steps_taken = 0

    accepts_input_law = True

    def variables(self) -> dict[str, VariableInfo]:
        return dict(self._vars)

    def setup(self, start_time: float) -> None:
        self._x = list(self._x0)

    def input_law_problems(self, pairs: Sequence[tuple[str, str]]) -> list[str]:
        return [f"{self.name}: no input {i!r} or output {o!r}" for i, o in pairs
                if i not in self._in_index or o not in self._out_index]

    def set_input_law(self, law: InputLaw | None) -> None:
        if law is not None:
            bad = self.input_law_problems([(i, o) for i, o, _, _ in law.terms])
            bad += [f"{self.name}: no input {i!r}" for i, _ in law.rates if i not in self._in_index]
            if bad:
                raise UnitError("; ".join(bad), unit=self.name)
        self._law = law

    def applied_inputs(self, names: Sequence[str]) -> list[Value]:
        return [self._applied[self._in_index[n]] for n in names]

    def _step_law(self, t: float, h: float) -> None:
        """Exact step under the law: x' = A x + B u, u = a + b tau + G x (tau = time since t)."""
        law = self._law
        n, m = self._a.shape[0], self._b.shape[1]
        cm, dm = np.asarray(self._c), np.asarray(self._d)
        jm = np.zeros((m, cm.shape[0]))
        yref = np.zeros(m)
        for i, o, g, y0 in law.terms:
            j, k = self._in_index[i], self._out_index[o]
            jm[j, k] += g
            yref[j] += g * y0
        rate = np.zeros(m)
        for i, r in law.rates:
            rate[self._in_index[i]] = r
        mi = np.linalg.inv(np.eye(m) - jm @ dm)
        gmat = mi @ jm @ cm
        a0 = mi @ (np.asarray(self._u) + rate * (t - law.t_start_s) - yref)
        b0 = mi @ rate
        # z = [x, integral of x, 1, tau]
        z = np.zeros((2 * n + 2, 2 * n + 2))
        z[:n, :n] = self._a + self._b @ gmat
        z[:n, 2 * n] = self._b @ a0
        z[:n, 2 * n + 1] = self._b @ b0
        z[n:2 * n, :n] = np.eye(n)
        z[2 * n + 1, 2 * n] = 1.0
        z0 = np.concatenate([np.asarray(self._x), np.zeros(n), [1.0, 0.0]])
        zh = expm(z * h) @ z0
        self._x = zh[:n].tolist()
        self._applied = (a0 + b0 * h / 2 + gmat @ (zh[n:2 * n] / h)).tolist()

    def set(self, values: dict[str, Value]) -> None:
        for k, v in values.items():
            try:
                self._u[self._in_index[k]] = float(v)
            except KeyError:
                raise UnitError(f"{self.name}: no input named {k!r}", unit=self.name) from None

    def _outputs(self) -> list[float]:
        return self._out_fn(self._x, self._u)

    def get(self, names: list[str]) -> list[Value]:
        y = self._outputs()
        out: list[Value] = []
        for n in names:
            if n in self._out_index:
                out.append(y[self._out_index[n]])
            elif n in self._in_index:
                out.append(self._u[self._in_index[n]])
            else:
                raise UnitError(f"{self.name}: no variable named {n!r}", unit=self.name)
        return out

    def make_getter(self, names: Sequence[str]):
        if list(names) == self._out_names:
            return self._outputs
        if all(n in self._out_index for n in names):
            idx = [self._out_index[n] for n in names]
            outputs = self._outputs

            def subset() -> list[Value]:
                y = outputs()
                return [y[k] for k in idx]

            return subset
        return super().make_getter(names)

    def make_setter(self, names: Sequence[str]):
        if list(names) == self._in_names:
            u = self._u

            def setter(values: Sequence[Value]) -> None:
                u[:] = values

            return setter
        return super().make_setter(names)

    def _transition(self, h: float) -> tuple[list[list[float]], list[list[float]]]:
        got = self._cache.get(h)
        if got is None:
            n, m = self._a.shape[0], self._b.shape[1]
            aug = np.zeros((n + m, n + m))
            aug[:n, :n] = self._a
            aug[:n, n:] = self._b
            e = expm(aug * h)
            got = (e[:n, :n].tolist(), e[:n, n:].tolist())
            self._cache[h] = got
        return got

    def step(self, t: float, h: float) -> None:
        if self._fail_at is not None and t + h > self._fail_at:
            raise UnitError(f"{self.name}: scripted failure at t = {t:.6g} s", unit=self.name, time=t)
        self.steps_taken += 1
        if self._law is not None:
            self._step_law(t, h)
            return
        fn = self._step_fns.get(h)
        if fn is None:
            fn = self._step_fns[h] = _affine_fn(*self._transition(h))
        self._x = fn(self._x, self._u)
        self._applied = list(self._u)

    def save_state(self) -> object:
        if not self.can_rollback:
            raise NotImplementedError(f"unit {self.name!r} cannot save its state")
        return (tuple(self._x), tuple(self._u), self._law, tuple(self._applied))

    def restore_state(self, s: object) -> None:
        x, u, law, applied = s  # type: ignore[misc]
        self._x = list(x)
        self._u[:] = u
        self._law = law
        self._applied = list(applied)

    @property
    def state(self) -> list[float]:
        """The current state vector (copy)."""
        return list(self._x)


def _affine_fn(m: Sequence[Sequence[float]], n: Sequence[Sequence[float]]):
    """``lambda x, u: M x + N u`` as generated straight-line code (plain floats, no numpy:
    on 2-4 element vectors that is several times faster)."""
    rows = []
    for mrow, nrow in zip(m, n):
        terms = [f"{c!r} * x[{i}]" for i, c in enumerate(mrow) if c != 0.0]
        terms += [f"{c!r} * u[{i}]" for i, c in enumerate(nrow) if c != 0.0]
        rows.append(" + ".join(terms) if terms else "0.0")
    return eval(f"lambda x, u: [{', '.join(rows)}]")  # noqa: S307 - generated from numbers only


class TwoMassParameters(BaseModel):
    """Two masses, wall springs and a coupling spring/damper (SI)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    mass1_kg: float = Field(1.0, gt=0)
    mass2_kg: float = Field(2.0, gt=0)
    wall_stiffness1_n_per_m: float = Field(40.0, ge=0)
    wall_stiffness2_n_per_m: float = Field(25.0, ge=0)
    coupling_stiffness_n_per_m: float = Field(100.0, ge=0)
    coupling_damping_n_s_per_m: float = Field(0.0, ge=0)
    x1_start_m: float = 0.1
    v1_start_m_per_s: float = 0.0
    x2_start_m: float = -0.05
    v2_start_m_per_s: float = 0.3


def _full_matrix(p: TwoMassParameters) -> np.ndarray:
    """State (x1, v1, x2, v2) of the monolithic system."""
    m1, m2, k1, k2 = p.mass1_kg, p.mass2_kg, p.wall_stiffness1_n_per_m, p.wall_stiffness2_n_per_m
    kc, cc = p.coupling_stiffness_n_per_m, p.coupling_damping_n_s_per_m
    return np.array(
        [
            [0, 1, 0, 0],
            [-(k1 + kc) / m1, -cc / m1, kc / m1, cc / m1],
            [0, 0, 0, 1],
            [kc / m2, cc / m2, -(k2 + kc) / m2, -cc / m2],
        ],
        dtype=float,
    )


def two_mass_exact(p: TwoMassParameters, t: float) -> list[float]:
    """Exact state (x1 m, v1 m/s, x2 m, v2 m/s) of the monolithic system at time t (s)."""
    x0 = np.array([p.x1_start_m, p.v1_start_m_per_s, p.x2_start_m, p.v2_start_m_per_s])
    return (expm(_full_matrix(p) * t) @ x0).tolist()


def two_mass_exact_series(p: TwoMassParameters, times: Sequence[float]) -> np.ndarray:
    """Exact states (rows: x1, v1, x2, v2) at many times (s), by eigen-decomposition."""
    x0 = np.array([p.x1_start_m, p.v1_start_m_per_s, p.x2_start_m, p.v2_start_m_per_s])
    lam, vec = np.linalg.eig(_full_matrix(p))
    coef = np.linalg.solve(vec, x0)
    t = np.asarray(times, dtype=float)
    return np.real((np.exp(np.outer(t, lam)) * coef) @ vec.T)


def two_mass_energy(p: TwoMassParameters, x1: float, v1: float, x2: float, v2: float) -> float:
    """Total mechanical energy (J) of the monolithic system in state (x1, v1, x2, v2)."""
    return 0.5 * (
        p.mass1_kg * v1 * v1
        + p.mass2_kg * v2 * v2
        + p.wall_stiffness1_n_per_m * x1 * x1
        + p.wall_stiffness2_n_per_m * x2 * x2
        + p.coupling_stiffness_n_per_m * (x1 - x2) ** 2
    )


def two_mass_split(
    p: TwoMassParameters,
    *,
    coupling: str = "force-velocity",
    mass2_can_rollback: bool = True,
    mass2_fail_at_time_s: float | None = None,
) -> tuple[LinearUnit, LinearUnit]:
    """The two units ``mass1`` and ``mass2`` of the split system (see module docstring).

    coupling: ``force-velocity`` (mass2 receives mass 1's velocity and integrates the
    coupling spring's extension) or ``force-displacement`` (mass2 receives its position).
    """
    m1, m2, k1, k2 = p.mass1_kg, p.mass2_kg, p.wall_stiffness1_n_per_m, p.wall_stiffness2_n_per_m
    kc, cc = p.coupling_stiffness_n_per_m, p.coupling_damping_n_s_per_m
    mass1 = LinearUnit(
        name="mass1",
        a=[[0, 1], [-k1 / m1, 0]],
        b=[[0], [1 / m1]],
        c=[[1, 0], [0, 1]],
        d=[[0], [0]],
        x0=[p.x1_start_m, p.v1_start_m_per_s],
        inputs=[("force", "N")],
        outputs=[("position", "m"), ("velocity", "m/s")],
    )
    if coupling == "force-velocity":
        # state (s = x1 - x2, x2, v2); input v1; force on mass 1 = -kc s - cc (v1 - v2)
        mass2 = LinearUnit(
            name="mass2",
            a=[[0, 0, -1], [0, 0, 1], [kc / m2, -k2 / m2, -cc / m2]],
            b=[[1], [0], [cc / m2]],
            c=[[-kc, 0, cc], [0, 1, 0], [0, 0, 1]],
            d=[[-cc], [0], [0]],
            x0=[p.x1_start_m - p.x2_start_m, p.x2_start_m, p.v2_start_m_per_s],
            inputs=[("port_velocity", "m/s")],
            outputs=[("force", "N"), ("position", "m"), ("velocity", "m/s")],
            can_rollback=mass2_can_rollback,
            fail_at_time_s=mass2_fail_at_time_s,
        )
    elif coupling == "force-displacement":
        if cc != 0.0:
            raise ValueError("force-displacement split has no velocity input: set coupling_damping_n_s_per_m = 0")
        mass2 = LinearUnit(
            name="mass2",
            a=[[0, 1], [-(k2 + kc) / m2, 0]],
            b=[[0], [kc / m2]],
            c=[[kc, 0], [1, 0], [0, 1]],
            d=[[-kc], [0], [0]],
            x0=[p.x2_start_m, p.v2_start_m_per_s],
            inputs=[("port_position", "m")],
            outputs=[("force", "N"), ("position", "m"), ("velocity", "m/s")],
            can_rollback=mass2_can_rollback,
            fail_at_time_s=mass2_fail_at_time_s,
        )
    else:
        raise ValueError(f"coupling must be 'force-velocity' or 'force-displacement', not {coupling!r}")
    return mass1, mass2
