"""Expanding a sweep file into cases: one scenario (plain data) per base and value set.

Dotted paths address the scenario's data as loaded from YAML: mapping keys, and
integer segments for list items. A path must exist in the base scenario (the base
states the nominal value the sweep departs from), except where a ``known_keys`` hook
vouches for a missing key (a schema field or an FMU parameter the base leaves at its
default; missing mappings on the way are created). A bad path is rejected with the
valid choices at the level where it went wrong. Values are copied in as given (SI units, whatever the field takes).
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from cosim.bounded_yaml import load_bounded, read_text
from cosim.errors import Problem, ScenarioError
from cosim.sweep.spec import SweepSpec, load_sweep

__all__ = [
    "Case",
    "KnownKeys",
    "expand",
    "expand_file",
    "load_bases",
    "get_path",
    "set_path",
    "case_id",
    "format_value",
]

# (base scenario data, the path segments of a mapping) -> extra keys valid under it
KnownKeys = Callable[[Mapping[str, Any], tuple[str, ...]], Iterable[str]]


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    scenario: the base scenario's name (the sweep.csv 'scenario' column); values: swept
    dotted path -> value; data: the whole scenario (base + set + values) as plain data;
    source: the base scenario file (relative paths inside it are relative to its
    folder); case_id: the case's folder name, stable across runs (used by --resume).
    """

    scenario: str
    values: dict[str, Any]
    data: dict[str, Any] = field(repr=False)
    source: Path | None
    case_id: str


class _BadPath(Exception):
    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


def _step(node: Any, seg: str, here: str) -> Any:
    if isinstance(node, Mapping):
        if seg in node:
            return node[seg]
        choices = ", ".join(str(k) for k in node) or "(none: empty mapping)"
        raise _BadPath(f"no {seg!r} under {here or 'the scenario top level'}; valid choices there: {choices}")
    if isinstance(node, list):
        if re.fullmatch(r"\d+", seg) and int(seg) < len(node):
            return node[int(seg)]
        raise _BadPath(f"{here} is a list of {len(node)}: {seg!r} must be an index 0..{len(node) - 1}")
    raise _BadPath(f"{here} is a value ({node!r}), not a mapping or list: nothing under it to address with {seg!r}")


def get_path(data: Mapping[str, Any], path: str) -> Any:
    """The value at dotted ``path`` in ``data``; ValueError naming the valid choices."""
    node: Any = data
    segs = path.split(".")
    for i, seg in enumerate(segs):
        try:
            node = _step(node, seg, ".".join(segs[:i]))
        except _BadPath as exc:
            raise ValueError(exc.message) from None
    return node


