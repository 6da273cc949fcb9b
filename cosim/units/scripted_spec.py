"""``type: scripted``: a linear time-invariant unit written in the scenario (cosim.units.scripted.LinearUnit).

``x' = A x + B u``, ``y = C x + D u``, integrated exactly for inputs held over each step
(and under input laws). Fields: ``inputs`` / ``outputs`` (name -> SI unit, in the order
of u / y), ``a``, ``b``, ``c``, ``d`` (matrices, SI; ``a``, ``b``, ``c`` and ``x0`` may be
left out for a unit without states, ``y = D u``), ``x0`` (initial state), ``can_rollback``.
A constant part (a spring's preload) is a connection's ``offset``. Example, a tensioner
spring-damper pushing with 5e5 N/m and 1e3 N.s/m on the chassis' idler::

    tensioner:
      type: scripted
      inputs: {displacement: m, velocity: m/s}
      outputs: {force: N}
      d: [[5.0e5, 1.0e3]]
"""
from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from cosim.units.unit_spec import UnitContext, UnitSpec

__all__ = ["ScriptedUnitSpec"]


class ScriptedUnitSpec(UnitSpec):
    """A linear state-space unit (SI), exact for held inputs."""

    type: Literal["scripted"] = "scripted"
    inputs: dict[str, str] = Field(default_factory=dict, description="input name -> SI unit, in the order of u")
    outputs: dict[str, str] = Field(description="output name -> SI unit, in the order of y")
    a: list[list[float]] = Field(default_factory=list, description="state matrix A (n x n); [] for no states")
    b: list[list[float]] = Field(default_factory=list, description="input matrix B (n x inputs)")
    c: list[list[float]] = Field(default_factory=list, description="output matrix C (outputs x n)")
    d: list[list[float]] = Field(default_factory=list, description="feedthrough matrix D (outputs x inputs)")
    x0: list[float] = Field(default_factory=list, description="initial state (n values)")
    can_rollback: bool = True

    @model_validator(mode="after")
    def _shapes(self) -> "ScriptedUnitSpec":
        n, m, p = len(self.x0), len(self.inputs), len(self.outputs)
        want = {"a": (n, n), "b": (n, m), "c": (p, n), "d": (p, m)}
        bad = []
        for name, (rows, cols) in want.items():
            mat = getattr(self, name)
            if rows == 0 or cols == 0:
                if any(len(r) for r in mat) or (mat and len(mat) != rows):
                    bad.append(f"{name} must be {rows} x {cols}")
                continue
            if len(mat) != rows or any(len(r) != cols for r in mat):
                bad.append(f"{name} must be {rows} x {cols} (states {n}, inputs {m}, outputs {p})")
        if bad:
            raise ValueError("; ".join(bad))
        return self

    def build(self, ctx: UnitContext) -> Any:
        import numpy as np

        from cosim.units.scripted import LinearUnit

        n, m, p = len(self.x0), len(self.inputs), len(self.outputs)

        def mat(x: list[list[float]], rows: int, cols: int) -> Any:
            return np.asarray(x, dtype=float).reshape(rows, cols) if rows and cols else np.zeros((rows, cols))

        return LinearUnit(name=ctx.name, a=mat(self.a, n, n), b=mat(self.b, n, m), c=mat(self.c, p, n),
                          d=mat(self.d, p, m), x0=list(self.x0), inputs=list(self.inputs.items()),
                          outputs=list(self.outputs.items()), can_rollback=self.can_rollback)
