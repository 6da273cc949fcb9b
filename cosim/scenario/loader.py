"""Reading a scenario file: bounded YAML, the line of every key, validation with every problem located.

:class:`ScenarioYamlLoader` is cosim.bounded_yaml.Yaml12Loader (YAML 1.2 floats: ``1e-4`` without
a dot) and bounds that no real scenario reaches but that keep a few hostile bytes from
taking the machine (PyYAML bounds nothing itself):

* the file: at most :data:`MAX_FILE_BYTES`;
* nesting: at most :data:`MAX_DEPTH` levels (PyYAML's composer recurses per level: a
  file nested 3000 deep is a RecursionError);
* nodes: at most :data:`MAX_NODES` composed, :data:`MAX_ALIASES` alias uses, and
  :data:`MAX_EXPANDED` nodes once aliases are expanded (an "alias bomb" of 7 levels in
  2.3 kB stands for billions of nodes; validation walks the expanded data); a recursive
  alias (an anchor used inside itself) is refused.

Each bound passed is a :class:`cosim.errors.ScenarioError` (exit 2) naming the file,
the line and the limit. :func:`load_yaml` also maps every key path to its line (each
node visited once, aliases not re-walked) and reports duplicate keys.
:func:`load_scenario` reads and validates a scenario file; :func:`parse_value` reads a
``--set`` value with the same loader.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from cosim.bounded_yaml import Yaml12Loader
from cosim.errors import Problem, ScenarioError
from cosim.scenario.source import SourceMap, format_location

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "MAX_ALIASES",
    "MAX_EXPANDED",
    "ScenarioYamlLoader",
    "YamlLimitError",
    "load_yaml",
    "parse_value",
    "validate_scenario",
    "scenario_from_dict",
    "load_scenario",
]

MAX_FILE_BYTES = 8 * 1024 * 1024
MAX_DEPTH = 64
MAX_NODES = 200_000
MAX_ALIASES = 1000
MAX_EXPANDED = 200_000


class YamlLimitError(yaml.MarkedYAMLError):
    """A bound of ScenarioYamlLoader was passed (the mark says where)."""


class ScenarioYamlLoader(Yaml12Loader):
    """Yaml12Loader (YAML 1.2 floats) with the bounds of the module docstring."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0
        self._aliases = 0

    def _limit(self, what: str) -> YamlLimitError:
        mark = self.peek_event().start_mark if self.check_event() else None
        return YamlLimitError(None, None, what, mark)

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise self._limit(f"more than {MAX_ALIASES} aliases (*name); a scenario needs far fewer")
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise self._limit(f"more than {MAX_NODES} YAML nodes; a scenario needs far fewer")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise self._limit(f"nested deeper than {MAX_DEPTH} levels; a scenario needs far fewer")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def compose_document(self) -> Any:
        node = super().compose_document()
        if node is not None:
            expanded_size(node)
        return node


def expanded_size(root: yaml.Node) -> int:
    """Nodes the document holds with every alias expanded; YamlLimitError beyond MAX_EXPANDED
    or for a recursive alias. Each distinct node is sized once (depth is bounded by the composer)."""
    sizes: dict[int, int] = {}
    busy: set[int] = set()

    def size(node: yaml.Node) -> int:
        k = id(node)
        got = sizes.get(k)
        if got is not None:
            return got
        if k in busy:
            raise YamlLimitError(None, None, "an alias refers to the node that contains it (recursive)",
                                 node.start_mark)
        busy.add(k)
        n = 1
        if isinstance(node, yaml.MappingNode):
            for a, b in node.value:
                n += size(a) + size(b)
                if n > MAX_EXPANDED:
                    break
        elif isinstance(node, yaml.SequenceNode):
            for a in node.value:
                n += size(a)
                if n > MAX_EXPANDED:
                    break
        busy.discard(k)
        if n > MAX_EXPANDED:
            raise YamlLimitError(None, None, f"the document expands to more than {MAX_EXPANDED} nodes once its "
                                 "aliases are expanded; a scenario needs far fewer", node.start_mark)
        sizes[k] = n
        return n

    return size(root)


def _line_map(root: yaml.Node) -> tuple[dict[tuple, int], list[Problem]]:
    """Line of every key path (each node walked once) and the duplicate keys."""
    lines: dict[tuple, int] = {}
    dups: list[Problem] = []
    seen_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, tuple]] = [(root, ())]
    while stack:
        node, loc = stack.pop()
        lines.setdefault(loc, node.start_mark.line + 1)
        if id(node) in seen_nodes:
            continue  # an alias: its inside was mapped where the anchor is
        seen_nodes.add(id(node))
        if isinstance(node, yaml.MappingNode):
            keys: dict[Any, int] = {}
            for k, v in node.value:
                key = k.value if isinstance(k, yaml.ScalarNode) else str(k.start_mark)
                line = k.start_mark.line + 1
                if key in keys:
                    dups.append(Problem(format_location(loc + (key,)), f"duplicate key (first at line {keys[key]})", line))
                keys[key] = line
                lines[loc + (key,)] = line  # the key's own line reads best in messages
                stack.append((v, loc + (key,)))
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                stack.append((v, loc + (i,)))
    return lines, dups


