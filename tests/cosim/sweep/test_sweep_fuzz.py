"""Fuzzing `cosim sweep` (hypothesis): hostile sweep files and --set values.

Whatever the sweep file and the --set values, the command must end with exit code 0, 1
or 2 (never an exception, which the user sees as a traceback), write nothing outside its
output folder, and stay within a memory bound (an alias bomb of a few hundred bytes must
not grow to gigabytes). The files: YAML dumps of generated sweep mappings (real and
made-up paths, every kind of value), alias bombs, deep nesting, bytes that are not UTF-8;
the bases they name: a real scenario, a missing file, a folder, a bomb, non-UTF-8 bytes.
Sweeps that validate run on the shared cluster, with the fake runner (a case that cannot
read its values fails its row: exit 1) or, with the co-simulation runner, through the
scenario validation of every case and the result folder's checks (the cases themselves
are not run: that is seconds each). The sweep's PNG plots are skipped (seconds per
example; the command catches a plot's failure, so they cannot change the exit code).
Default: a short profile; `-m slow`: a long one.
"""
from __future__ import annotations

import contextlib
import io
import os
import tempfile
import tracemalloc
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from cosim import cli
from fake_runners import base_scenario

MEMORY_LIMIT_B = 300 * 2**20

PATHS = ["units.hydraulics.parameters.pipe_diameter", "units.hydraulics.parameters.pipe_length",
         "units.hydraulics.parameters.lugre_sigma0", "master.end_time_s", "master.macro_step_s", "road.height_m",
         "units.chassis.parameters.hull_mass_kg", "speed_kmh", "events.0.time_s", "units.hydraulics.parameters.nope",
         "units", "master", "a..b", "", "description"]
BASES = ["base.yaml", "missing.yaml", "../outside.yaml", "folder", "bomb.yaml", "latin1.yaml", "/proc/self/status"]
BOMB = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8))

paths = st.sampled_from(PATHS) | st.text(alphabet="abcdeu._[]0123456789*", max_size=24)
scalars = (st.none() | st.booleans() | st.integers(-10**9, 10**9) | st.floats(allow_nan=True, allow_infinity=True)
           | st.text(max_size=12))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                      max_leaves=12)
names = st.sampled_from(["trapezoid", "step", "a b", "../up", ".hidden", ""]) | st.text(max_size=8)


@st.composite
def sweep_mappings(draw) -> dict:
    spec: dict = {}
    if draw(st.booleans()):
        spec["scenarios"] = draw(st.dictionaries(names, st.sampled_from(BASES), max_size=2))
    if draw(st.booleans()):
        spec["set"] = draw(st.dictionaries(paths, values, max_size=3))
    kind = draw(st.sampled_from(["grid", "cases", "both", "none"]))
    if kind in ("grid", "both"):
        spec["grid"] = draw(st.dictionaries(paths, st.lists(values, max_size=3) | values, max_size=2))
    if kind in ("cases", "both"):
        spec["cases"] = draw(st.lists(st.dictionaries(paths, values, max_size=2), max_size=3) | values)
    if draw(st.booleans()):
        spec[draw(st.text(max_size=8))] = draw(values)
    return spec


# a valid sweep now and then, so the run path is fuzzed too
VALID = {"scenarios": {"trapezoid": "base.yaml"},
         "grid": {"units.hydraulics.parameters.pipe_diameter": [0.003, 0.006]}}

sweep_texts = st.one_of(
    sweep_mappings().map(lambda d: yaml.safe_dump(d, allow_unicode=True)),
    st.builds(lambda extra: yaml.safe_dump({**VALID, "set": extra}), st.dictionaries(paths, values, max_size=2)),
    st.just(BOMB + "scenarios: {t: base.yaml}\ngrid: {x.y: [*i]}\n"),
    st.integers(90, 5000).map(lambda n: "scenarios: " + "[" * n + "]" * n),
    st.text(max_size=200),
)
set_items = st.lists(
    st.one_of(st.builds(lambda p, v: f"{p}={yaml.safe_dump(v, default_flow_style=True).strip()}", paths, values),
              st.builds(lambda p, t: f"{p}={t}", paths, st.text(max_size=20)),
              st.sampled_from(["master.end_time_s=[1", "x", "=3", "a=&a [*a]", "master.end_time_s=" + BOMB])),
    max_size=2)


