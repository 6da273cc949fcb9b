"""Energy-preserving correction at force/velocity ports (NEPCE-style).

A power port pairs two connections between a *velocity unit* A (input force F, output
velocity v) and a *force unit* B (input velocity, output force): ``B.F -> A.F`` and
``A.v -> B.v``. Power into A through the port is ``sign * F * v`` (W); ``sign = +1``
when the force acts on A along its positive velocity (two masses on a line), ``-1``
when it opposes it (the suspension contract: compression-positive force on a
compression-positive velocity means the hydraulics absorbs ``F v``).

Holding inputs over a macro step creates or destroys energy at the port. Over step n
the energy into A is ``sign * F_used * dx_A`` with dx_A = h (v_n + v_n+1)/2 (exact for a
held force up to the trapezoid), the energy out of B is ``sign * v_used * h (F_n + F_n+1)/2``;
their difference is the step residual r_n (J), its running sum the interface's energy
error R_n. With the correction on, the force into A over the next step gets
``dF = -gain * sign * R_n * v / (h (v^2 + v_floor^2))`` (v = v_n+1), which injects about
``-gain * R_n`` over the next step: what was lost or gained is fed back. The residuals
include the correction itself, so R_n is the energy the interface has actually
created so far.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from cosim.connections import Connection
from cosim.errors import BadInput

__all__ = ["PowerPort", "EnergyCorrection", "find_power_ports"]


@dataclass(frozen=True)
class PowerPort:
    """One force/velocity port: ``force`` is the connection B.F -> A.F, ``velocity`` A.v -> B.v.

    force / velocity: ``"unit.variable"`` of the force connection's target and of the
    velocity connection's source (both on unit A); sign: +1 or -1 (module docstring).
    """

    force: str
    velocity: str
    sign: float = 1.0

    @property
    def name(self) -> str:
        return self.force


@dataclass(frozen=True)
class EnergyCorrection:
    """Settings of the correction.

    ports: the power ports (``None``: found with :func:`find_power_ports` and ``sign``);
    gain: fraction (0..1] of the running energy error fed back per step;
    velocity_floor_m_per_s: regularises the division near v = 0; apply: False only
    measures the residuals (the same bookkeeping, no feedback).
    """

    ports: Sequence[PowerPort] | None = None
    sign: float = 1.0
    mode: str = "power"
    gain: float = 0.5
    velocity_floor_m_per_s: float = 1e-3
    relative_floor: float = 0.5
    smoothing: float = 0.01
    apply: bool = True

    def __post_init__(self) -> None:
        if not (0.0 < self.gain <= 1.0):
            raise BadInput(f"correction gain {self.gain} must be in (0, 1]", field="correction.gain")
        if self.velocity_floor_m_per_s <= 0:
            raise BadInput("correction velocity_floor_m_per_s must be > 0", field="correction.velocity_floor_m_per_s")
        if self.mode not in ("power", "signal"):
            raise BadInput(f"correction mode {self.mode!r} must be 'power' or 'signal'", field="correction.mode")
        if self.sign not in (1.0, -1.0):
            raise BadInput(f"correction sign {self.sign} must be +1 or -1", field="correction.sign")


def _prefix(var: str) -> str:
    head, dot, _ = var.rpartition(".")
    return head if dot else ""


def find_power_ports(
    connections: Sequence[Connection],
    units: dict,
    *,
    sign: float = 1.0,
) -> list[PowerPort]:
    """Pairs of connections that form force/velocity ports, found by units and names.

    A force connection (target unit ``N``) B.F -> A.F pairs with a velocity connection
    (source unit ``m/s``) A.v -> B.w when F and v share their structured prefix
    (``cylinder[3].force`` with ``cylinder[3].velocity``; no prefix with no prefix).
    units: unit name -> its variables (VariableInfo by name).
    """
    ports = []
    vel = [
        c for c in connections
        if (units[c.source_unit][c.source_var].unit or "") == "m/s"
    ]
    for f in connections:
        if (units[f.target_unit][f.target_var].unit or "") != "N":
            continue
        for v in vel:
            if (
                v.source_unit == f.target_unit
                and v.target_unit == f.source_unit
                and _prefix(v.source_var) == _prefix(f.target_var)
            ):
                ports.append(PowerPort(force=f.target, velocity=v.source, sign=sign))
                break
    return ports
