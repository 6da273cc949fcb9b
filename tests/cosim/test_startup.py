"""Start-up cuts: numba's BLAS check without scipy.linalg, one parse of a model description."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

_PROBE = r"""
import json, sys
from cosim.startup import light_blas_check
ok = light_blas_check()
import numba.np.arraymath as am
import numba.np.linalg as nl
before = "scipy.linalg" in sys.modules
nl.ensure_blas()  # what numba's np.dot support checks
import scipy.linalg
import scipy.linalg.cython_blas as cb
print(json.dumps({"registered": ok, "have_blas": am._HAVE_BLAS, "scipy_linalg_before": before,
                  "same_module": cb is sys.modules["scipy.linalg.cython_blas"],
                  "lu": scipy.linalg.lu_factor([[2.0, 1.0], [1.0, 3.0]])[0].tolist()}))
"""


def test_numba_finds_blas_without_scipy_linalg_and_scipy_still_imports_after():
    """In a fresh process: numba's BLAS check passes (np.dot support kept) while scipy.linalg
    stays unimported; importing scipy.linalg afterwards works and shares the registered module
    (its LU factorisation of a 2x2 matrix equals the hand result)."""
    res = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["registered"] and got["have_blas"] and not got["scipy_linalg_before"] and got["same_module"]
    assert got["lu"] == [[2.0, 1.0], [0.5, 2.5]]


def test_light_blas_check_leaves_a_process_that_already_loaded_numba_alone():
    res = subprocess.run([sys.executable, "-c", "import numba.np.arraymath; from cosim.startup import light_blas_check;"
                          " print(light_blas_check())"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert res.returncode == 0 and res.stdout.strip().splitlines()[-1] == "True"  # numba imported it the usual way


def test_a_model_description_is_parsed_once_per_file_version(tmp_path, monkeypatch):
    """The scenario check, the binary check and the unit all ask for the description: fmpy parses
    the file once; the file touched (a new version: mtime) is parsed again."""
    import os
    import shutil

    import fmpy

    from cosim.fmi import description
    from cosim.units.fmu_spec import builtin_fmu_path

    path = Path(shutil.copy(builtin_fmu_path(), tmp_path / "h.fmu"))
    calls = []
    real = fmpy.read_model_description
    monkeypatch.setattr(fmpy, "read_model_description", lambda *a, **k: calls.append(a) or real(*a, **k))
    description.read_description(path, need_binary=False)
    description.read_description(path, need_binary=True)
    assert description.fmu_problem(path) is None
    assert len(calls) == 1
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    description.read_description(path)
    assert len(calls) == 2


_UNUSED_ON_A_BAND_RUN = [
    "chassis.track_chain", "chassis.chain_dynamics",  # the chain track's modules
    "cosim.units.mapped",  # a vendor FMU's mapping
    "fmus.examples",  # building example FMUs
    "tqdm",  # the progress bar (--no-progress)
    "scipy.linalg", "pandas", "matplotlib",  # cosim.startup; reading results; plots (--no-plots)
]


_ONE_STEP_PROBE = r"""
import json, sys
import cosim.cli as cli
run_main = cli.main
def main_then_report():
    rc = run_main()
    from threadpoolctl import threadpool_info
    import gc
    print(json.dumps({"rc": rc, "modules": sorted(sys.modules), "gc": [gc.isenabled(), gc.get_freeze_count()],
                      "blas_threads": [p["num_threads"] for p in threadpool_info() if p["internal_api"] == "openblas"]}))
    return rc
cli.main = main_then_report
cli.entry()  # as the `cosim` console script runs
"""


def test_a_one_step_band_run_imports_nothing_it_does_not_use(tmp_path):
    """`cosim run` of the shipped trapezoid (band track, builtin FMU, --no-plots --no-progress)
    for one macro step, in a fresh process through the console script's entry (env without a
    BLAS thread count): it completes; none of the modules above nor another command's module
    was imported (each costs start-up time a run does not use); every OpenBLAS loaded (numpy's,
    scipy's) runs one thread (the entry set it before numpy loaded); the garbage collector paused
    for the start-up is on again afterwards with nothing left frozen."""
    import os

    from cosim.cli import COMMAND_MODULES
    from cosim.units.fmu_spec import builtin_fmu_path

    builtin_fmu_path()  # built here if need be (a build imports what a run must not)
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")}
    res = subprocess.run([sys.executable, "-c", _ONE_STEP_PROBE, "run", str(ROOT / "scenarios" / "trapezoid.yaml"),
                          "--set", "master.end_time_s=0.00025", "--out", str(tmp_path / "r"), "--no-plots",
                          "--no-progress"], capture_output=True, text=True, cwd=ROOT, env=env, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["rc"] == 0 and json.loads((tmp_path / "r" / "summary.json").read_text())["steps"] == 1
    unused = set(_UNUSED_ON_A_BAND_RUN) | (set(COMMAND_MODULES) - {"cosim.commands.run"})
    assert sorted(unused & set(got["modules"])) == []
    assert got["blas_threads"] and set(got["blas_threads"]) == {1}
    assert got["gc"] == [True, 0]


@pytest.fixture
def collector_state():
    """The test process's collector as it was, whatever a test below leaves."""
    import gc

    was = gc.isenabled()
    yield
    gc.unfreeze()
    (gc.enable if was else gc.disable)()


class _Info:
    columns = ["time"]


def test_collector_paused_until_the_run_starts_then_frozen_until_it_finishes(collector_state):
    """Paused at construction; at the run's start enabled with what is alive frozen (the loop's
    collections skip it); at its finish nothing stays frozen; resume after that changes nothing."""
    import gc

    from cosim.startup import CollectorPaused

    gc.enable()
    c = CollectorPaused()
    assert not gc.isenabled() and c.needs(["time"]) == []
    c.start(_Info())
    assert gc.isenabled() and gc.get_freeze_count() > 0
    c.observe_block(None)
    c.finish(None)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    c.resume()
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_collector_paused_for_a_run_that_never_starts_and_left_as_the_caller_had_it(collector_state):
    """A run refused before its start: resume re-enables; a collector the caller had disabled
    stays disabled; objects the caller froze stay frozen (their freeze is not undone)."""
    import gc

    from cosim.startup import CollectorPaused

    gc.enable()
    c = CollectorPaused()
    c.resume()
    assert gc.isenabled() and gc.get_freeze_count() == 0
    gc.disable()
    c = CollectorPaused()
    c.start(_Info())
    c.finish(None)
    assert not gc.isenabled()
    gc.enable()
    theirs = [[]]
    gc.freeze()
    c = CollectorPaused()
    c.start(_Info())
    c.finish(None)
    assert gc.isenabled() and not any(o is theirs for o in gc.get_objects())  # still in the permanent generation
