"""Processes that ran pythonfmu FMUs exit cleanly (fmus/pythonfmu_exit.py: installed by
cosim.units.fmu for the master and by our FMUs' slaves for any Python host).

Root cause of the "corrupted double-linked list" abort at exit (exit code 134): the
pythonfmu/pythonfmu3 exporter releases its static interpreter state twice when a process
exits with the library loaded (once from exit()'s __cxa_atexit destructors, then again in
onLibraryUnload from _dl_fini, on the freed block). Measured before the fix: a host that
only set up, stepped (20 x 1 ms) and terminated the chassis FMU aborted 19 times in 20
through cosim.units.fmu, 7 in 16 through plain fmpy.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "vendor"))
from vendor_fmus import isolated_build  # noqa: E402

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ELF exit handlers (Linux)")

HOST = r'''
import sys
from cosim.units.fmu import FMUUnit
for i, path in enumerate(sys.argv[1:]):
    u = FMUUnit(path, name=f"u{i}")
    u.setup(0.0); u.initialize()
    for n in range(20):
        u.step(n * 1e-3, 1e-3)
    u.terminate()
print("ran", len(sys.argv) - 1, flush=True)
'''  # and leaves through the normal interpreter exit (no os._exit)


@pytest.fixture(scope="module")
def chassis_fmu(tmp_path_factory) -> Path:
    from chassis import ChassisParameters, Road
    from fmus.chassis_fmu import build_chassis_fmu_isolated

    return build_chassis_fmu_isolated(tmp_path_factory.mktemp("exit_chfmu"), params=ChassisParameters(speed_m_per_s=1 / 3.6),
                                      road=Road(kind="trapezoid"))


def _run_hosts(tmp_path: Path, fmus: list[Path], n: int) -> list[tuple[int, str]]:
    script = tmp_path / "host.py"
    script.write_text(HOST)
    out = []
    for _ in range(n):
        res = subprocess.run([sys.executable, str(script), *map(str, fmus)], capture_output=True, text=True, timeout=300)
        out.append((res.returncode, res.stderr[-300:]))
    return out


def test_chassis_fmu_host_exits_cleanly(chassis_fmu, tmp_path):
    """Five normal exits after running the chassis FMU: before the fix 19 in 20 such
    processes aborted (exit 134), so five clean ones by chance had probability ~3e-7."""
    runs = _run_hosts(tmp_path, [chassis_fmu], 5)
    assert [c for c, _ in runs] == [0] * 5, runs


FMPY_HOST = r'''
import sys
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
p = sys.argv[1]
md = read_model_description(p); d = extract(p)
f = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
f.instantiate(); f.setupExperiment(startTime=0.0); f.enterInitializationMode(); f.exitInitializationMode()
for n in range(20):
    f.doStep(currentCommunicationPoint=n * 1e-3, communicationStepSize=1e-3)
f.terminate(); f.fmi2FreeInstance(f.component)
'''  # no cosim import; the library stays loaded until exit (heap-layout sensitive: kept as measured)


def test_chassis_fmu_under_plain_fmpy_exits_cleanly(chassis_fmu, tmp_path):
    """The FMU carries the fix (its slave installs it): eight clean exits of a plain fmpy
    host (no cosim); with the FMU built before the fix this host aborted 7 times in 16
    (eight clean exits by chance: (9/16)^8 ~ 1 %)."""
    script = tmp_path / "fmpy_host.py"
    script.write_text(FMPY_HOST)
    runs = []
    env = dict(os.environ, TMPDIR=str(tmp_path))  # fmpy extracts into a mkdtemp folder
    for _ in range(8):
        res = subprocess.run([sys.executable, str(script), str(chassis_fmu)], capture_output=True, text=True,
                             timeout=300, env=env)
        runs.append((res.returncode, res.stderr[-300:]))
    assert [c for c, _ in runs] == [0] * 8, runs


def test_embedded_python_is_left_alone(monkeypatch):
    """Python embedded by a C/C++ master (pythonfmu's own Py_Initialize: sys.orig_argv is
    empty) finalizes from pythonfmu's PyState teardown: the slaves install nothing there."""
    import atexit

    from fmus import pythonfmu_exit

    registered = []
    monkeypatch.setattr(pythonfmu_exit, "_INSTALLED", False)
    monkeypatch.setattr(atexit, "register", lambda fn, *a, **k: registered.append(fn))
    monkeypatch.setattr(sys, "orig_argv", [])
    assert pythonfmu_exit.install_for_python_host() is False and registered == []
    monkeypatch.setattr(sys, "orig_argv", ["python", "host.py"])
    assert pythonfmu_exit.install_for_python_host() is True and registered == [pythonfmu_exit.release_pythonfmu_states]


