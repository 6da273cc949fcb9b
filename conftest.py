"""Session-wide test settings (at the repository root: a conftest in tests/ would put tests/
on sys.path, where tests/chassis, tests/cosim and tests/fmus shadow the real packages).

The test process loads many FMUs (pythonfmu FMI 2.0 and 3.0, the chassis FMU, C FMUs,
ecospy) and never unloads them (fmi-notes: dlclose is unsafe). Seen on a fresh clone: all
tests passed, then the interpreter aborted at exit ("corrupted double-linked list" in a
shared library's exit handler), turning a green run into exit code 134. The cause is
pythonfmu's exporter (a second release of its static interpreter state at exit, see
fmus/pythonfmu_exit.py); its fix is installed here for every library the tests load
(also through fmpy directly), at Python exit. As a second guard the process still leaves
with os._exit once pytest has reported, skipping the native exit handlers; the exit
status is pytest's own. Set COSIM_TESTS_NATIVE_EXIT=1 to exit normally (then only the
fix protects the exit; tests/fmus/test_fmu_process_exit.py checks it in subprocesses).
"""
from __future__ import annotations

import os
import sys

import pytest

_EXIT_STATUS: list[int] = []


def pytest_configure(config):
    from cosim.units import fmu_exit

    fmu_exit.install()


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if _EXIT_STATUS and not os.environ.get("COSIM_TESTS_NATIVE_EXIT"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
