"""Fuzzing `cosim check` with hypothesis: mutated valid scenarios and random YAML text.

Whatever the file, the command must end in exit 0 (valid), 1 or 2 (a located error), print
no traceback, stay within bounded memory (tracemalloc peak) and write nothing (the folder
holds only the scenario afterwards). The valid base is the per-cylinder case (six
instances of the plain-C one-strut FMU and the chassis), so every layer is exercised:
the bounded loader, the schema, the cross-section pass, the unit builds, the references.
Cheap in the default suite (a few dozen files); ``-m slow`` runs the long profile.
"""
from __future__ import annotations

import contextlib
import io
import sys
import tempfile
import tracemalloc
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
from vendor_fmus import ONE_STRUT_MAPPING, build_one_strut  # noqa: E402

from cosim.cli import main  # noqa: E402

MEMORY_LIMIT_BYTES = 150e6


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> dict:
    fmu = build_one_strut(tmp_path_factory.mktemp("fuzz_fmu"))
    return {
        "units": {"strut{i}": {"for": {"i": "1..6"}, "type": "fmu", "path": str(fmu),
                               "parameters": {"precharge_pressure": 5.875}, "mapping": dict(ONE_STRUT_MAPPING)},
                  "chassis": {"type": "pybullet", "parameters": {"static_compression_m": 0.0195}}},
        "connections": ["default"],
        "hold": [],
        "master": {"algorithm": "gauss-seidel", "macro_step_s": 1e-3, "end_time_s": 1.0},
        "road": {"type": "trapezoid", "start_x_m": 0.5},
        "events": [{"time_s": 0.0, "set": {"chassis.tension.force": 9000.0}}],
        "outputs": {"variables": ["chassis.hull.z", "strut1.cylinder[1].force"], "ride_window_s": [0.1, None]},
    }


scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=20), st.sampled_from(["1..99999999", "[1..6]", "{i}", "default", "builtin",
                                                           "chassis.hull.z", "*", "..", "strut{i}.x", ".inf"]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                        st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=12)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


@st.composite
def mutated(draw, base: dict):
    import copy

    data = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        path = draw(st.sampled_from(paths))
        parent = data
        for k in path[:-1]:
            parent = parent[k]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "delete":
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=10))] = draw(values)
        else:
            parent[path[-1]] = draw(values)
    return data


def run_check(text: str) -> tuple[int, str]:
    """`cosim check` on text in a fresh folder: (exit code, stderr); asserts memory and no writes."""
    with tempfile.TemporaryDirectory(prefix="cosim-fuzz-") as d:
        p = Path(d) / "s.yaml"
        p.write_text(text, encoding="utf-8", errors="replace")
        err, out = io.StringIO(), io.StringIO()
        tracemalloc.start()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
                code = main(["check", str(p)])
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert sorted(x.name for x in Path(d).iterdir()) == ["s.yaml"]
    assert peak < MEMORY_LIMIT_BYTES, peak
    return code, err.getvalue()


def _assert_clean(code: int, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err, err
    if code == 2:
        assert "problem(s)" in err or "error:" in err, err


FAST = settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow])
LONG = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                          HealthCheck.too_slow])


def test_the_base_is_valid(base):
    code, err = run_check(yaml.safe_dump(base))
    assert code == 0, err


@FAST
@given(data=st.data())
def test_mutated_scenarios(base, data):
    d = data.draw(mutated(base))
    _assert_clean(*run_check(yaml.safe_dump(d, allow_unicode=True)))


@FAST
@given(text=st.text(max_size=300))
def test_random_text(text):
    _assert_clean(*run_check(text))


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_mutated_scenarios_long(base, data):
    d = data.draw(mutated(base))
    _assert_clean(*run_check(yaml.safe_dump(d, allow_unicode=True)))


@pytest.mark.slow
@LONG
@given(text=st.text(max_size=2000))
def test_random_text_long(text):
    _assert_clean(*run_check(text))