@pytest.mark.slow
def test_all_our_pythonfmu_fmus_in_one_host_exit_cleanly(chassis_fmu, tmp_path):
    """FMI 2.0, FMI 3.0 and chassis FMU in one process, 20 normal exits."""
    runs = _run_hosts(tmp_path, [isolated_build("hydro"), isolated_build("hydro3"), chassis_fmu], 20)
    assert [c for c, _ in runs] == [0] * 20, runs


MECHANISM = r'''
import ctypes, subprocess, sys
from cosim.units.fmu import FMUUnit
from cosim.units import fmu_exit

def symbols(path):
    out = subprocess.run(["readelf", "-Ws", path], capture_output=True, text=True, check=True).stdout
    syms = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) >= 8 and f[7] in ("finalizePythonInterpreter", "_ZN12_GLOBAL__N_17pyStateE"):
            syms[f[7]] = int(f[1], 16)
    return syms

def py_state_words(path, fn):
    s = symbols(path)  # the static shared_ptr<PyState> (two pointers) next to the exported function
    base = ctypes.cast(fn, ctypes.c_void_p).value - s["finalizePythonInterpreter"]
    return ctypes.cast(base + s["_ZN12_GLOBAL__N_17pyStateE"], ctypes.POINTER(ctypes.c_void_p * 2)).contents[:]

units = [FMUUnit(p, name=f"u{i}") for i, p in enumerate(sys.argv[1:])]
for u in units:
    u.setup(0.0); u.initialize(); u.step(0.0, 1e-3); u.terminate()
libs = fmu_exit.loaded_pythonfmu_libraries()
before = [py_state_words(p, fn) for p, fn in libs]
n = fmu_exit.release_pythonfmu_states()
after = [py_state_words(p, fn) for p, fn in libs]
again = FMUUnit(sys.argv[1], name="again")  # still usable: the library makes a new state
again.setup(0.0); again.initialize(); again.step(0.0, 1e-3); again.terminate()
fmu_exit.release_pythonfmu_states()
print(len(libs), n, all(all(w) for w in before), all(not any(w) for w in after), flush=True)
'''


@pytest.mark.skipif(shutil.which("readelf") is None, reason="needs readelf (binutils)")
def test_release_empties_each_librarys_state(tmp_path):
    """Deterministic view of the mechanism: after our FMI 2.0 and FMI 3.0 FMUs ran, both
    libraries hold a PyState; release_pythonfmu_states empties both static shared_ptrs (so
    nothing is left to release twice at exit), and a later instance still works."""
    script = tmp_path / "mechanism.py"
    script.write_text(MECHANISM)
    res = subprocess.run([sys.executable, str(script), str(isolated_build("hydro")), str(isolated_build("hydro3"))],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split()[-4:] == ["2", "2", "True", "True"], res.stdout


def test_no_pythonfmu_library_no_call():
    """In a process without pythonfmu libraries the release finds nothing (and does nothing)."""
    code = "from cosim.units import fmu_exit; print(fmu_exit.release_pythonfmu_states())"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "0", res