def _yaml_problem(shown: str, exc: yaml.YAMLError) -> ScenarioError:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        what = " ".join(s for s in (exc.context, exc.problem) if s)
        label = "too large" if isinstance(exc, YamlLimitError) else "malformed YAML"
        return ScenarioError(shown, [Problem("", f"{label}: {what}", mark.line + 1 if mark else None)])
    return ScenarioError(shown, [Problem("", f"malformed YAML: {exc}")])


def load_yaml(path: Path | str) -> tuple[Any, SourceMap, list[Problem]]:
    """(data, source map, duplicate-key problems) of a YAML file; ScenarioError (exit 2) if
    it cannot be read, is malformed, empty, or passes a bound."""
    path = Path(path)
    shown = str(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(shown, [Problem("", f"the file is {size} bytes; a scenario is at most {MAX_FILE_BYTES}")])
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(shown, [Problem("", "file not found")]) from None
    except IsADirectoryError:
        raise ScenarioError(shown, [Problem("", "is a folder; give the scenario's .yaml file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(shown, [Problem("", f"cannot read: {exc}")]) from None
    loader = None
    try:
        loader = ScenarioYamlLoader(text)  # (its reader already refuses some characters)
        node = loader.get_single_node()
        if node is None:
            raise ScenarioError(shown, [Problem("", "the file is empty; a scenario needs at least master and road")])
        lines, dups = _line_map(node)
        data = loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise _yaml_problem(shown, exc) from None
    except RecursionError:  # a guard: MAX_DEPTH keeps PyYAML's recursion far from Python's limit
        raise ScenarioError(shown, [Problem("", f"too large: nested too deeply (limit {MAX_DEPTH} levels)")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, SourceMap(path=shown, lines=lines), dups


def parse_value(text: str, where: str) -> Any:
    """A YAML value (e.g. of ``--set KEY=VALUE``) read with the bounded loader; ScenarioError naming where."""
    loader = None
    try:
        loader = ScenarioYamlLoader(text)
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise _yaml_problem(where, exc) from None
    finally:
        if loader is not None:
            loader.dispose()


def validate_scenario(data: Any, *, base_dir: Path | str | None = None, source: SourceMap | None = None,
                      where: str | None = None, shortened: bool = False) -> Any:
    """Validate parsed scenario data in two complete passes: the schema, then the sections
    against each other (cosim.scenario.structure). Relative paths resolve against base_dir
    (default: cwd); shortened: the end time was overridden (events after it are left out).
    Raises ScenarioError listing every problem of the first pass that has any."""
    from pydantic import ValidationError

    from cosim.scenario.schema import Scenario
    from cosim.scenario.source import located, problems_from_validation

    src = source or SourceMap()
    shown = where or src.path
    if not isinstance(data, dict):
        raise ScenarioError(shown, [Problem("", f"a scenario is a mapping of sections, got {type(data).__name__}",
                                            src.line(()))])
    base = Path(base_dir) if base_dir is not None else None
    try:
        sc = Scenario.model_validate(data, context={"base_dir": base})
    except ValidationError as exc:
        raise ScenarioError(shown, problems_from_validation(exc, src, data, Scenario)) from None
    sc._source = src
    sc._base_dir = base
    problems = [located(src, loc, msg) for loc, msg in sc.structure_problems(shortened=shortened)]
    if problems:
        raise ScenarioError(shown, problems)
    return sc


def scenario_from_dict(data: Any, *, base_dir: Path | str | None = None, source: SourceMap | None = None) -> Any:
    """Validate a parsed scenario; relative paths resolve against base_dir (default: cwd).

    Raises ScenarioError listing every problem found (schema first, then cross-section).
    """
    return validate_scenario(data, base_dir=base_dir, source=source)


def load_scenario(path: Path | str) -> Any:
    """Read and validate a scenario YAML file (bounded, every problem with its line); the
    references into the units' variables are checked when the units are built
    (cosim.scenario.assemble). Raises ScenarioError (exit 2)."""
    path = Path(path)
    data, src, dups = load_yaml(path)
    try:
        sc = validate_scenario(data, base_dir=path.resolve().parent, source=src)
    except ScenarioError as exc:
        raise ScenarioError(str(path), dups + exc.problems) from None
    if dups:
        raise ScenarioError(str(path), dups)
    return sc
