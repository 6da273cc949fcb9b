"""Release pythonfmu's interpreter state before the process exits (Linux).

Dependency-free: bundled into our FMUs' resources (as ``pythonfmu_exit.py``; the slaves call
:func:`install_for_python_host`) and used by the master (``cosim.units.fmu_exit``).

The root cause of the "corrupted double-linked list" abort (exit 134) seen at the exit of
processes that ran pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0) FMUs, e.g. the test
process: both exporters' libpythonfmu-export keep a static
``std::shared_ptr<pythonfmu::PyState> pyState`` (created by the first instantiate) and a
library destructor ``__attribute__((destructor)) onLibraryUnload()`` that runs
``finalizePythonInterpreter()``, i.e. ``pyState = nullptr``. On dlclose the order is
right (the library's .fini_array runs onLibraryUnload before ``__cxa_finalize``), but a
library still loaded when the process calls exit() has the shared_ptr's destructor run by
exit()'s ``__cxa_atexit`` handlers first (the control block is freed), and only then, in
``_dl_fini``, onLibraryUnload assigns to the destroyed shared_ptr: a second release of the
freed control block, which decrements an int inside what is by then a free malloc chunk
(measured under gdb: the low half of its ``bk`` link). Every such process corrupts its
heap this way; whether glibc notices depends on what the later exit handlers allocate and
free (a process that ran the chassis FMU aborted 19 times in 20).

:func:`release_pythonfmu_states` calls ``finalizePythonInterpreter()`` of every loaded
pythonfmu library while its shared_ptr is still alive: the library then holds an empty
shared_ptr, and the exit-time destructor and onLibraryUnload both find nothing to
release. It is what the library does itself on dlclose; instances still alive keep their
own reference to the state, so it is safe at any time after the last FMI call of the
process (a later instantiate makes a new state). :func:`install` registers it with
:mod:`atexit` (Python's exit handlers run before the C library's).
"""
from __future__ import annotations

import atexit
import ctypes
import os
import sys

__all__ = ["release_pythonfmu_states", "install", "install_for_python_host", "loaded_pythonfmu_libraries"]

_SYMBOL = "finalizePythonInterpreter"  # extern "C" in pythonfmu's and pythonfmu3's exporter
_INSTALLED = False


class _DlPhdrInfo(ctypes.Structure):
    # the first two fields of struct dl_phdr_info (link.h); the rest is not read
    _fields_ = [("dlpi_addr", ctypes.c_size_t), ("dlpi_name", ctypes.c_char_p)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(_DlPhdrInfo), ctypes.c_size_t, ctypes.c_void_p)


def _loaded_objects() -> list[str]:
    """Paths of the shared objects loaded in this process (dl_iterate_phdr)."""
    names: list[str] = []

    def add(info, size, data):  # noqa: ARG001 - the C signature
        name = info.contents.dlpi_name
        if name:
            names.append(os.fsdecode(name))
        return 0

    libc = ctypes.CDLL(None)
    libc.dl_iterate_phdr(_CALLBACK(add), None)
    return names


def loaded_pythonfmu_libraries() -> list[tuple[str, ctypes._CFuncPtr]]:
    """(path, finalizePythonInterpreter) of each loaded library exporting that function."""
    if not sys.platform.startswith("linux") or not hasattr(os, "RTLD_NOLOAD"):
        return []
    found: list[tuple[str, ctypes._CFuncPtr]] = []
    seen: set[int] = set()
    for path in _loaded_objects():
        try:  # RTLD_NOLOAD: a handle on the loaded object, never a new load
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LAZY | os.RTLD_LOCAL)
            fn = getattr(lib, _SYMBOL)
        except (OSError, AttributeError):
            continue
        addr = ctypes.cast(fn, ctypes.c_void_p).value
        if addr in seen:
            continue
        seen.add(addr)
        fn.restype = None
        fn.argtypes = []
        found.append((path, fn))
    return found


def release_pythonfmu_states() -> int:
    """Empty every loaded pythonfmu library's static interpreter state (module docstring);
    returns the number of libraries. Call only when no FMI call follows in this process."""
    libs = loaded_pythonfmu_libraries()
    for _, fn in libs:
        fn()
    return len(libs)


def install() -> None:
    """Run :func:`release_pythonfmu_states` at interpreter exit (once per process)."""
    global _INSTALLED
    if not _INSTALLED:
        _INSTALLED = True
        atexit.register(release_pythonfmu_states)


def install_for_python_host() -> bool:
    """:func:`install` if this process is a Python program (python script, -c, pytest...):
    then Python's exit handlers run before exit(). Not when Python is embedded (e.g. by
    pythonfmu itself in a C/C++ master: sys.orig_argv is empty there), where the
    interpreter is finalized from pythonfmu's own PyState teardown. Returns whether it
    installed."""
    if not getattr(sys, "orig_argv", None):
        return False
    install()
    return True
