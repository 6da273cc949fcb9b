"""Output -> input connections between units, validated as they are built.

A connection copies a source unit's output to a target unit's input once per exchange:
``target = gain * source + offset`` (gain/offset convert units or flip signs; both in the
target's unit per source unit). Ends are written ``"unit.variable"``: the unit name is
everything before the first dot (unit names contain no dot), the variable is the rest,
FMI structured names included (``hydraulics.cylinder[3].force``).

Index patterns expand one line into many: ``connect("chassis.cylinder[{i}].displacement",
"hydraulics.cylinder[{i}].displacement", index={"i": range(1, 7)})`` is six connections.

:func:`validate_connections` checks every connection against the units' declared
variables and raises :class:`cosim.errors.ConnectionError` naming both ends: unknown unit
or variable (with the closest names), wrong causality, an input driven twice, a type or
unit mismatch that no gain/offset declares.
"""
from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from cosim.errors import ConnectionError
from cosim.units.base import VariableInfo

__all__ = [
    "Connection",
    "connect",
    "expand_index",
    "split_ref",
    "validate_connections",
    "closest",
]


@dataclass(frozen=True)
class Connection:
    """One output -> input link: ``target = gain * source + offset``.

    source / target: ``"unit.variable"``; gain: dimensionless or unit conversion factor;
    offset: in the target's unit.
    """

    source: str
    target: str
    gain: float = 1.0
    offset: float = 0.0

    @property
    def source_unit(self) -> str:
        return split_ref(self.source)[0]

    @property
    def source_var(self) -> str:
        return split_ref(self.source)[1]

    @property
    def target_unit(self) -> str:
        return split_ref(self.target)[0]

    @property
    def target_var(self) -> str:
        return split_ref(self.target)[1]

    @property
    def is_identity(self) -> bool:
        return self.gain == 1.0 and self.offset == 0.0

    def __str__(self) -> str:
        extra = ""
        if not self.is_identity:
            extra = f" (gain {self.gain:g}, offset {self.offset:g})"
        return f"{self.source} -> {self.target}{extra}"


def split_ref(ref: str) -> tuple[str, str]:
    """``"unit.var"`` -> ``("unit", "var")``; ConnectionError if there is no dot."""
    unit, dot, var = ref.partition(".")
    if not dot or not unit or not var:
        raise ConnectionError(
            f"{ref!r} is not 'unit.variable' (e.g. 'hydraulics.cylinder[1].force')", source=ref
        )
    return unit, var


def expand_index(pattern: str, index: Mapping[str, Iterable[object]] | None) -> list[tuple[dict[str, object], str]]:
    """All (bindings, text) of a ``{name}`` pattern over the product of the index ranges
    (the one pattern syntax, cosim.patterns; ranges in brackets expand too)."""
    import itertools

    if not index:
        return [({}, t[0]) for t in _expand([pattern], None, pattern)]
    keys = list(index)
    out = []
    for combo in itertools.product(*(list(index[k]) for k in keys)):
        binding = dict(zip(keys, combo))
        out += [(binding, t[0]) for t in _expand([pattern], {k: [v] for k, v in binding.items()}, pattern)]
    return out


def _expand(texts: list[str], bindings: Mapping[str, object] | None, shown: str) -> list[tuple[str, ...]]:
    from cosim.patterns import expand_together

    try:
        return expand_together(texts, {k: list(v) if not isinstance(v, (int, str)) else v
                                       for k, v in (bindings or {}).items()})
    except ValueError as exc:
        raise ConnectionError(f"index pattern {shown!r}: {exc}", source=shown) from None


def connect(
    source: str,
    target: str,
    *,
    gain: float = 1.0,
    offset: float = 0.0,
    index: Mapping[str, Iterable[object]] | None = None,
) -> list[Connection]:
    """Connections from one line: ``{name}`` placeholders take the values of ``index``
    (e.g. ``{"i": range(1, 7)}``), ``[1..6]`` ranges expand in place, paired between the ends
    (cosim.patterns)."""
    pairs = _expand([source, target], index, f"{source} -> {target}")
    out = [Connection(s, t, float(gain), float(offset)) for s, t in pairs]
    if len({c.target for c in out}) < len(out):
        raise ConnectionError(
            f"index pattern maps several sources onto one input: {source!r} -> {target!r}; "
            "put the placeholder in the target too",
            source=source,
            target=target,
        )
    return out


