"""The one index-pattern syntax of names (scenario units, connections, events, outputs,
hold lists, vendor mappings, :func:`cosim.connections.connect`).

Two forms, usable together:

* a range in brackets expands in place: ``cylinder[1..6].force`` is six names
  ``cylinder[1].force`` .. ``cylinder[6].force``; ``[1,3,5]`` lists indices; ``[3]`` is a
  plain index. Several ranges in one name expand as a product, left to right.
* a placeholder ``{i}`` (any identifier) takes its values from a binding, written
  ``for: {i: 1..6}`` (or ``[1, 3, 5]``, or one integer) next to the pattern:
  ``{from: "strut{i}.force", to: "chassis.cylinder[{i}].force", for: {i: 1..6}}``.
  Without a ``for``, a single placeholder takes the values of the first bracket range in
  the entry's first name that has one: ``{from: "chassis.cylinder[1..6].force", to:
  "strut{i}.force"}`` is the same six connections, and a mapping entry
  ``cylinder[1..6].force: {variable: "strut_{i}.force"}`` pairs cylinder i with strut_i.

Names expanded together (the two ends of a connection, a mapping key and its variable)
must expand to the same count and are paired in order. Bounds (a real scenario stays far
below): a range holds at most :data:`MAX_RANGE` indices, a pattern expands to at most
:data:`MAX_NAMES` names; beyond that ValueError, as for any malformed pattern.
"""
from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = [
    "MAX_RANGE",
    "MAX_NAMES",
    "parse_indices",
    "placeholders",
    "has_pattern",
    "expand_pattern",
    "expand_together",
    "split_endpoint",
    "substitute",
    "expand_bindings",
]

MAX_RANGE = 1000
MAX_NAMES = 10000

_INDEX_RE = re.compile(r"\[([^\]]*)\]")
_PLACEHOLDER_RE = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")
_ENDPOINT_RE = re.compile(r"^(?P<unit>[A-Za-z_][A-Za-z0-9_]*)\.(?P<var>\S+)$")
_RANGE_RE = re.compile(r"\s*(\d+)\s*\.\.\s*(\d+)\s*")
_LIST_RE = re.compile(r"\s*\d+(\s*,\s*\d+)+\s*")


def parse_indices(value: Any) -> list[int]:
    """Index values from ``1..6``, ``"1,3,5"``, ``[1, 3, 5]`` or one integer (ValueError otherwise)."""
    if isinstance(value, bool):
        raise ValueError(f"index values {value!r}: write a range 1..6, a list [1, 3, 5] or one integer")
    if isinstance(value, int):
        return [value]
    if isinstance(value, (list, tuple)):
        if not value or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise ValueError(f"index values {value!r}: a list of integers, e.g. [1, 3, 5]")
        if len(value) > MAX_RANGE:
            raise ValueError(f"{len(value)} index values; at most {MAX_RANGE}")
        return list(value)
    if isinstance(value, str):
        text = value.strip()
        m = _RANGE_RE.fullmatch(text)
        if m:
            lo, hi = int(m.group(1)), int(m.group(2))
            if hi < lo:
                raise ValueError(f"index range {text} runs backwards; write {hi}..{lo}")
            if hi - lo + 1 > MAX_RANGE:
                raise ValueError(f"index range {text} holds {hi - lo + 1} indices; at most {MAX_RANGE}")
            return list(range(lo, hi + 1))
        if _LIST_RE.fullmatch(text):
            vals = [int(s) for s in text.split(",")]
            if len(vals) > MAX_RANGE:
                raise ValueError(f"{len(vals)} index values; at most {MAX_RANGE}")
            return vals
        if text.isdigit():
            return [int(text)]
    raise ValueError(f"index values {value!r}: write a range 1..6, a list [1, 3, 5] or one integer")


def placeholders(text: str) -> list[str]:
    """The placeholder names in text, in order of first appearance."""
    out: list[str] = []
    for m in _PLACEHOLDER_RE.finditer(text):
        if m.group(1) not in out:
            out.append(m.group(1))
    return out


def has_pattern(text: str) -> bool:
    """Whether text holds a range or a placeholder (expands to other names than itself)."""
    if _PLACEHOLDER_RE.search(text):
        return True
    return any(not m.group(1).strip().isdigit() for m in _INDEX_RE.finditer(text))


def substitute(text: str, binding: Mapping[str, Any]) -> str:
    """text with each ``{name}`` of binding replaced by its value (others left as they are)."""
    return _PLACEHOLDER_RE.sub(lambda m: str(binding[m.group(1)]) if m.group(1) in binding else m.group(0), text)


def _ranges(text: str) -> list[tuple[re.Match, list[int]]]:
    out = []
    for m in _INDEX_RE.finditer(text):
        inner = m.group(1).strip()
        if inner.isdigit():
            continue  # a plain index stays as written
        if "{" in inner:
            continue  # a placeholder inside brackets: substituted, not a range
        try:
            out.append((m, parse_indices(inner)))
        except ValueError as exc:
            if _RANGE_RE.fullmatch(inner) or _LIST_RE.fullmatch(inner):
                raise ValueError(f"[{inner}]: {exc}") from None
            raise ValueError(f"bad index pattern [{inner}]; valid: [3], [1..6], [1,3,5], or a placeholder "
                             "[{i}] with for: {i: 1..6}") from None
    return out


