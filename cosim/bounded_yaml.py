"""Bounded YAML reading for sweep files, their base scenarios and --set values.

PyYAML refuses nothing by size: an alias bomb (each level a list of aliases to the level
below) is a few hundred bytes as text and as a node graph, but every walker that does not
share the repeated nodes (repr, pydantic validation, JSON output) meets 10^9 values. So the
composed node graph is measured before it is turned into data: its size counted through
every alias (memoised per node, so the count itself is linear in the text) and its depth.
The limits are far above any real file (a sweep file has hundreds of nodes, a scenario
with a long point-list road tens of thousands) and stated in docs/sweeps.md.
Floats: YAML 1.2's forms (``1e-4`` without a dot is a float, as in scenario files).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from cosim.errors import Problem, ScenarioError

__all__ = ["MAX_NODES", "MAX_DEPTH", "Yaml12Loader", "load_bounded", "read_text"]

# nodes after expanding every alias; nesting depth of mappings and lists
MAX_NODES = 1_000_000
MAX_DEPTH = 100


class Yaml12Loader(yaml.SafeLoader):
    """SafeLoader that also reads 1e-4 (no dot) as a float, as YAML 1.2 does."""


Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+][0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def _measure(root: yaml.Node) -> tuple[str, int | None]:
    """('' if within the limits, else what is wrong; its line), walked without recursion."""
    size: dict[int, int] = {}
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    on_path: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        line = node.start_mark.line + 1
        if done:
            size[key] = 1 + sum(size[id(k)] for k in _children(node))
            on_path.discard(key)
            if size[key] > MAX_NODES:
                return (f"more than {MAX_NODES} values once its aliases (*name) are expanded: write the values "
                        "out or use fewer aliases"), line
            continue
        if key in size:
            continue
        if key in on_path:
            return "an alias inside its own anchor (a structure that contains itself)", line
        on_path.add(key)
        stack.append((node, True))
        stack.extend((k, False) for k in _children(node) if id(k) not in size)
    return "", None


def _too_deep(text: str) -> int | None:
    """Line of the first collection nested deeper than MAX_DEPTH (None: within), from
    the event stream: linear and without recursion, unlike PyYAML's composer."""
    level = 0
    for ev in yaml.parse(text, Loader=Yaml12Loader):
        if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            level += 1
            if level > MAX_DEPTH:
                return ev.start_mark.line + 1
        elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            level -= 1
    return None


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for kv in node.value for n in kv]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def load_bounded(text: str, *, where: str, what: str = "") -> Any:
    """The data of YAML ``text``, refused (ScenarioError naming ``where`` and the line)
    when malformed, larger than MAX_NODES with aliases expanded, or deeper than MAX_DEPTH.

    where: the file (or argument) for messages; what: location inside it ('' = the top).
    """
    loader = None
    try:
        loader = Yaml12Loader(text)  # the reader refuses control characters here already
        deep = _too_deep(text)
        if deep is not None:
            raise ScenarioError(where, [Problem(what, f"nested deeper than {MAX_DEPTH} levels", deep)])
        root = loader.get_single_node()
        if root is None:
            return None
        why, line = _measure(root)
        if why:
            raise ScenarioError(where, [Problem(what, why, line)])
        return loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        why = " ".join(s for s in (exc.context, exc.problem) if s)
        raise ScenarioError(where, [Problem(what, f"not valid YAML: {why}", mark.line + 1 if mark else None)]) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(where, [Problem(what, f"not valid YAML: {exc}")]) from None
    finally:
        if loader is not None:
            loader.dispose()


def read_text(path: str | Path, *, where: str, what: str = "") -> str:
    """The UTF-8 text of ``path``; a folder, a missing file or other bytes are a
    ScenarioError naming ``where`` and ``what`` (the location that named the file)."""
    try:
        return Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        why = f"not UTF-8 text (byte {exc.object[exc.start]:#04x} at offset {exc.start})"
    except IsADirectoryError:
        why = "is a folder, not a file"
    except OSError as exc:
        why = exc.strerror or str(exc)
    raise ScenarioError(where, [Problem(what, f"cannot read {path}: {why}")])
