"""cosim.bounded_yaml: what a sweep file, its bases and --set values may be.

Checked against the stated limits (MAX_NODES values with aliases expanded, MAX_DEPTH
levels) on texts built to sit just inside and just outside them, and against the memory
an alias bomb would need if it were expanded (10^9 values)."""
from __future__ import annotations

import tracemalloc

import pytest

from cosim.bounded_yaml import MAX_DEPTH, MAX_NODES, load_bounded
from cosim.errors import ScenarioError


def _bomb(levels: int, width: int = 9) -> str:
    lines = [f"l0: &l0 [{', '.join(['1'] * width)}]"]
    for i in range(1, levels):
        lines.append(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


def _refused(text: str) -> str:
    with pytest.raises(ScenarioError) as info:
        load_bounded(text, where="s.yaml")
    assert str(info.value).startswith("s.yaml: 1 problem")
    return str(info.value.problems[0])


def test_alias_bomb_is_refused_at_its_line_without_expanding_it():
    tracemalloc.start()
    try:
        msg = _refused(_bomb(9))  # 9^9 = 3.9e8 values if expanded
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert f"more than {MAX_NODES} values" in msg and msg.startswith("line 7:")  # 9^7 > 1e6 first there
    assert peak < 20 * 2**20
    data = load_bounded(_bomb(6), where="s.yaml")  # 9^6 = 531441 values: a legal (if odd) file
    assert len(data["l5"]) == 9 and data["l5"][0] is data["l5"][1]  # aliases stay shared


def test_depth_limit_and_recursive_alias():
    ok = load_bounded("[" * MAX_DEPTH + "]" * MAX_DEPTH, where="s.yaml")
    assert isinstance(ok, list)
    assert "nested deeper than" in _refused("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1))
    assert "nested deeper than" in _refused("x: " + "[" * 5000)  # before PyYAML's recursion would fail
    assert "contains itself" in _refused("a: &a [1, *a]\n")


@pytest.mark.parametrize(("text", "fragment"), [
    ("a: [1\n", "not valid YAML"),
    ("\x1f", "not valid YAML"),
    ("a: 1\n---\nb: 2\n", "not valid YAML"),
])
def test_malformed_text_is_refused_with_its_reason(text, fragment):
    assert fragment in _refused(text)


def test_yaml12_floats():
    assert load_bounded("x: 1e-4\ny: .inf\nz: 3", where="s") == {"x": 1e-4, "y": float("inf"), "z": 3}
