"""Options several sub-commands share: a case runner by name, dotted-path overrides."""
from __future__ import annotations

import importlib
from typing import Any

import yaml

from cosim.errors import BadInput

__all__ = ["load_runner", "parse_overrides"]


def load_runner(spec: str) -> Any:
    """The function MODULE:FUNCTION names (--runner); BadInput if it cannot be imported."""
    mod, _, name = spec.partition(":")
    if not mod or not name:
        raise BadInput(f"--runner {spec!r}: write MODULE:FUNCTION")
    try:
        return getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as exc:
        raise BadInput(f"--runner {spec!r}: {exc}") from None


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """--set PATH=VALUE items as dotted path -> YAML value; BadInput naming a malformed one."""
    out = {}
    for item in items:
        path, eq, text = item.partition("=")
        if not eq or not path.strip():
            raise BadInput(f"--set {item!r}: write PATH=VALUE, e.g. master.end_time_s=5")
        try:
            out[path.strip()] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise BadInput(f"--set {item!r}: the value is not valid YAML ({exc})") from None
    return out
