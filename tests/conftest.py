"""Session-wide test settings.

The test process loads many FMUs (pythonfmu FMI 2.0 and 3.0, the chassis FMU, C FMUs,
ecospy) and never unloads them (fmi-notes: dlclose is unsafe). Seen on a fresh clone: all
tests passed, then the interpreter aborted at exit ("corrupted double-linked list" in a
shared library's exit handler), turning a green run into exit code 134. The process
therefore leaves with os._exit once pytest has reported, skipping the native exit
handlers; the exit status is pytest's own.
"""
from __future__ import annotations

import os
import sys

import pytest

_EXIT_STATUS: list[int] = []


@pytest.hookimpl(trylast=True)
def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if _EXIT_STATUS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