def _check(data: Mapping[str, Any], path: str, known_keys: KnownKeys | None) -> None:
    segs = path.split(".")
    node: Any = data
    for i, seg in enumerate(segs):
        here = ".".join(segs[:i])
        try:
            node = _step(node, seg, here)
        except _BadPath as exc:
            if isinstance(node, Mapping) and known_keys is not None:
                extra = sorted(set(known_keys(data, tuple(segs[:i]))))
                if seg in extra:
                    node = {}  # a field the base leaves at its default: created when set
                    continue
                if extra:
                    choices = sorted({*map(str, node), *extra})
                    raise ValueError(
                        f"no {seg!r} under {here or 'the scenario top level'}; valid choices there: {', '.join(choices)}"
                    ) from None
            raise ValueError(exc.message) from None


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set dotted ``path`` in ``data`` in place, creating missing mappings on the way;
    ValueError (as get_path's) where a list is met with a segment that is not one of its
    indices (e.g. a path under a list an earlier ``set`` value put there)."""
    segs = path.split(".")
    node: Any = data
    for i, seg in enumerate(segs):
        if isinstance(node, list):
            try:
                item = _step(node, seg, ".".join(segs[:i]))
            except _BadPath as exc:
                raise ValueError(exc.message) from None
            if i == len(segs) - 1:
                node[int(seg)] = value
            else:
                node = item
        elif i == len(segs) - 1:
            node[seg] = value
        else:
            if not isinstance(node.get(seg), (dict, list)):
                node[seg] = {}
            node = node[seg]


def format_value(value: Any) -> str:
    """A value as written in case ids and sweep.csv: floats round-trip (repr)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    return yaml.safe_dump(value, default_flow_style=True).strip()


def _short_names(paths: list[str]) -> dict[str, str]:
    """Shortest unique dotted suffix of each path (for readable folder names)."""
    out = {}
    for p in paths:
        segs = p.split(".")
        for n in range(1, len(segs) + 1):
            cand = ".".join(segs[-n:])
            if sum(1 for q in paths if q == cand or q.endswith("." + cand)) == 1:
                out[p] = cand
                break
        else:
            out[p] = p
    return out


def case_id(scenario: str, values: Mapping[str, Any]) -> str:
    """Folder name of a case: ``scenario__name=value__...``, filesystem-safe, stable."""
    short = _short_names(list(values))
    parts = [scenario] + [f"{short[p]}={format_value(v)}" for p, v in values.items()]
    name = re.sub(r"[^A-Za-z0-9._=+-]", "_", "__".join(parts))
    if len(name) > 120:
        digest = hashlib.sha1(name.encode()).hexdigest()[:10]
        name = f"{name[:100]}__{digest}"
    return name


def _value_sets(spec: SweepSpec) -> list[dict[str, Any]]:
    if spec.grid is not None:
        paths = list(spec.grid)
        return [dict(zip(paths, combo)) for combo in itertools.product(*(spec.grid[p] for p in paths))]
    return [dict(c) for c in spec.cases or []]


def expand(
    spec: SweepSpec,
    bases: Mapping[str, Mapping[str, Any]],
    *,
    sources: Mapping[str, Path] | None = None,
    where: str = "<sweep>",
    known_keys: KnownKeys | None = None,
) -> list[Case]:
    """Every case of ``spec``: for each base scenario (in file order), each value set.

    bases: scenario name -> its data (as loaded from YAML); sources: name -> file;
    where: the sweep file (for messages); known_keys: optional hook naming extra keys
    valid under a mapping. Raises ScenarioError listing every bad path.
    """
    problems: list[Problem] = []
    for name, base in bases.items():
        for section, paths in (("set", list(spec.set)), ("grid" if spec.grid is not None else "cases", spec.swept_paths())):
            for p in paths:
                try:
                    _check(base, p, known_keys)
                except ValueError as exc:
                    problems.append(Problem(f"{section}.{p}", f"in scenario {name!r}: {exc}"))
    if problems:
        raise ScenarioError(where, problems)

    cases = []
    swept = "grid" if spec.grid is not None else "cases"
    for name, base in bases.items():
        for values in _value_sets(spec):
            data = copy.deepcopy(dict(base))
            for section, items in (("set", spec.set.items()), (swept, values.items())):
                for p, v in items:
                    try:
                        set_path(data, p, copy.deepcopy(v))
                    except ValueError as exc:  # a path through what an earlier set value replaced
                        problems.append(Problem(f"{section}.{p}", f"in scenario {name!r}, after set: {exc}"))
            src = sources.get(name) if sources else None
            cases.append(Case(scenario=name, values=values, data=data, source=src, case_id=case_id(name, values)))
    if problems:
        raise ScenarioError(where, list({(q.location, q.message): q for q in problems}.values()))
    ids = [c.case_id for c in cases]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ScenarioError(where, [Problem("", f"two cases would share a result folder: {dup}")])
    return cases


def _load_base(path: Path, where: str, name: str) -> dict[str, Any]:
    text = read_text(path, where=where, what=f"scenarios.{name}")
    try:
        data = load_bounded(text, where=str(path))
    except ScenarioError as exc:
        raise ScenarioError(where, [Problem(f"scenarios.{name}", f"{path}: {p}") for p in exc.problems]) from None
    if not isinstance(data, dict):
        raise ScenarioError(where, [Problem(f"scenarios.{name}", f"{path} is not a mapping")])
    return data


def load_bases(spec: SweepSpec, sweep_path: str | Path) -> tuple[dict[str, dict[str, Any]], dict[str, Path]]:
    """The base scenarios' data and files (paths relative to the sweep file)."""
    folder = Path(sweep_path).resolve().parent
    sources = {name: (folder / rel).resolve() for name, rel in spec.scenarios.items()}
    bases = {name: _load_base(src, str(sweep_path), name) for name, src in sources.items()}
    return bases, sources


def expand_file(
    path: str | Path, *, known_keys: KnownKeys | None = None
) -> tuple[SweepSpec, list[Case]]:
    """Load a sweep file and its base scenarios (relative to it) and expand it."""
    spec = load_sweep(path)
    bases, sources = load_bases(spec, path)
    return spec, expand(spec, bases, sources=sources, where=str(path), known_keys=known_keys)