def closest(name: str, candidates: Iterable[str], n: int = 3) -> list[str]:
    """Up to ``n`` candidates closest to ``name`` (difflib)."""
    cands = list(candidates)
    got = difflib.get_close_matches(name, cands, n=n, cutoff=0.5)
    if not got:
        got = difflib.get_close_matches(name, cands, n=n, cutoff=0.0)
    return got


def _suggest(name: str, candidates: Iterable[str]) -> str:
    got = closest(name, candidates)
    return f"; closest: {', '.join(got)}" if got else ""


def _lookup(
    ref: str,
    role: str,
    conn: Connection,
    units: Mapping[str, Mapping[str, VariableInfo]],
) -> VariableInfo:
    unit, var = split_ref(ref)
    if unit not in units:
        raise ConnectionError(
            f"connection {conn}: {role} unit {unit!r} does not exist{_suggest(unit, units)} "
            f"(units: {', '.join(units)})",
            source=conn.source,
            target=conn.target,
        )
    variables = units[unit]
    if var not in variables:
        wanted = "output" if role == "source" else "input"
        pool = [n for n, v in variables.items() if v.causality == wanted] or list(variables)
        raise ConnectionError(
            f"connection {conn}: unit {unit!r} has no variable {var!r}{_suggest(var, pool)}",
            source=conn.source,
            target=conn.target,
        )
    return variables[var]


def validate_connections(
    connections: Sequence[Connection],
    units: Mapping[str, Mapping[str, VariableInfo]],
) -> list[Connection]:
    """Check connections against ``units`` (unit name -> its variables); return them as a list.

    Raises ConnectionError (names both ends) on the first problem found.
    """
    drivers: dict[str, Connection] = {}
    for conn in connections:
        if not isinstance(conn, Connection):
            raise ConnectionError(f"not a Connection: {conn!r}")
        if not (math.isfinite(conn.gain) and math.isfinite(conn.offset)):
            raise ConnectionError(
                f"connection {conn}: gain and offset must be finite numbers", source=conn.source, target=conn.target
            )
        src = _lookup(conn.source, "source", conn, units)
        tgt = _lookup(conn.target, "target", conn, units)
        if src.causality != "output":
            raise ConnectionError(
                f"connection {conn}: source {conn.source} is a{'n' if src.causality[0] in 'aeiou' else ''} "
                f"{src.causality}, not an output (a connection reads an output)",
                source=conn.source,
                target=conn.target,
            )
        if tgt.causality != "input":
            raise ConnectionError(
                f"connection {conn}: target {conn.target} is a{'n' if tgt.causality[0] in 'aeiou' else ''} "
                f"{tgt.causality}, not an input (a connection writes an input)",
                source=conn.source,
                target=conn.target,
            )
        if conn.target in drivers:
            first = drivers[conn.target]
            raise ConnectionError(
                f"input {conn.target} has two drivers: {first.source} and {conn.source} "
                "(an input takes exactly one connection)",
                source=conn.source,
                target=conn.target,
            )
        drivers[conn.target] = conn
        _check_types(conn, src, tgt)
        if src.unit and tgt.unit and src.unit != tgt.unit and conn.is_identity:
            raise ConnectionError(
                f"connection {conn}: unit mismatch, {conn.source} is in {src.unit!r} but "
                f"{conn.target} is in {tgt.unit!r}; declare gain/offset to convert",
                source=conn.source,
                target=conn.target,
            )
    return list(connections)


def _check_types(conn: Connection, src: VariableInfo, tgt: VariableInfo) -> None:
    ok = src.type == tgt.type or (src.type in ("Integer", "Boolean") and tgt.type == "Real")
    if tgt.type in ("Integer", "Boolean") and not conn.is_identity:
        ok = False
    if not ok:
        raise ConnectionError(
            f"connection {conn}: type mismatch, {conn.source} is {src.type} but {conn.target} is "
            f"{tgt.type} (Real inputs accept Real/Integer/Boolean; Integer/Boolean inputs take "
            "the same type without gain/offset)",
            source=conn.source,
            target=conn.target,
        )