def expand_pattern(text: str, bindings: Mapping[str, Any] | None = None) -> list[str]:
    """Every name text stands for: placeholders from bindings (index values as
    :func:`parse_indices` takes them), then bracket ranges in place (a product, left to
    right). ValueError on a malformed pattern, an unbound placeholder or too many names."""
    return [names[0] for names in expand_together([text], bindings)]


def expand_together(texts: Sequence[str], bindings: Mapping[str, Any] | None = None) -> list[tuple[str, ...]]:
    """Names expanded together and paired in order: one tuple per combination.

    texts: e.g. (source, target); bindings: placeholder -> index values (``for:``). A
    single unbound placeholder takes the first bracket range of the first text that has
    one (that range becomes the placeholder). ValueError when the texts expand to
    different counts, a placeholder has no values, or a bound is passed.
    """
    texts = list(texts)
    values: dict[str, list[int]] = {}
    for k, v in (bindings or {}).items():
        try:
            values[k] = parse_indices(v)
        except ValueError as exc:
            raise ValueError(f"for {k}: {exc}") from None
    names = []
    for t in texts:
        names += [n for n in placeholders(t) if n not in names]
    unbound = [n for n in names if n not in values]
    if len(unbound) > 1:
        raise ValueError(f"placeholders {', '.join('{' + n + '}' for n in unbound)} have no values; "
                         f"give them with for: {{{unbound[0]}: 1..6, ...}}")
    if unbound:
        name = unbound[0]
        for k, t in enumerate(texts):
            rs = _ranges(t)
            if rs:
                m, idx = rs[0]
                texts[k] = t[:m.start()] + "[{" + name + "}]" + t[m.end():]
                values[name] = idx
                break
        else:
            raise ValueError(f"placeholder {{{name}}} has no values: give them with for: {{{name}: 1..6}} "
                             "or write a range such as [1..6] in the other name")
    unused = [k for k in values if k not in names]
    if unused:
        raise ValueError(f"for {', '.join(unused)}: no placeholder {{{unused[0]}}} in {' / '.join(texts)}")
    order = [n for n in names if n in values]
    total = 1
    for n in order:
        total *= len(values[n])
    if total > MAX_NAMES:
        raise ValueError(f"{' / '.join(texts)} would expand to {total} names; at most {MAX_NAMES}")
    out: list[tuple[str, ...]] = []
    for combo in itertools.product(*(values[n] for n in order)):
        binding = dict(zip(order, combo))
        expanded = [_expand_ranges(substitute(t, binding)) for t in texts]
        counts = {len(e) for e in expanded}
        if len(counts) > 1:
            if len(expanded) == 2 and len(expanded[1]) == 1 and not has_pattern(texts[1]):
                raise ValueError(f"'{texts[0]}' names {len(expanded[0])} but '{texts[1]}' one; write the index "
                                 "in it as a placeholder {i} (e.g. 'strut_{i}.force') or the same range")
            raise ValueError(" but ".join(f"'{t}' expands to {len(e)} names" for t, e in zip(texts, expanded)))
        out.extend(zip(*expanded))
        if len(out) > MAX_NAMES:
            raise ValueError(f"{' / '.join(texts)} would expand to more than {MAX_NAMES} names")
    return out


def _expand_ranges(text: str) -> list[str]:
    rs = _ranges(text)
    total = 1
    for _, idx in rs:
        total *= len(idx)
    if total > MAX_NAMES:
        raise ValueError(f"'{text}' would expand to {total} names; at most {MAX_NAMES}")
    out = [""]
    pos = 0
    for m, idx in rs:
        prefix = text[pos:m.start()]
        out = [o + prefix + f"[{i}]" for o in out for i in idx]
        pos = m.end()
    return [o + text[pos:] for o in out]


def split_endpoint(text: str) -> tuple[str, str]:
    """Split 'unit.variable' into its two parts (ValueError if there is no unit part)."""
    m = _ENDPOINT_RE.match(text.strip())
    if not m:
        raise ValueError(f"'{text}' is not 'unit.variable' (e.g. chassis.hull.z)")
    return m.group("unit"), m.group("var")


def expand_bindings(bindings: Mapping[str, Any] | None) -> list[dict[str, int]]:
    """Every combination of a ``for:`` binding as placeholder -> value (one empty dict if None)."""
    if not bindings:
        return [{}]
    keys = list(bindings)
    vals = [parse_indices(bindings[k]) for k in keys]
    total = 1
    for v in vals:
        total *= len(v)
    if total > MAX_NAMES:
        raise ValueError(f"for {dict(bindings)} has {total} combinations; at most {MAX_NAMES}")
    return [dict(zip(keys, c)) for c in itertools.product(*vals)]

