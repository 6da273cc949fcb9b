"""Read-only check of a vendor mapping's signs: does each mapped cylinder force rise with its compression?

A suspension force in our convention (compression positive) grows as the cylinder is
compressed: dF/dx > 0. A mapping with the wrong sign on the vendor's force or
displacement turns that around, the suspension pushes the hull down as it sinks, and the
run diverges with nothing but a huge hull acceleration to show for it. This observer
keeps (x, v, F) of every cylinder of a unit with a mapping over the first rows of the run;
:meth:`PortSignCheck.hint` (asked when the run diverged) names the mapping entries of the
ports whose stiffness dF/dx, fitted with the damping as F = a + k x + c v by least
squares, came out negative; when every one came out positive it says the signs look
right (the step is the likelier cause), and when there was too little motion to tell,
that a mapping sign is still worth checking. Displacements in m, velocities in m/s, forces in N (ours).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from cosim.observers.base import Observer

__all__ = ["PortSignCheck", "MappedPort"]


@dataclass(frozen=True)
class MappedPort:
    """One mapped cylinder: unit, its columns, and where its mapping entries are written."""

    unit: str
    cylinder: int
    force: str          # 'unit.cylinder[i].force'
    displacement: str   # 'unit.cylinder[i].displacement'
    velocity: str       # 'unit.cylinder[i].velocity'
    force_entry: str    # e.g. "units.strut{i}.mapping['cylinder[{i}].force'] (sign +1, vendor 'rod_force')"
    displacement_entry: str


def _entry(unit_key: str, mapping: dict[str, Any], binding: dict[str, int], port: str, pm: Any) -> str:
    """Where the YAML maps our port (the entry as written: the template of an instance)."""
    from cosim.patterns import expand_together, substitute

    key = port
    for k, spec in mapping.items():
        try:
            pairs = expand_together([substitute(k, binding), substitute(spec.variable, binding)])
        except ValueError:
            continue
        if any(ours == port for ours, _ in pairs):
            key = k
            break
    how = f"sign {'+1' if pm.gain > 0 else '-1'}" if abs(abs(pm.gain) - 1) < 1e-12 or pm.vendor_unit else f"gain {pm.gain:g}"
    return f"units.{unit_key}.mapping['{key}'] ({how}, vendor {pm.variable!r})"


class PortSignCheck(Observer):
    """Slope of force against displacement per mapped cylinder over the first rows (module docstring)."""

    def __init__(self, ports: list[MappedPort], *, max_rows: int = 2000) -> None:
        self.ports = list(ports)
        self.max_rows = max_rows
        self._idx: list[tuple[int, int]] = []
        self._x: list[list[float]] = []
        self._f: list[list[float]] = []
        self._rows = 0

    @classmethod
    def for_units(cls, scenario: Any, units: dict[str, Any]) -> "PortSignCheck | None":
        """The check for every unit of the scenario built with a mapping (None if there is none)."""
        ports = []
        for inst in scenario.unit_instances():
            mapping = getattr(scenario.units[inst.key], "mapping", None)  # as written (a template for instances)
            unit = units.get(inst.name)
            mapped = getattr(unit, "ports", None)
            if not mapping or not isinstance(mapped, dict):
                continue
            key, b = inst.key, dict(inst.binding)
            for i in range(1, 7):
                f, x, v = f"cylinder[{i}].force", f"cylinder[{i}].displacement", f"cylinder[{i}].velocity"
                if f in mapped and x in mapped:
                    ports.append(MappedPort(inst.name, i, f"{inst.name}.{f}", f"{inst.name}.{x}", f"{inst.name}.{v}",
                                            _entry(key, mapping, b, f, mapped[f]), _entry(key, mapping, b, x, mapped[x])))
        return cls(ports) if ports else None

    def needs(self, available: list[str]) -> list[str]:
        return [p.force for p in self.ports if p.force in available]

    def start(self, info: Any) -> None:
        cols = info.columns
        self._idx = [(cols.index(p.displacement), cols.index(p.force), cols.index(p.velocity) if p.velocity in cols
                      else -1) if p.displacement in cols and p.force in cols else (-1, -1, -1) for p in self.ports]
        self._x = [[] for _ in self.ports]
        self._v = [[] for _ in self.ports]
        self._f = [[] for _ in self.ports]
        self._rows = 0

    def observe(self, n: int, t: float, row: list[Any]) -> None:
        import numpy as np

        self.observe_block(np.asarray([row], dtype=np.float64))

    def observe_block(self, rows: Any) -> None:
        take = min(len(rows), self.max_rows - self._rows)
        if take <= 0:
            return
        self._rows += take
        for k, (ix, jf, iv) in enumerate(self._idx):
            if ix >= 0:
                self._x[k].extend(rows[:take, ix].tolist())
                self._f[k].extend(rows[:take, jf].tolist())
                self._v[k].extend(rows[:take, iv].tolist() if iv >= 0 else [0.0] * take)

    def finish(self, result: Any) -> None:
        pass

    def slopes(self) -> list[float | None]:
        """dF/dx (N/m) per port: least squares of F = a + k x + c v over the kept rows (the damping
        term keeps a violent transient from reading as a negative stiffness); None: too little motion."""
        import numpy as np

        out: list[float | None] = []
        for xs, vs, fs in zip(self._x, self._v, self._f):
            a = np.array([xs, vs, fs], dtype=float).T
            a = a[np.all(np.isfinite(a), axis=1)] if len(a) else a
            if len(a) < 4 or np.ptp(a[:, 0]) < 1e-6:  # < 1 um of motion: no slope to read
                out.append(None)
                continue
            cols = [np.ones(len(a)), a[:, 0]] + ([a[:, 1]] if np.ptp(a[:, 1]) > 0 else [])
            coef, *_ = np.linalg.lstsq(np.column_stack(cols), a[:, 2], rcond=None)
            out.append(float(coef[1]))
        return out

    def warning(self) -> str | None:
        """For a run that did not diverge: the mapping entries of ports whose force fell with
        compression (a model that ran, but with the suspension turned around), else None."""
        bad = [p for p, s in zip(self.ports, self.slopes()) if s is not None and s < 0]
        if not bad:
            return None
        return (f"{len(bad)} mapped cylinder force(s) fell as their compression rose (a compression-positive "
                f"force rises with compression): likely a sign in the mapping; check {bad[0].force_entry} and "
                f"{bad[0].displacement_entry}")

    def hint(self) -> str:
        """The likely cause of a divergence in the mapping's signs, for the run's message."""
        slopes = self.slopes()
        bad = [p for p, s in zip(self.ports, slopes) if s is not None and s < 0]
        if not bad and slopes and all(s is not None and s > 0 for s in slopes):
            return ("the mapped cylinders' signs look right (each force rose with compression): try a smaller "
                    "macro step or master.algorithm linear-implicit")
        if bad:
            p = bad[0]
            more = f" (and {len(bad) - 1} more cylinder(s))" if len(bad) > 1 else ""
            return (f"likely cause: a sign in the mapping: {p.unit}'s cylinder[{p.cylinder}].force fell as "
                    f"cylinder[{p.cylinder}].displacement rose{more} (a compression-positive force rises with "
                    f"compression); check {p.force_entry} and {p.displacement_entry}")
        entries = sorted({p.force_entry for p in self.ports})
        return ("if the vendor FMU's mapping has a wrong sign the run diverges like this: check "
                + "; ".join(entries[:2]) + (" ..." if len(entries) > 2 else ""))