def _files(root: Path) -> set[Path]:
    return {p.relative_to(root) for p in root.rglob("*")}


def _one_sweep(text: str | bytes, sets: list[str], flags: list[str], real_runner: bool, resume: bool,
               monkeypatch: pytest.MonkeyPatch) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        work = root / "work"
        (work / "sweeps").mkdir(parents=True)
        (work / "folder").mkdir()
        (work / "base.yaml").write_text(yaml.safe_dump(base_scenario()))
        (work / "bomb.yaml").write_text(BOMB)
        (work / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
        sweep = work / "sweeps" / "s.yaml"
        for base in ("base.yaml", "bomb.yaml", "latin1.yaml", "folder"):  # the bases sit next to the sweep too
            target = work / "sweeps" / base
            if base == "folder":
                target.mkdir()
            else:
                target.write_bytes((work / base).read_bytes())
        if isinstance(text, bytes):
            sweep.write_bytes(text)
        else:
            sweep.write_text(text, encoding="utf-8")
        before = _files(root)
        out = work / "out"
        argv = ["sweep", str(sweep), "--out", str(out), "--no-progress", *flags]
        for item in sets:
            argv += ["--set", item]
        if resume:
            argv.append("--resume")
        from cosim.sweep import plots

        monkeypatch.setattr(plots, "plot_sweep", lambda out_dir, swept: [])
        if real_runner:  # validate every case as a scenario, check the folder, run nothing
            from cosim.sweep import execute
            from cosim.sweep.results import ResultStore

            def no_run(cases, out_dir, *, swept_paths, resume=False, record=None, **kw):
                ResultStore(out_dir, swept_paths, resume=resume, cases=list(cases), record=record)
                return execute.SweepOutcome(Path(out_dir), [], [], 0.0)

            monkeypatch.setattr(execute, "run_sweep", no_run)
        err = io.StringIO()
        cwd = os.getcwd()
        os.chdir(work)
        tracemalloc.start()
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = cli.main(argv)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
            os.chdir(cwd)
            monkeypatch.undo()
        event(f"exit {code}")
        assert code in (0, 1, 2), (code, err.getvalue())
        assert "Traceback" not in err.getvalue()
        assert peak < MEMORY_LIMIT_B, peak
        outside = {p for p in _files(root) - before if not (root / p).is_relative_to(out)}
        assert outside == set(), outside
        assert sweep.read_bytes() == (text if isinstance(text, bytes) else text.encode("utf-8"))
        return code


def _fuzz(dask_client, monkeypatch, max_examples: int, derandomize: bool) -> set[int]:
    flags = ["--scheduler", dask_client.scheduler.address, "--runner", "fake_runners:echo_runner"]
    codes: set[int] = set()

    @settings(max_examples=max_examples, deadline=None, database=None, derandomize=derandomize,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                     HealthCheck.data_too_large])
    @given(text=sweep_texts | st.binary(max_size=64), sets=set_items, real_runner=st.booleans(),
           resume=st.booleans())
    def check(text, sets, real_runner, resume):
        codes.add(_one_sweep(text, sets, [] if real_runner else flags, real_runner, resume, monkeypatch))

    check()
    return codes


def test_sweep_command_fuzzed_short(dask_client, monkeypatch):
    """A fixed (derandomized) set of examples, which reaches both refusals and runs."""
    codes = _fuzz(dask_client, monkeypatch, max_examples=30, derandomize=True)
    assert 2 in codes and codes & {0, 1}, codes


@pytest.mark.slow
def test_sweep_command_fuzzed_long(dask_client, monkeypatch):
    _fuzz(dask_client, monkeypatch, max_examples=200, derandomize=False)
